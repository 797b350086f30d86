"""MCAP recorder on the Foxglove SDK: typed (protobuf) ``/tf``, ``/robot/pose``, ``/scene``,
``/sensors/ir`` and ``/log``; ``/controller`` JSON with the project's schema (floats with 9
significant digits, non-finite ones null). Every time is simulated; messages go to the file
in call order. The file is ``<path>.partial`` until a clean close renames it; metadata
values that are not strings are JSON, their keys listed under ``_json_keys``.
docs/foxglove.md says what each channel carries.

The training log's hot path: ``/controller`` messages (with their ``/tf``) are held, as rows
of numbers, for a batch (``STEP_BATCH``), encoded in one compiled call
(``_kernels.encode_steps``, the same bytes as :func:`_controller_json` and the SDK's
protobuf) and handed to the SDK one by one; ``training_step`` is ``tf_and_controller`` for
a caller that builds the rows itself (``RunLogger``).
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Iterable, Mapping, Sequence
from functools import partialmethod
from importlib import resources
from pathlib import Path
from typing import Any

import foxglove
import numpy as np
from foxglove import messages as fm
from foxglove.mcap import MCAPCompression, MCAPWriteOptions

from hybridnav.core.errors import DataError

__all__ = ["Recorder", "LOG_LEVELS", "PARTIAL_SUFFIX", "TOPIC_SCHEMAS", "partial_path"]

PARTIAL_SUFFIX = ".partial"
METADATA_NAME = "hybridnav"
JSON_KEYS_KEY = "_json_keys"
CONTROLLER_SCHEMA = "hybridnav.ControllerState"

# Typed topics: SDK messages, encode()d and logged as its typed channels do (same bytes)
_TYPED = {"/tf": fm.FrameTransform, "/robot/pose": fm.PoseInFrame, "/scene": fm.SceneUpdate,
          "/sensors/ir": fm.LaserScan, "/log": fm.Log}
#: The schema of each topic the recorder writes.
TOPIC_SCHEMAS = {**{t: "foxglove." + c.__name__ for t, c in _TYPED.items()},
                 "/controller": CONTROLLER_SCHEMA}

#: Foxglove ``LogLevel`` values by name.
LOG_LEVELS = {"UNKNOWN": 0, "DEBUG": 1, "INFO": 2, "WARN": 3, "WARNING": 3, "ERROR": 4,
              "CRITICAL": 5, "FATAL": 5}
_LEVELS = (fm.LogLevel.Unknown, fm.LogLevel.Debug, fm.LogLevel.Info, fm.LogLevel.Warning,
           fm.LogLevel.Error, fm.LogLevel.Fatal)
_NS = 1_000_000_000
_isfinite, _sin, _cos = math.isfinite, math.sin, math.cos
_SCAN_TOL_RAD = math.radians(0.25)
_SCAN_MAX_BINS = 720
# /controller messages (a training step's with its /tf) reach the SDK in batches of this
# many messages (one of another topic logged among them is held in its place): encoded in
# one compiled call (_kernels.encode_steps). A kill loses at most these on top of the open
# chunk.
STEP_BATCH = 128
#: The layout of a /controller message (``_kernels.encode_steps``' ``kind``): winner_w given
#: (bit 0), winner_M (bit 1) or winner_c (bit 2).
KIND_W, KIND_M, KIND_C = 1, 2, 4


def partial_path(path: str | os.PathLike[str]) -> Path:
    """The temporary name ``<path>.partial`` a recording is written under."""
    p = Path(path)
    return p.with_name(p.name + PARTIAL_SUFFIX)


def controller_schema() -> dict[str, Any]:
    """The JSON schema of ``/controller`` (``schemas/hybridnav.ControllerState.json``)."""
    res = resources.files("hybridnav.recording").joinpath(f"schemas/{CONTROLLER_SCHEMA}.json")
    return json.loads(res.read_text(encoding="utf-8"))


def _jsonable(obj: Any) -> Any:
    """numpy values, tuples and paths as JSON values; non-finite floats as None."""
    if isinstance(obj, float):
        return obj if _isfinite(obj) else None
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if hasattr(obj, "tolist"):
        return _jsonable(obj.tolist())
    if isinstance(obj, (list, tuple, set, frozenset)):
        return [_jsonable(v) for v in obj]
    return os.fspath(obj) if isinstance(obj, os.PathLike) else obj


def _metadata_strings(data: Mapping[str, Any]) -> dict[str, str]:
    """Metadata values as strings: ``str`` kept, everything else JSON encoded."""
    out = {str(k): v if isinstance(v, str) else json.dumps(_jsonable(v), sort_keys=True,
                                                           default=str) for k, v in data.items()}
    json_keys = [str(k) for k, v in data.items() if not isinstance(v, str)]
    return {**out, JSON_KEYS_KEY: json.dumps(json_keys)} if json_keys else out


# /controller JSON as %-templates by layout (_kernels' kind: winner_w given, winner_M /
# winner_c / neither): time, winner, the 5 pairs, then winner_w, winner_M or winner_c. %.9g
# takes floats, ints and numpy numbers alike.
_CTRL = {w | o: ('{"timestamp":{"sec":%d,"nsec":%d},"winner":%s,"u_p":P,"c_p":P,"c_o":P,"c":P,'
                 '"wheel_speeds_m_s":P' + (',"winner_w":P' if w else "") + {
                     KIND_M: ',"winner_M":[P,P]', KIND_C: ',"winner_c":P', 0: ""}[o] + "}"
                 ).replace("P", "[%.9g,%.9g]") for w in (0, KIND_W) for o in (0, KIND_M, KIND_C)}
_NON_FINITE = re.compile(r"-?\b(?:nan|inf)\b")
_WIDTH = 16  # numbers in the longest /controller message
_PAD = tuple((0.0,) * (_WIDTH - n) for n in range(_WIDTH + 1))
_NO_POSE = (0.0, 0.0, 0.0)


# how many numbers a /controller message of each layout kind has
_WIDTHS = {k: 10 + 2 * bool(k & KIND_W) + 4 * bool(k & KIND_M) + 2 * bool(k & KIND_C)
           for k in (0, KIND_W, KIND_M, KIND_C, KIND_W | KIND_M, KIND_W | KIND_C)}


def _controller_state(u_p, winner, c_p, c_o, c, wheel_speeds_m_s, winner_w=None,
                      winner_M=None, winner_c=None) -> tuple:
    """(layout kind, winner (-1: none), the numbers) of a /controller message; ValueError
    unless every pair has 2 values (winner_M: 2x2; it wins over winner_c) and the winner is
    None or an index >= 0. Unpacking copies the values."""
    try:
        (a, d), (pl, pr), (ol, o_r), (cl, cr), (vl, vr) = u_p, c_p, c_o, c, wheel_speeds_m_s
        v = (a, d, pl, pr, ol, o_r, cl, cr, vl, vr)
        kind = 0
        if winner_w is not None:
            w0, w1 = winner_w
            v += (w0, w1)
            kind = KIND_W
        if winner_M is not None:
            (m0, m1), (m2, m3) = winner_M
            v += (m0, m1, m2, m3)
            kind |= KIND_M
        elif winner_c is not None:
            k0, k1 = winner_c
            v += (k0, k1)
            kind |= KIND_C
        k = -1 if winner is None else int(winner)
        if not -1 <= k < _MAX_INDEX or (k == -1 and winner is not None):
            raise ValueError
        sum(map(_isfinite, v))  # a real number each (every one: not any()), as '%.9g' takes them
    except (TypeError, ValueError, OverflowError):
        raise ValueError("/controller: every pair needs 2 values, each a real number (winner_M "
                         "is 2x2), and the winner is None or an index >= 0, got "
                         f"{(u_p, winner, c_p, c_o, c, wheel_speeds_m_s, winner_w, winner_M, winner_c)!r}") from None
    return kind, k, v


def _controller_json(ns: int, kind: int, winner: int, v: tuple) -> bytes:
    """The /controller message of :func:`_controller_state`'s result at ``ns``; a NaN or an
    infinity (which JSON has not) as null. (A batch is encoded by ``_kernels.encode_steps``,
    which gives the same bytes; this is its reference, and its fallback at a rounding tie.)"""
    data = _CTRL[kind] % (*divmod(ns, _NS), "null" if winner < 0 else winner, *v)
    return (_NON_FINITE.sub("null", data) if "nan" in data or "inf" in data else data).encode()


class _BadStep(ValueError):
    """A held step that cannot be encoded: its message, and its index in the batch."""

    def __init__(self, message: str, index: int) -> None:
        super().__init__(message)
        self.index = index


# what a held number may be without a closer look (anything else: math.isfinite's test of
# a real number, as '%.9g' applies it)
_PLAIN = frozenset({float, int, bool, np.float64, np.float32, np.int64, np.int32})
_MAX_T_S = float(1 << 32)  # [s] foxglove.Timestamp's seconds are a uint32
_MAX_INDEX = 1 << 63  # a winner is an int64


def _index(winner: Any) -> int:
    """``int(winner)``; -2 (refused) for what is not a number."""
    try:
        return int(winner)
    except (TypeError, ValueError, OverflowError):
        return -2


def _checked_rows(ints: list, flat: list) -> tuple:
    """The held steps as ``_kernels.encode_steps``' arrays; _BadStep naming the first one
    with a number that is not real or a non-finite pose."""
    n, w = len(ints), 3 + _WIDTH
    if not set(map(type, flat)) <= _PLAIN:
        _first_bad(ints, flat)
    try:
        vals = np.array(flat, np.float64).reshape(n, w)
        rows = np.array(ints, np.int64)
    except (TypeError, ValueError, OverflowError):
        _first_bad(ints, flat)
        raise
    bad = ~np.isfinite(vals[:, :3]).all(axis=1) & rows[:, 1].astype(bool)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise _BadStep(f"non-finite pose x={vals[i, 0]} y={vals[i, 1]} yaw={vals[i, 2]} at "
                       f"t={rows[i, 0] / _NS}", i)
    return rows, vals


def _first_bad(ints: list, flat: list) -> None:
    """Raise _BadStep for the first held step whose numbers are not all real."""
    w = 3 + _WIDTH
    for i in range(len(ints)):
        step = flat[i * w:(i + 1) * w]
        try:
            sum(map(_isfinite, step))
        except (TypeError, ValueError, OverflowError):
            raise _BadStep(f"/controller: every value must be a real number, got {step!r} "
                           f"(pose, then the numbers) at {ints[i][0] / _NS} s", i) from None


class _ScanLayout:
    """Regular-grid placement of irregular sensor bearings for ``foxglove.LaserScan``."""

    def __init__(self, angles: Sequence[float]) -> None:
        if not angles:
            raise ValueError("laser_scan needs at least one sensor angle")
        a = sorted(float(x) for x in angles)
        self.start, self.end = a[0], a[-1]
        span = self.end - self.start
        steps = _SCAN_MAX_BINS if span > 0 else 0  # unless a coarser grid fits, the finest
        for k in range(max(1, len(a) - 1), _SCAN_MAX_BINS + 1) if span > 0 else ():
            bins = [(x - self.start) / (span / k) for x in a]
            if (all(abs(b - round(b)) * span / k <= _SCAN_TOL_RAD for b in bins)
                    and len({round(b) for b in bins}) == len(a)):
                steps = k
                break
        self.nbins = steps + 1
        self.pose = fm.Pose(position=fm.Vector3(), orientation=_quat(0.0))  # every scan's
        self.bins = [0 if steps == 0 else round((float(x) - self.start) / (span / steps))
                     for x in angles]


class Recorder:
    """Write a hybridnav run as an MCAP file through the Foxglove SDK.

    ``with Recorder(path, metadata) as rec: rec.pose(t, x, y, yaw) ...``; times ``t_s`` are
    simulated seconds (>= 0). ``live`` (a :class:`hybridnav.recording.live.LiveServer`)
    also serves every message on its WebSocket server while the file is written.
    """

    def __init__(self, path: str | os.PathLike[str], metadata: Mapping[str, Any] | None = None,
                 chunk_size: int = 1 << 20, *, live=None) -> None:
        self.path = Path(path)
        self.partial_path = partial_path(self.path)
        self.metadata = dict(metadata or {})
        self.live = live
        # single-threaded zstd: the cost stays in this process's CPU time, chunk by chunk;
        # level 1: 1 % larger than zstd's default 3 for 40 % less time compressing
        self._options = MCAPWriteOptions(compression=MCAPCompression.Zstd, compression_level=1,
                                         chunk_size=int(chunk_size), profile="", compression_threads=0)
        self._writer = self._context = None
        self._channels: dict[str, Any] = {}
        self._scan_layouts: dict[tuple[float, ...], _ScanLayout] = {}
        # held: training steps (their /tf and /controller) as _kernels.encode_steps' rows,
        # and the typed messages logged among them (after how many steps, channel, bytes, ns)
        self._ints: list[tuple] = []
        self._flat: list = []  # 3 + _WIDTH numbers a step: the pose, the /controller numbers
        self._typed: list[tuple] = []
        self._batch = 1 if live is not None else STEP_BATCH  # a live view sees each at once

    def __enter__(self) -> Recorder:
        self.open()
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> bool:
        self.close(success=exc_type is None)
        return False

    def open(self) -> None:
        """Start writing ``<path>.partial`` (called by ``__enter__``)."""
        if self._writer is not None:
            raise RuntimeError("Recorder is already open")
        self._context = self.live.context if self.live is not None else foxglove.Context()
        try:
            self._writer = foxglove.open_mcap(self.partial_path, allow_overwrite=True,
                                              context=self._context, writer_options=self._options)
        except OSError as e:
            raise DataError(f"{self.partial_path}: cannot write the log ({e})") from None
        self._writer.write_metadata(METADATA_NAME, _metadata_strings(self.metadata))
        if self.live is not None:  # advertise every topic now, so a client can subscribe
            for topic in TOPIC_SCHEMAS:
                self._channel(topic)
            self.live.wait_for_client(len(TOPIC_SCHEMAS))

    def close(self, success: bool = True) -> None:
        """Finish the file; rename it to ``path`` if ``success`` (called by ``__exit__``)."""
        if self._writer is None:
            return
        try:
            self._write_steps()
            for ch in self._channels.values():
                ch.close()  # unadvertised from a live server
            self._writer.close()
        except Exception:
            if success:
                raise  # else: already failing; the .partial stays recoverable
            return
        finally:
            self._writer, self._channels = None, {}
        if success:
            os.replace(self.partial_path, self.path)

    def _require(self) -> Any:
        if self._writer is None:
            raise RuntimeError("Recorder is not open; use it as `with Recorder(...) as rec:`")
        return self._writer

    def _channel(self, topic: str) -> Any:
        ch = self._channels.get(topic)  # empty while the recorder is not open
        if ch is None:
            self._require()
            typed = _TYPED.get(topic)  # the SDK's channel; its base logs (bytes, ns)
            ch = self._channels[topic] = foxglove.Channel(topic, context=self._context, **(
                {"schema": typed.get_schema(), "message_encoding": "protobuf"} if typed
                else {"schema": controller_schema()})).base
        return ch

    def _log(self, topic: str, msg: Any, ns: int) -> None:
        """Log a typed message; while training steps are held, it is held after them (file
        order = call order)."""
        if self._ints:
            self._typed.append((len(self._ints), self._channel(topic), msg.encode(), ns))
            if len(self._ints) + len(self._typed) >= self._batch:
                self._write_steps()
        else:
            self._channel(topic).log(msg.encode(), ns)

    @staticmethod
    def _ns(t_s: float) -> int:
        if not 0.0 <= t_s < _MAX_T_S:  # also rejects NaN
            raise ValueError(f"simulated time must be finite, >= 0 and < 2^32 s, got {t_s!r}")
        return int(t_s * 1e9 + 0.5)

    def frame_transform_and_pose(self, t_s: float, x: float, y: float, yaw: float, *,
                                 tf: bool = True, pose: bool = True) -> None:
        """``/tf`` (``foxglove.FrameTransform`` world -> robot) and ``/robot/pose``
        (``foxglove.PoseInFrame`` in ``world``) of a planar pose (m, m, rad)."""
        ns, (x, y, yaw) = self._ns(t_s), _finite_pose(x, y, yaw, t_s)
        ts, v, q = _ts(ns), fm.Vector3(x=x, y=y), _quat(yaw)  # the messages copy them
        if tf:
            self._log("/tf", _frame_transform(ns, x, y, yaw, ts, v, q), ns)
        if pose:
            self._log("/robot/pose", fm.PoseInFrame(timestamp=ts, frame_id="world",
                                                    pose=fm.Pose(position=v, orientation=q)), ns)

    frame_transform = partialmethod(frame_transform_and_pose, pose=False)  # /tf only
    pose = partialmethod(frame_transform_and_pose, tf=False)  # /robot/pose only

    def laser_scan(self, t_s: float, ranges_m: Sequence[float], angles_rad: Sequence[float],
                   readings: Sequence[float]) -> None:
        """``/sensors/ir``: the IR ring as one ``foxglove.LaserScan`` in frame ``robot``
        (placed by ``/tf``): ``ranges_m[i]`` (m) is what sensor ``i`` at bearing
        ``angles_rad[i]`` (robot frame, anticlockwise) measured, ``readings[i]`` its raw
        reading (intensity)."""
        ns, n = self._ns(t_s), len(angles_rad)
        if len(ranges_m) != n or len(readings) != n:
            raise ValueError(f"laser_scan: {len(ranges_m)} ranges, {len(readings)} readings "
                             f"and {n} angles")
        key = tuple(angles_rad)
        layout = self._scan_layouts.get(key) or self._scan_layouts.setdefault(key, _ScanLayout(key))
        rng, inten = [0.0] * layout.nbins, [0.0] * layout.nbins
        for b, r, v in zip(layout.bins, ranges_m, readings, strict=True):
            if _isfinite(r):  # a non-finite one leaves its bin as it is
                rng[b] = float(r)
            if _isfinite(v):
                inten[b] = float(v)
        self._log("/sensors/ir", fm.LaserScan(
            timestamp=_ts(ns), frame_id="robot", pose=layout.pose, start_angle=layout.start,
            end_angle=layout.end, ranges=rng, intensities=inten), ns)

    def scene(self, t_s: float, entities: Iterable[Mapping[str, Any]],
              deletions: Iterable[str] = ()) -> None:
        """``/scene``: ``foxglove.SceneUpdate`` of entities ``{"id", "kind": "cube" |
        "cylinder" | "sphere", "x", "y", "z" (default sz / 2), "yaw" (0), "size": [sx, sy, sz]
        (m), "color": [r, g, b, a] (grey), "frame_id" ("world"), "metadata": {...}}`` and
        ``deletions`` (entity ids; ``"*"`` deletes all)."""
        ns = self._ns(t_s)
        ts = _ts(ns)
        ents = [_scene_entity(e, ts) for e in entities]
        dels = [fm.SceneEntityDeletion(timestamp=ts, type=fm.SceneEntityDeletionType.All)
                if d == "*" else fm.SceneEntityDeletion(timestamp=ts, id=str(d))
                for d in deletions]
        self._log("/scene", fm.SceneUpdate(deletions=dels, entities=ents), ns)

    def log(self, t_s: float, level: str | int, message: str, name: str = "hybridnav", *,
            file: str = "", line: int = 0) -> None:
        """``/log``: ``foxglove.Log``; ``level`` is a name (``"INFO"``...) or a LogLevel int."""
        ns = self._ns(t_s)
        lvl = LOG_LEVELS.get(level.upper(), 0) if isinstance(level, str) else int(level)
        self._log("/log", fm.Log(
            timestamp=_ts(ns), level=_LEVELS[lvl if 0 <= lvl <= 5 else 0],
            message=str(message), name=str(name), file=str(file), line=max(0, int(line))), ns)

    def controller_values(self, t_s: float, u_p, winner: int | None, c_p, c_o, c,
                          wheel_speeds_m_s, winner_w=None, winner_M=None, winner_c=None) -> None:
        """``/controller`` (``hybridnav.ControllerState``, fields and units in its schema):
        pairs are (left, right) or (alpha rad, d m); ``winner_M`` is 2x2 and wins over
        ``winner_c``; numpy arrays are accepted; a non-finite value is written as null.
        ``controller_values(t, **state)`` takes a message's fields as a dict."""
        self._hold(self._ns(t_s), None, _controller_state(
            u_p, winner, c_p, c_o, c, wheel_speeds_m_s, winner_w, winner_M, winner_c))

    def tf_and_controller(self, t_s: float, x: float, y: float, yaw: float, *values,
                          **optional) -> None:
        """A logged training step: ``/tf`` (as :meth:`frame_transform`) and ``/controller``
        (:meth:`controller_values` of the arguments after ``yaw``) at one time."""
        self._hold(self._ns(t_s), _finite_pose(x, y, yaw, t_s),
                   _controller_state(*values, **optional))

    def _hold(self, ns: int, pose: tuple | None, state: tuple) -> None:
        """Hold a checked /controller message (its /tf first, with a pose): see STEP_BATCH."""
        self._require()
        kind, winner, v = state
        self._ints.append((ns, pose is not None, winner, kind))
        f = self._flat
        f += pose or _NO_POSE
        f += v
        f += _PAD[len(v)]
        if len(self._ints) + len(self._typed) >= self._batch:
            self._write_steps()

    def training_step(self, t_s: float, pose: tuple, winner: int, kind: int, parts: tuple) -> None:
        """:meth:`tf_and_controller` for a caller that builds its values as the layout
        ``kind`` (KIND_W, KIND_M, KIND_C) lists them (``RunLogger``'s training log, the
        hot path): ``pose`` is (x, y, yaw); ``parts`` are u_p, c_p, c_o, c, the wheel speeds,
        then winner_w and winner_M's two rows or winner_c, each a sequence; ``winner`` is
        -1 for none. The layout, the winner and the count of numbers are checked now (not
        each pair's length), the numbers (real, the pose finite) when the batch is encoded:
        a bad one is then refused with every message held before it written."""
        if self._writer is None:
            self._require()
        f = self._flat
        n0 = len(f)
        try:
            f.extend(pose)
            for part in parts:
                f.extend(part)
            width = _WIDTHS.get(kind)
            if width is None or len(f) - n0 != 3 + width:
                raise ValueError(f"/controller: layout {kind!r} takes "
                                 f"{'no' if width is None else width} numbers and a pose, got "
                                 f"{parts!r} and {pose!r}")
            if not 0.0 <= t_s < _MAX_T_S:  # _ns's check, inline: the hot path
                self._ns(t_s)
            k = winner if type(winner) is int else _index(winner)
            if not -1 <= k < _MAX_INDEX:
                raise ValueError(f"/controller: winner {winner!r} (an index >= 0, or -1 for none)")
            row = (int(t_s * 1e9 + 0.5), True, k, kind)
        except BaseException:
            del f[n0:]
            raise
        f += _PAD[width]
        self._ints.append(row)
        if len(self._ints) + len(self._typed) >= self._batch:
            self._write_steps()

    def _write_steps(self) -> None:
        """Encode the training steps held in one compiled call (``_kernels.encode_steps``)
        and log every message held, in call order. A step that cannot be encoded (see
        :func:`_checked_rows`) is refused with a ValueError once everything held before it
        is written."""
        if not self._ints:
            return
        ints, flat, typed = self._ints, self._flat, self._typed
        self._ints, self._flat, self._typed = [], [], []
        try:
            rows, vals = _checked_rows(ints, flat)
        except _BadStep as e:
            if e.index:
                rows, vals = _checked_rows(ints[:e.index], flat[:e.index * (3 + _WIDTH)])
                self._log_steps(rows, vals, [m for m in typed if m[0] <= e.index])
            raise ValueError(str(e)) from None
        self._log_steps(rows, vals, typed)

    def _log_steps(self, rows, vals, typed: list) -> None:
        """Encode steps (``_checked_rows``) and log them with the typed messages held among
        them: (after how many steps, channel, bytes, ns), in order."""
        from hybridnav.recording import _kernels

        buf, starts, mids, ends, ok = _kernels.encode_steps(rows, vals)
        data = buf.tobytes()
        ctrl, tf, live = self._channel("/controller").log, None, self.live
        if rows[:, 1].any():
            tf = self._channel("/tf").log
        typed = [*typed, (len(rows), None, b"", 0)]  # a sentinel after the last step
        k, (at, ch, msg, t_msg) = 1, typed[0]
        for i, (t, a, b, c, good) in enumerate(zip(rows[:, 0].tolist(), starts.tolist(),
                                                   mids.tolist(), ends.tolist(), ok.tolist(),
                                                   strict=True)):
            while at == i:  # typed messages logged before step i
                ch.log(msg, t_msg)
                at, ch, msg, t_msg = typed[k]
                k += 1
            if a < b:
                tf(data[a:b], t)
            if good:
                ctrl(data[b:c], t)
            else:  # a rounding tie the kernel left to Python
                winner, kind = int(rows[i, 2]), int(rows[i, 3])
                v = tuple(vals[i, 3:3 + _WIDTHS[kind]].tolist())  # the numbers %.9g saw
                ctrl(_controller_json(t, kind, winner, v), t)
            if live is not None:
                live.tick(t)
        for _, ch, msg, t_msg in typed[k - 1:-1]:  # those after the last step
            ch.log(msg, t_msg)

    def add_metadata(self, name: str, data: Mapping[str, Any]) -> None:
        """Add a metadata record ``name``; non-``str`` values are JSON encoded."""
        self._require().write_metadata(str(name), _metadata_strings(data))


