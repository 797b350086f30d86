"""Compiled kernels of the simulator (hybridnav/sim/robot.py): the physics steps of a
stretch of free space, where no obstacle can be reached and nothing interrupts the motion.

``free_steps`` is the body of ``Simulation.step``'s loop for a free step: the motor model,
the noise factor, the exact arc, the closest-approach watch. It performs the same
floating-point operations in the same order as that Python loop (``_step_near`` runs it
where the robot is near obstacles), so either path gives the same bytes: libm's ``sin``
and ``cos`` are the ones Python calls, and :func:`hypot` is CPython's ``math.hypot``
(tests/test_kernels.py holds all three to Python's on millions of values).
"""

from __future__ import annotations

import math
import sys

import numpy as np

from hybridnav.core._jit import fma, njit

_PY311 = sys.version_info < (3, 12)  # math.hypot's subnormal path changed in 3.12
_DBL_MIN = 2.2250738585072014e-308


@njit
def hypot(a, b):
    """``math.hypot(a, b)`` as CPython computes it (Modules/mathmodule.c, ``vector_norm``,
    3.11 and 3.12): scaled by a power of two, squared without error, summed with
    compensation, and the square root corrected once (correctly rounded in all but rare
    cases). tests/test_kernels.py compares it with ``math.hypot``, subnormals included."""
    a, b = abs(a), abs(b)
    big = a
    if b > big:
        big = b
    if math.isinf(a) or math.isinf(b):
        return math.inf
    if a != a or b != b:
        return math.nan
    if big == 0.0:
        return big
    _, e = math.frexp(big)
    if e < -1023 and _PY311:  # subnormal (3.11: divided by the larger, compensated sum)
        csum, frac = 1.0, 0.0
        for x in (a, b):
            x /= big
            x = x * x
            s = csum + x
            frac += (csum - s) + x
            csum = s
        return big * math.sqrt(csum - 1.0 + frac)
    tiny = 1.0
    if e < -1023:  # subnormal (3.12 on: rescaled to normal numbers first)
        tiny = _DBL_MIN
        a, b, big = a / tiny, b / tiny, big / tiny
        _, e = math.frexp(big)
    scale = math.ldexp(1.0, -e)
    csum, frac1, frac2 = 1.0, 0.0, 0.0
    for x in (a, b):
        x *= scale  # lossless
        hi = x * x
        lo = fma(x, x, -hi)  # x² = hi + lo exactly
        s = csum + hi
        frac2 += (csum - s) + hi
        csum = s
        frac1 += lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi = -h * h
    lo = fma(-h, h, -hi)
    s = csum + hi
    frac2 += (csum - s) + hi
    csum = s
    frac1 += lo
    x = csum - 1.0 + (frac1 + frac2)
    h += x / (2.0 * h)  # differential correction
    return h / scale if tiny == 1.0 else tiny * (h / scale)


@njit
def free_steps(n, x, y, th, vl, vr, tl, tr, nl, nr, gain, dv, snap, axle, dt,
               draws, j, noise, watching, wx, wy, wmin):
    """n physics steps in free space (no PyBullet): per step the wheel speeds' response to
    the command (tl, tr) [m/s] (``kinematics.speed_response`` with ``gain``, ``dv``,
    ``snap``), the noise factors, and the exact arc of the noisy speeds over dt [s].

    Noise: with ``j`` >= 0 each step's factors are 1 + noise (2u - 1) of the uniform draws
    ``draws[j + 2i]`` (left) and ``draws[j + 2i + 1]`` (right), as ``UniformBuffer``'s
    ``wheel_noise`` view; with ``j`` < 0 the factors (nl, nr) hold. With ``watching``, the
    smallest distance from (wx, wy) [m] after any step is kept in ``wmin``.

    Returns (x, y, th, vl, vr, nl, nr, wmin, moved): the pose, the wheel speeds before
    noise, the last noise factors, the watch, and whether the body moved at all.
    """
    s0, c0 = math.sin(th), math.cos(th)
    moved = False
    for i in range(n):
        if vl != tl:  # kinematics.speed_response, both wheels
            st = gain * (tl - vl)
            vl += dv if st > dv else (-dv if st < -dv else st)
            if -snap < tl - vl < snap:
                vl = tl
        if vr != tr:
            st = gain * (tr - vr)
            vr += dv if st > dv else (-dv if st < -dv else st)
            if -snap < tr - vr < snap:
                vr = tr
        if j >= 0:
            nl = 1.0 + noise * (2.0 * draws[j + 2 * i] - 1.0)
            nr = 1.0 + noise * (2.0 * draws[j + 2 * i + 1] - 1.0)
        al, ar = vl * nl, vr * nr
        v = 0.5 * (al + ar)
        w = (ar - al) / axle
        if v != 0.0 or w != 0.0:
            moved = True
            if -1e-12 < w < 1e-12:  # as kinematics.arc_step: round-off turns, no arc
                x += v * c0 * dt
                y += v * s0 * dt
            else:
                th2 = th + w * dt
                s2, c2 = math.sin(th2), math.cos(th2)
                rr = v / w
                x += rr * (s2 - s0)
                y -= rr * (c2 - c0)
                th, s0, c0 = th2, s2, c2
        if watching:
            dw = hypot(x - wx, y - wy)
            if dw < wmin:
                wmin = dw
    return x, y, th, vl, vr, nl, nr, wmin, moved


@njit
def free_ticks(k, tail, per, x, y, th, vl, vr, tl, tr, nl, nr, par, draws, j, per_step,
               watching, wx, wy, wmin, readings, poses):
    """k times: ``per`` physics steps (``free_steps``), then the background IR readings
    of a world without obstacles; then ``tail`` more steps. A reading is
    floor(u · levels) (UniformBuffer's ``ir_background`` view), one draw per sensor. The
    draws come from ``draws[j]`` on in the order Simulation.step and read_ir take them:
    per tick the 2 per noise draws (``per_step``), then the readings.

    ``par``: (gain, dv, snap, axle [m], dt [s], noise, levels), as for free_steps. Tick
    i's readings go to ``readings[i]`` (one per column) and its pose to ``poses[i]``.
    Returns free_steps' tuple after the last step, and the index of the next draw."""
    gain, dv, snap, axle, dt, noise, levels = par[0], par[1], par[2], par[3], par[4], par[5], par[6]
    n_ir = readings.shape[1]
    moved = False
    for i in range(k + 1):
        n = per if i < k else tail
        if n > 0:
            x, y, th, vl, vr, nl, nr, wmin, m = free_steps(
                n, x, y, th, vl, vr, tl, tr, nl, nr, gain, dv, snap, axle, dt, draws,
                j if per_step else -1, noise, watching, wx, wy, wmin)
            moved = moved or m
            if per_step:
                j += 2 * n
        if i < k:
            for s in range(n_ir):
                readings[i, s] = np.floor(draws[j + s] * levels)
            j += n_ir
            poses[i, 0], poses[i, 1], poses[i, 2] = x, y, th
    return x, y, th, vl, vr, nl, nr, wmin, moved, j
