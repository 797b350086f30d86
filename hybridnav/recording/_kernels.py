"""Compiled encoders of a logged training step's two messages, a batch at a time: ``/tf``
(``foxglove.FrameTransform`` as protobuf) and ``/controller`` (the project's JSON); and
the step's capture, ``hold_step`` / ``hold_step_m``, which copy its numbers from the
module's arrays into the recorder's held rows (``Recorder.step_holder``).

They write the bytes the Python path writes (``writer._frame_transform(...).encode()`` and
``writer._controller_json``), message for message:

- ``/tf``: the SDK's protobuf encoding of a FrameTransform (fields in order, a field at its
  default left out, ``-0.0`` as ``0.0``), with the quaternion's ``sin`` and ``cos`` from the
  libm Python calls;
- ``/controller``: every number as Python's ``'%.9g' %`` writes it. :func:`_g9` rounds the
  double to 9 significant digits from its scaled value; where that value is within 1e-6 of a
  rounding tie (the scaling's error is below 5e-7) it does not decide, and the message is
  marked, for the caller to write in Python. In the paper config's seed-0 training logs
  (50,000 steps logged each) that happened once (direct) and never (indirect).

tests/test_recording_kernels.py holds both to the Python path on millions of values and on
the edge cases (powers of ten, ties, subnormals, ``-0.0``, non-finite numbers).
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from hybridnav.core._jit import njit
from hybridnav.recording.writer import KIND_C, KIND_M, KIND_W

# 10^k, correctly rounded, k = 0..308 (exact up to 10^22)
_POW10 = np.array([float(10 ** k) for k in range(309)])
_TIE_MARGIN = 1e-6
# room per message: the /tf bytes (at most 68) and the /controller text (at most 146 fixed
# bytes, 16 numbers of at most 16 characters and three integers of at most 20)
TF_MAX, CTRL_MAX = 96, 512


# The JSON's fixed pieces and /tf's two frame ids, one after the other in _TEXT
_PIECES = ('{"timestamp":{"sec":', ',"nsec":', '},"winner":', "null", ',"u_p":', ',"c_p":',
           ',"c_o":', ',"c":', ',"wheel_speeds_m_s":', ',"winner_w":', ',"winner_M":[', "]",
           ',"winner_c":', "}", "world", "robot")
(_HEAD, _NSEC, _WIN, _NULL, _U_P, _C_P, _C_O, _C, _WHEELS, _W_K, _M_K, _M_END, _C_K, _CLOSE,
 _WORLD, _ROBOT) = range(len(_PIECES))
_TEXT = np.frombuffer("".join(_PIECES).encode(), np.uint8).copy()
_CUTS = np.cumsum([0] + [len(t) for t in _PIECES]).astype(np.int64)


@njit
def _piece(buf, pos, k):
    a, b = _CUTS[k], _CUTS[k + 1]
    for i in range(b - a):
        buf[pos + i] = _TEXT[a + i]
    return pos + b - a


@njit
def _uint(buf, pos, v):
    """The decimal digits of an int ``v >= 0``."""
    if v == 0:
        buf[pos] = 48
        return pos + 1
    n, t = 0, v
    while t > 0:
        t //= 10
        n += 1
    for i in range(n - 1, -1, -1):
        buf[pos + i] = 48 + v % 10
        v //= 10
    return pos + n


@njit
def _scaled(a, e):
    """``a * 10^(8 - e)``, at most three roundings."""
    k = 8 - e
    if k >= 0:
        if k <= 300:
            return a * _POW10[k]
        return a * _POW10[300] * _POW10[k - 300]
    return a / _POW10[-k]


_D2 = np.frombuffer("".join(f"{i:02d}" for i in range(100)).encode(), np.uint8).copy()
_P10U = np.array([10 ** k for k in range(19)], np.uint64)


@njit
def _put_digits(buf, end, v, count):
    """The ``count`` low decimal digits of ``v >= 0``, zero-padded, ending before ``end``."""
    p = np.uint64(end)
    u = np.uint64(v)
    c = np.uint64(count)
    hundred, two, one = np.uint64(100), np.uint64(2), np.uint64(1)
    while c >= two:
        q = u // hundred
        r = two * (u - q * hundred)
        buf[p - two] = _D2[r]
        buf[p - one] = _D2[r + one]
        p -= two
        c -= two
        u = q
    if c:
        buf[p - one] = np.uint8(48) + np.uint8(u % np.uint64(10))


@njit
def _g9(buf, pos, x):
    """Write ``'%.9g' % x`` (``null`` for NaN and infinities, as JSON has neither) at
    ``pos``; returns (the end, False) where a rounding tie is too close to decide."""
    if x != x or math.isinf(x):
        for c in (110, 117, 108, 108):  # null
            buf[pos] = c
            pos += 1
        return pos, True
    if math.copysign(1.0, x) < 0.0:
        buf[pos] = 45  # '-'
        pos += 1
    a = abs(x)
    if a == 0.0:
        buf[pos] = 48
        return pos + 1, True
    e = int(math.floor((math.frexp(a)[1] - 1) * 0.3010299956639812))  # log10(a), or 1 less
    s = _scaled(a, e)
    if s >= 1e9:
        e += 1
        s = _scaled(a, e)
    elif s < 1e8:
        e -= 1
        s = _scaled(a, e)
    f = math.floor(s)
    if abs(s - f - 0.5) < _TIE_MARGIN:
        return pos, False
    m = np.int64(f) + (1 if s - f > 0.5 else 0)
    if m >= 1_000_000_000:
        m //= 10
        e += 1
    # the digits are written where the notation puts them, two at a time (_put_digits)
    nz = 9  # significant digits once trailing zeros go
    u = np.uint64(m)  # (unsigned: division by a constant without the sign's corrections)
    ten = np.uint64(10)
    while nz > 1 and u % ten == 0:
        u //= ten
        nz -= 1
    if e < -4 or e >= 9:  # exponential: d[.ddd]e+XX
        p = _P10U[nz - 1]
        lead = u // p
        buf[pos] = 48 + np.int64(lead)
        if nz > 1:
            buf[pos + 1] = 46
            _put_digits(buf, pos + 1 + nz, u - lead * p, nz - 1)
            pos += nz + 1
        else:
            pos += 1
        buf[pos] = 101  # 'e'
        buf[pos + 1] = 45 if e < 0 else 43
        ae = -e if e < 0 else e
        if ae < 100:
            _put_digits(buf, pos + 4, ae, 2)
            return pos + 4, True
        _put_digits(buf, pos + 5, ae, 3)
        return pos + 5, True
    if e >= 0:  # ddd[.ddd]
        if nz > e + 1:
            p = _P10U[nz - e - 1]
            hi = u // p
            _put_digits(buf, pos + e + 1, hi, e + 1)
            buf[pos + e + 1] = 46
            _put_digits(buf, pos + nz + 1, u - hi * p, nz - e - 1)
            return pos + nz + 1, True
        _put_digits(buf, pos + nz, u, nz)
        for i in range(nz, e + 1):  # trailing zeros of the integer part
            buf[pos + i] = 48
        return pos + e + 1, True
    shift = 1 - e  # 0.000ddd: "0." and -e - 1 zeros before the digits
    buf[pos] = 48
    buf[pos + 1] = 46
    for i in range(2, shift):
        buf[pos + i] = 48
    _put_digits(buf, pos + shift + nz, u, nz)
    return pos + shift + nz, True


@njit
def _varint(buf, pos, v):
    while v >= 128:
        buf[pos] = (v & 127) | 128
        v >>= 7
        pos += 1
    buf[pos] = v
    return pos + 1


@intrinsic
def _bits(typingctx, x):
    """The IEEE 754 bits of a double as an int64 (its bytes, little end first)."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return types.int64(types.float64), codegen