def _finite_pose(x: float, y: float, yaw: float, t_s: float) -> tuple[float, float, float]:
    x, y, yaw = float(x), float(y), float(yaw)
    if not (_isfinite(x) and _isfinite(y) and _isfinite(yaw)):
        raise ValueError(f"non-finite pose x={x} y={y} yaw={yaw} at t={t_s}")
    return x, y, yaw


def _ts(ns: int) -> Any:
    return fm.Timestamp(*divmod(ns, _NS))


def _frame_transform(ns: int, x: float, y: float, yaw: float, ts=None, v=None, q=None) -> Any:
    return fm.FrameTransform(timestamp=ts or _ts(ns), parent_frame_id="world", child_frame_id="robot",
                             translation=v or fm.Vector3(x=x, y=y), rotation=q or _quat(yaw))


def _quat(yaw: float) -> Any:
    h = 0.5 * float(yaw)
    return fm.Quaternion(z=_sin(h), w=_cos(h))


_GREY = (0.6, 0.6, 0.6, 1.0)
_PRIMITIVES = {"cube": fm.CubePrimitive, "cylinder": fm.CylinderPrimitive, "sphere": fm.SpherePrimitive}


def _scene_entity(e: Mapping[str, Any], ts: Any) -> Any:
    kind = e.get("kind", "cube")
    if kind not in _PRIMITIVES:
        raise ValueError(f"scene entity {e.get('id')!r}: kind must be cube, cylinder or "
                         f"sphere, got {kind!r}")
    sx, sy, sz = (float(v) for v in e.get("size", (0.1, 0.1, 0.1)))
    z, color = e.get("z"), e.get("color", _GREY)
    prim = {"pose": fm.Pose(
        position=fm.Vector3(x=float(e.get("x", 0.0)), y=float(e.get("y", 0.0)),
                            z=float(sz / 2 if z is None else z)),
        orientation=_quat(e.get("yaw", 0.0))),
        "size": fm.Vector3(x=sx, y=sy, z=sz),
        "color": fm.Color(r=float(color[0]), g=float(color[1]), b=float(color[2]),
                          a=float(color[3]) if len(color) > 3 else 1.0)}
    if kind == "cylinder":
        prim.update(bottom_scale=1.0, top_scale=1.0)
    meta = [fm.KeyValuePair(key=str(k), value=str(v)) for k, v in (e.get("metadata") or {}).items()]
    return fm.SceneEntity(timestamp=ts, frame_id=str(e.get("frame_id", "world")), id=str(e["id"]),
                          lifetime=fm.Duration(0, 0), metadata=meta,
                          **{f"{kind}s": [_PRIMITIVES[kind](**prim)]})
