"""MCAP recorder on the Foxglove SDK: typed (protobuf) ``/tf``, ``/robot/pose``, ``/scene``,
``/sensors/ir`` and ``/log``; ``/controller`` JSON with the project's schema (floats with 9
significant digits, non-finite ones null). Every time is simulated; messages go to the file
in call order. The file is ``<path>.partial`` until a clean close renames it; metadata
values that are not strings are JSON, their keys listed under ``_json_keys``.
docs/foxglove.md says what each channel carries.

The training log's hot path: ``/controller`` messages (with their ``/tf``) are held, as rows
of numbers in two preallocated arrays, for a batch (``STEP_BATCH``), encoded in one compiled
call (``_kernels.encode_steps``, the same bytes as :func:`_controller_json` and the SDK's
protobuf) and handed to the SDK one by one. ``training_step`` is ``tf_and_controller`` for a
caller that builds the numbers itself; ``step_holder`` takes them from a module's arrays in
one compiled call (``_kernels.hold_step``: ``RunLogger``'s training log). A ``/log`` message
held among the steps is built at the batch's flush.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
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
        _real(v)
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


# what a held number may be without a closer look (anything else, a Python int included, which
# may be too large for a double: math.isfinite's test of a real number, as '%.9g' applies it)
_PLAIN = frozenset({float, bool, np.float64, np.float32, np.int64, np.int32})
_MAX_T_S = float(1 << 32)  # [s] foxglove.Timestamp's seconds are a uint32
_MAX_INDEX = 1 << 63  # a winner is an int64


def _real(values: Sequence) -> None:
    """TypeError (or ValueError, OverflowError) unless each of ``values`` is a real number,
    as '%.9g' takes them (a complex one is refused, a numpy one included)."""
    if not set(map(type, values)) <= _PLAIN:
        for v in values:
            if isinstance(v, (complex, np.complexfloating)):
                raise TypeError(f"{v!r} is not a real number")
            _isfinite(v)


def as_python(v: Any) -> Any:
    """An array as a Python list (its numbers as Python's: the cheapest input of the checked
    path, and the plainest in its error messages); anything else as it is."""
    return v.tolist() if isinstance(v, np.ndarray) else v


def _index(winner: Any) -> int:
    """``int(winner)``; -2 (refused) for what is not a number."""
    try:
        return int(winner)
    except (TypeError, ValueError, OverflowError):
        return -2


class _LogFields(tuple):
    """A ``/log`` message's fields (ns, level, message, name, file, line), made a
    ``foxglove.Log`` when it is encoded: a message held among training steps (a training
    log's ended targets and contacts) is built in its batch's flush, not at its call."""

    __slots__ = ()

    def encode(self) -> bytes:
        ns, level, message, name, file, line = self
        return fm.Log(timestamp=_ts(ns), level=_LEVELS[level], message=message, name=name,
                      file=file, line=line).encode()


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
        self._batch = 1 if live is not None else STEP_BATCH  # a live view sees each at once
        # held: ``_n`` training steps (their /tf and /controller, checked) as
        # _kernels.encode_steps' rows: (time [ns], has a pose, winner, layout kind) and the
        # pose with the /controller numbers, padded; and the typed messages logged among them
        # (after how many steps, channel, message, ns), encoded when the batch is flushed
        self._rows = np.zeros((self._batch, 4), np.int64)
        self._vals = np.zeros((self._batch, 3 + _WIDTH))
        self._n = 0
        self._typed: list[tuple] = []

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
        if self._n:
            self._typed.append((self._n, self._channel(topic), msg, ns))  # encoded at the flush
            if self._n + len(self._typed) >= self._batch:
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
        self._log("/log", _LogFields((ns, lvl if 0 <= lvl <= 5 else 0, str(message), str(name),
                                      str(file), max(0, int(line)))), ns)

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
        n = self._n
        self._rows[n] = (ns, pose is not None, winner, kind)
        self._vals[n] = (pose or _NO_POSE) + v + _PAD[len(v)]
        self._n = n + 1
        if n + 1 + len(self._typed) >= self._batch:
            self._write_steps()

    def training_step(self, t_s: float, pose: tuple, winner: int, kind: int, parts: tuple) -> None:
        """:meth:`tf_and_controller` for a caller that builds its values as the layout
        ``kind`` (KIND_W, KIND_M, KIND_C) lists them: ``pose`` is (x, y, yaw); ``parts`` are
        u_p, c_p, c_o, c, the wheel speeds, then winner_w and winner_M's two rows or
        winner_c, each a sequence; ``winner`` is -1 for none. The layout, the count of
        numbers, the winner and the time are checked first (a call refused for them leaves
        nothing behind); then the numbers (real, the pose finite): a bad one is refused with
        every message held before it written, as a failing run's log should end."""
        if self._writer is None:
            self._require()
        f = [*pose]
        for part in parts:
            f.extend(part)
        width = _WIDTHS.get(kind)
        if width is None or len(f) != 3 + width:
            raise ValueError(f"/controller: layout {kind!r} takes "
                             f"{'no' if width is None else width} numbers and a pose, got "
                             f"{parts!r} and {pose!r}")
        if not 0.0 <= t_s < _MAX_T_S:  # _ns's check, inline
            self._ns(t_s)
        k = winner if type(winner) is int else _index(winner)
        if not -1 <= k < _MAX_INDEX:
            raise ValueError(f"/controller: winner {winner!r} (an index >= 0, or -1 for none)")
        ns, n = int(t_s * 1e9 + 0.5), self._n
        row = self._vals[n]
        try:
            _real(f)
            row[:3 + width] = f
        except (TypeError, ValueError, OverflowError):
            self._write_steps()
            raise ValueError(f"/controller: every value must be a real number, got {f!r} "
                             f"(pose, then the numbers) at {ns / _NS} s") from None
        if not (_isfinite(row[0]) and _isfinite(row[1]) and _isfinite(row[2])):
            self._write_steps()
            raise ValueError(f"non-finite pose x={row[0]} y={row[1]} yaw={row[2]} at t={ns / _NS}")
        row[3 + width:] = 0.0
        self._rows[n] = (ns, 1, k, kind)
        self._n = n + 1
        if n + 1 + len(self._typed) >= self._batch:
            self._write_steps()

    def step_holder(self, kind: int) -> Callable[..., None]:
        """``hold(t_s, pose, winner, u_p, c_p, c_o, c, wheel_speeds, w, out)``: a
        :meth:`training_step` of layout ``kind`` (layout 0 where ``winner`` is negative: no
        winner) for a module whose neurons have the EKM's shapes, taken from its arrays by
        one compiled call (``_kernels.hold_step``; ``RunLogger``'s training log, the hot
        path). ``u_p`` and ``wheel_speeds`` are tuples of 2, ``c_p``, ``c_o`` and ``c`` arrays
        of 2, ``w`` the (n, 2) weights, ``out`` the (n, 2, 2) M (layout KIND_W | KIND_M) or the
        (n, 2) c (KIND_W | KIND_C; for KIND_W alone or layout 0, any (n, 2) array: it is not
        read), the time a float. Anything else (other types or sizes, a bad time, pose or
        winner) goes through :meth:`training_step` with the values as Python numbers, as
        ``RunLogger`` gave them before, which holds it or refuses it; once the kernel has
        failed on a type, this holder sends every step that way."""
        from hybridnav.recording import _kernels  # (numba: only where a log holds steps)

        if kind not in (0, KIND_W, KIND_W | KIND_M, KIND_W | KIND_C):
            raise ValueError(f"/controller: layout {kind!r} has no step holder")
        kernel = _kernels.hold_step_m if kind & KIND_M else _kernels.hold_step
        rows, vals = self._rows, self._vals
        compiled = True  # False once the kernel has raised: a type it cannot take
        ndarray = np.ndarray

        def hold(t_s, pose, winner, u_p, c_p, c_o, c, wheel_speeds, w, out) -> None:
            nonlocal compiled
            if self._writer is None:
                self._require()
            n, k = self._n, kind
            if winner < 0:
                winner, k = -1, 0
            bad = True
            if (compiled and type(t_s) is float and type(u_p) is tuple
                    and type(wheel_speeds) is tuple and type(c_p) is ndarray
                    and type(c_o) is ndarray and type(c) is ndarray):
                try:
                    bad = kernel(rows, vals, n, t_s, pose, winner, k, u_p, c_p, c_o, c,
                                 wheel_speeds, w, out)
                except Exception:  # noqa: BLE001 -- a type it cannot compile: the checked path says why
                    compiled = False
            if bad:
                self._checked_step(t_s, pose, winner, k, u_p, c_p, c_o, c, wheel_speeds, w, out)
                return
            self._n = n + 1
            if n + 1 + len(self._typed) >= self._batch:
                self._write_steps()

        return hold

    def _checked_step(self, t_s, pose, winner, kind, u_p, c_p, c_o, c, wheel_speeds, w, out):
        """A step_holder's step that its kernel did not take, through training_step, with
        the arrays as Python lists (RunLogger's values before the holder: a complex number,
        say, is then refused as not real)."""
        parts = tuple(as_python(v) for v in (u_p, c_p, c_o, c, wheel_speeds))
        if kind & KIND_W:
            parts += (as_python(w[winner]),)
        if kind & KIND_M:
            parts += tuple(as_python(row) for row in out[winner])
        elif kind & KIND_C:
            parts += (as_python(out[winner]),)
        self.training_step(t_s, pose, winner, kind, parts)

    def _write_steps(self) -> None:
        """Encode the training steps held in one compiled call (``_kernels.encode_steps``)
        and log every message held, in call order."""
        n = self._n
        if not n:
            return
        typed, self._n, self._typed = self._typed, 0, []
        self._log_steps(self._rows[:n], self._vals[:n], typed)

    def _log_steps(self, rows, vals, typed: list) -> None:
        """Encode steps (rows as ``_kernels.encode_steps`` takes them) and log them with the
        typed messages held among them: (after how many steps, channel, message, ns), in
        order."""
        from hybridnav.recording import _kernels

        buf, starts, mids, ends, ok = _kernels.encode_steps(rows, vals)
        live, has_pose = self.live, rows[:, 1]
        ctrl = self._channel("/controller").log
        tf = self._channel("/tf").log if has_pose.any() else None
        plain = live is None and ok.all() and has_pose.all()  # the usual batch (a training log's)
        data = buf.tobytes()
        ts, st, md, en = rows[:, 0].tolist(), starts.tolist(), mids.tolist(), ends.tolist()
        i = 0
        for at, ch, msg, t_msg in [*typed, (len(ts), None, b"", 0)]:  # a sentinel at the end
            if plain:
                for t, a, b, c in zip(ts[i:at], st[i:at], md[i:at], en[i:at], strict=True):
                    tf(data[a:b], t)
                    ctrl(data[b:c], t)
            else:
                for j in range(i, at):
                    t, a, b = ts[j], md[j], en[j]
                    if st[j] < a:
                        tf(data[st[j]:a], t)
                    if ok[j]:
                        ctrl(data[a:b], t)
                    else:  # a rounding tie the kernel left to Python
                        winner, kind = int(rows[j, 2]), int(rows[j, 3])
                        v = tuple(vals[j, 3:3 + _WIDTHS[kind]].tolist())  # the numbers %.9g saw
                        ctrl(_controller_json(t, kind, winner, v), t)
                    if live is not None:
                        live.tick(t)
            if ch is not None:  # a typed message logged after step at - 1
                ch.log(msg.encode(), t_msg)
            i = at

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