@njit
def _double(buf, pos, tag, x):
    """A protobuf double field (tag byte ``tag``) unless ``x`` is 0 (proto3's default)."""
    if x == 0.0:
        return pos
    buf[pos] = tag
    bits = _bits(x)
    for i in range(8):
        buf[pos + 1 + i] = (bits >> (8 * i)) & 255
    return pos + 9


@njit
def _tf(buf, pos, ns, x, y, yaw):
    """``foxglove.FrameTransform(timestamp, "world", "robot", (x, y, 0), quat(yaw))``."""
    sec, nsec = ns // 1_000_000_000, ns % 1_000_000_000
    start = pos + 2
    end = start
    if sec != 0:
        buf[end] = 8
        end = _varint(buf, end + 1, sec)
    if nsec != 0:
        buf[end] = 16
        end = _varint(buf, end + 1, nsec)
    buf[pos] = 10
    buf[pos + 1] = end - start
    pos = end
    buf[pos] = 18
    buf[pos + 1] = _CUTS[_WORLD + 1] - _CUTS[_WORLD]
    pos = _piece(buf, pos + 2, _WORLD)
    buf[pos] = 26
    buf[pos + 1] = _CUTS[_ROBOT + 1] - _CUTS[_ROBOT]
    pos = _piece(buf, pos + 2, _ROBOT)
    start = pos + 2  # the Vector3, then the Quaternion: a length byte each (< 128)
    end = _double(buf, _double(buf, start, 9, x), 17, y)
    buf[pos] = 34
    buf[pos + 1] = end - start
    pos = end
    h = 0.5 * yaw
    start = pos + 2
    end = _double(buf, _double(buf, start, 25, math.sin(h)), 33, math.cos(h))
    buf[pos] = 42
    buf[pos + 1] = end - start
    return end


@njit
def _pairs(buf, pos, vals, i, j, n, ok):
    """``[v,v]`` for the ``n`` values ``vals[i, j:j + n]``, pairs comma separated (one call
    of _g9 in a loop: numba inlines a callee at each of its call sites)."""
    for q in range(n):
        if q % 2 == 0:
            if q:
                buf[pos] = 44
                pos += 1
            buf[pos] = 91
        else:
            buf[pos] = 44
        pos, good = _g9(buf, pos + 1, vals[i, j + q])
        ok = ok and good
        if q % 2 == 1:
            buf[pos] = 93
            pos += 1
    return pos, ok


# /controller's number fields in order: (key piece, how many numbers, the layout bit needed)
_FIELDS = np.array([(_U_P, 2, 0), (_C_P, 2, 0), (_C_O, 2, 0), (_C, 2, 0), (_WHEELS, 2, 0),
                    (_W_K, 2, KIND_W), (_M_K, 4, KIND_M), (_C_K, 2, KIND_C)], np.int64)


@njit
def encode_steps(ints, floats):
    """A batch's messages in one buffer, step by step: row i's ``/tf`` (where it has a pose)
    at ``[starts[i], mids[i])`` and its ``/controller`` at ``[mids[i], ends[i])``, unless
    ``ok[i]`` is False (a tie too close to call: the caller writes that one). A row of
    ``ints``: time [ns], has a pose (0 / 1), winner (-1: none), layout kind (writer.KIND_*);
    of ``floats``: x, y, yaw, then the /controller numbers in the layout's order, padded."""
    n = ints.shape[0]
    buf = np.empty(n * (TF_MAX + CTRL_MAX), np.uint8)
    starts, mids, ends = np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, np.int64)
    ok = np.ones(n, np.bool_)
    pos = 0
    for i in range(n):
        ns, kind = ints[i, 0], ints[i, 3]
        starts[i] = pos
        if ints[i, 1]:
            pos = _tf(buf, pos, ns, floats[i, 0], floats[i, 1], floats[i, 2])
        mids[i] = pos
        pos = _piece(buf, pos, _HEAD)
        pos = _uint(buf, pos, ns // 1_000_000_000)
        pos = _piece(buf, pos, _NSEC)
        pos = _uint(buf, pos, ns % 1_000_000_000)
        pos = _piece(buf, pos, _WIN)
        if ints[i, 2] < 0:
            pos = _piece(buf, pos, _NULL)
        else:
            pos = _uint(buf, pos, ints[i, 2])
        good = True
        j = 3
        for f in range(_FIELDS.shape[0]):
            key, count, need = _FIELDS[f, 0], _FIELDS[f, 1], _FIELDS[f, 2]
            if need and not kind & need or need == KIND_C and kind & KIND_M:
                continue  # a field the layout has not (winner_M wins over winner_c)
            pos = _piece(buf, pos, key)
            pos, good = _pairs(buf, pos, floats, i, j, count, good)
            j += count
            if key == _M_K:
                pos = _piece(buf, pos, _M_END)
        pos = _piece(buf, pos, _CLOSE)
        ends[i] = pos
        ok[i] = good
    return buf[:pos], starts, mids, ends, ok


@njit
def format_g9(xs):
    """``'%.9g' % x`` of each of ``xs`` (``null`` for non-finite ones), joined by spaces,
    and whether each was decided (tests/test_recording_kernels.py)."""
    buf = np.empty(xs.size * 24, np.uint8)
    ok = np.ones(xs.size, np.bool_)
    pos = 0
    for i in range(xs.size):
        if i:
            buf[pos] = 32
            pos += 1
        pos, ok[i] = _g9(buf, pos, xs[i])
    return buf[:pos], ok


@njit
def _hold_common(rows, vals, i, t_s, pose, k, kind, n_neurons, u_p, c_p, c_o, c, wheels):
    """Row ``i`` of a held training step up to its winner's numbers (see :func:`hold_step`);
    False where the time, the pose, a pair's length or the winner is not one to hold."""
    if len(u_p) != 2 or len(c_p) != 2 or len(c_o) != 2 or len(c) != 2 or len(wheels) != 2:
        return False
    x, y, yaw = pose
    if not (0.0 <= t_s < 4294967296.0) or not (np.isfinite(x) and np.isfinite(y) and np.isfinite(yaw)):
        return False
    if kind == 0:
        if k != -1:
            return False
    elif not 0 <= k < n_neurons:
        return False
    rows[i, 0] = np.int64(t_s * 1e9 + 0.5)
    rows[i, 1] = 1
    rows[i, 2] = k
    rows[i, 3] = kind
    r = vals[i]
    r[0], r[1], r[2] = x, y, yaw
    r[3], r[4] = u_p[0], u_p[1]
    r[5], r[6] = c_p[0], c_p[1]
    r[7], r[8] = c_o[0], c_o[1]
    r[9], r[10] = c[0], c[1]
    r[11], r[12] = wheels[0], wheels[1]
    for j in range(13, r.shape[0]):
        r[j] = 0.0
    return True


@njit
def hold_step(rows, vals, i, t_s, pose, k, kind, u_p, c_p, c_o, c, wheels, w, out):
    """A logged training step into row ``i`` of the held ``rows`` (int64: time [ns], 1 (a
    pose), winner, layout kind) and ``vals`` (the pose, then the /controller numbers, padded
    with 0), as ``Recorder.training_step`` holds it: ``w[k]``, then ``out[k]`` with layout
    KIND_W | KIND_C (``out`` (n, 2)). Returns True where it did not hold the step (a time
    outside [0, 2^32) s, a non-finite pose, a pair not of 2, ``w`` or ``out`` not of 2
    columns, a winner outside them or not -1 with layout 0,
    a layout other than 0, KIND_W and KIND_W | KIND_C; :func:`hold_step_m` takes KIND_W |
    KIND_M): the caller's checked path then says why."""
    if kind != 0 and kind != KIND_W and kind != KIND_W | KIND_C or not _hold_common(
            rows, vals, i, t_s, pose, k, kind, w.shape[0], u_p, c_p, c_o, c, wheels):
        return True
    r = vals[i]
    if kind & KIND_W:
        if w.shape[1] != 2:
            return True
        r[13], r[14] = w[k, 0], w[k, 1]
        if kind & KIND_C:
            if k >= out.shape[0] or out.shape[1] != 2:
                return True
            r[15], r[16] = out[k, 0], out[k, 1]
    return False


@njit
def hold_step_m(rows, vals, i, t_s, pose, k, kind, u_p, c_p, c_o, c, wheels, w, M):
    """:func:`hold_step` of layout KIND_W | KIND_M: ``w[k]``, then ``M[k]`` ((n, 2, 2)) row
    by row; or of layout 0 (``k`` -1: no winner, ``w`` and ``M`` not read)."""
    if kind != KIND_W | KIND_M and kind != 0 or k >= M.shape[0] or not _hold_common(
            rows, vals, i, t_s, pose, k, kind, w.shape[0], u_p, c_p, c_o, c, wheels):
        return True
    if kind == 0:
        return False
    if w.shape[1] != 2 or M.shape[1] != 2 or M.shape[2] != 2:
        return True
    r = vals[i]
    r[13], r[14] = w[k, 0], w[k, 1]
    r[15], r[16], r[17], r[18] = M[k, 0, 0], M[k, 0, 1], M[k, 1, 0], M[k, 1, 1]
    return False
