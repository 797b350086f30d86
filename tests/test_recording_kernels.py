"""hybridnav/recording/_kernels.py writes the bytes of the Python path it replaces: every
number as ``'%.9g' %`` writes it (or left to Python at a rounding tie), every /tf as the
SDK's protobuf, every /controller as ``writer._controller_json``; and the training log's
fast path (``Recorder.step_holder``, ``Recorder.training_step``, ``RunLogger``) writes the file
the checked path writes."""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest

from hybridnav.recording import Recorder
from hybridnav.recording import _kernels as K
from hybridnav.recording import writer as W

_NULL = re.compile(r"-?\b(?:nan|inf)\b")


def _python(x: float) -> str:
    return _NULL.sub("null", "%.9g" % x)  # noqa: UP031 (the writer's own format)


def _check(xs: np.ndarray) -> int:
    """Every decided number is Python's; a number left undecided is near a tie. Returns
    how many were left."""
    buf, ok = K.format_g9(np.ascontiguousarray(xs, np.float64))
    got = bytes(buf).decode().split(" ")
    assert len(got) == xs.size
    for x, g, decided in zip(xs.tolist(), got, ok.tolist(), strict=True):
        if decided:
            assert g == _python(x), repr(x)
        else:  # within 1e-14 of a 10-digit number that ends in 5: a tie to 9 digits
            ten = f"{abs(x):.9e}"
            assert ten.split("e")[0].endswith("5"), repr(x)
            assert abs(float(ten) - abs(x)) <= 2e-14 * abs(x), repr(x)
    return int((~ok).sum())


def test_format_g9_is_python_on_random_doubles_of_every_magnitude():
    rng = np.random.default_rng(0)
    xs = rng.standard_normal(200_000) * 10.0 ** rng.integers(-30, 30, 200_000)
    assert _check(xs) == 0
    bits = rng.integers(0, 2**63, 200_000, dtype=np.int64).view(np.float64)
    bits = bits[np.isfinite(bits)] * np.where(rng.random(np.isfinite(bits).sum()) < 0.5, -1, 1)
    assert _check(bits) <= 5


def test_format_g9_is_python_at_the_edges():
    p10 = [10.0 ** k for k in range(-320, 309)]
    edges = p10 + [np.nextafter(p, 0.0) for p in p10] + [np.nextafter(p, np.inf) for p in p10]
    special = [0.0, -0.0, math.nan, math.inf, -math.inf, 5e-324, -5e-324, 2.2250738585072014e-308,
               1.7976931348623157e308, 9.99999999e-5, 9.9999999949e-5, 1e-4, 999999999.4,
               999999999.6, 99999999.949, 0.5, 1.5, 2.5, 123456789.0, 1234567890.0, 1e22, 1e23,
               0.008, 0.064, 0.1 + 0.2, 1 / 3, -2 / 3]
    ints = np.arange(-20_000, 20_000, dtype=np.float64)
    assert _check(np.array(edges + special)) == 0
    assert _check(ints) == 0


def test_format_g9_leaves_a_tie_to_python():
    """123456788.5 is a double and lies exactly between two 9-digit numbers: Python rounds
    it to even; the kernel does not decide, and the writer asks Python."""
    ties = np.array([123456788.5, 123456789.5, -100000000.5, 1024000005000.0])
    assert _check(ties) == ties.size


def _rows(rng, n):
    """Random steps of every layout: (ints, floats) as encode_steps takes them."""
    kinds = rng.choice([0, W.KIND_W, W.KIND_W | W.KIND_M, W.KIND_W | W.KIND_C, W.KIND_M], n)
    ns = rng.integers(0, 10**15, n) * rng.choice([0, 1], n, p=[0.05, 0.95])
    ints = np.stack([ns, rng.choice([0, 1], n), rng.integers(-1, 500, n), kinds], axis=1)
    floats = rng.standard_normal((n, 3 + W._WIDTH)) * 10.0 ** rng.integers(-6, 4, (n, 3 + W._WIDTH))
    floats[rng.random((n, 3 + W._WIDTH)) < 0.05] = 0.0  # a default field proto3 leaves out
    floats[:, 3:][rng.random((n, W._WIDTH)) < 0.01] = math.nan
    return ints.astype(np.int64), floats


def test_encode_steps_is_the_python_path():
    rng = np.random.default_rng(1)
    ints, floats = _rows(rng, 5000)
    buf, starts, mids, ends, ok = K.encode_steps(ints, floats)
    data = buf.tobytes()
    assert ok.all()
    for i in range(len(ints)):
        ns, posed, winner, kind = ints[i].tolist()
        x, y, yaw = floats[i, :3].tolist()
        tf = W._frame_transform(ns, x, y, yaw).encode() if posed else b""
        assert data[starts[i]:mids[i]] == tf
        v = tuple(floats[i, 3:3 + W._WIDTHS[kind]].tolist())
        assert data[mids[i]:ends[i]] == W._controller_json(ns, kind, winner, v)


def test_a_tie_in_a_batch_is_written_by_python(tmp_path):
    from mcap.reader import make_reader

    path = tmp_path / "t.mcap"
    pair, tie = [0.5, 0.25], [123456788.5, 0.25]
    with Recorder(path) as rec:
        rec.tf_and_controller(1.0, 0.1, 0.2, 0.3, pair, 2, tie, pair, pair, pair)
        rec.tf_and_controller(2.0, 0.1, 0.2, 0.3, pair, 2, pair, pair, pair, pair)
    ctrl = [m.data for _, ch, m in make_reader(open(path, "rb")).iter_messages()
            if ch.topic == "/controller"]
    state = W._controller_state(pair, 2, tie, pair, pair, pair)
    assert ctrl[0] == W._controller_json(10**9, *state)
    assert b'"c_p":[123456788,0.25]' in ctrl[0]  # half to even, as Python rounds


def _topics(path):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return [(ch.topic, m.log_time) for _, ch, m in make_reader(f).iter_messages(
            log_time_order=False)]


def test_training_step_refuses_a_bad_call_whole(tmp_path):
    """Layout, count, winner and time are checked at the call; a call refused leaves
    nothing held, so the steps around it are written as if it had not been made. numpy
    arrays are sequences like any other."""
    pair, pose = [0.5, 0.25], (0.0, 0.0, 0.0)
    bad = [((0.0, pose, 1, W.KIND_W | W.KIND_M, (pair,) * 6), "layout 3 takes 16 numbers"),
           ((0.0, pose, 1, 7, (pair,) * 9), "layout 7 takes no numbers"),
           ((0.0, pose, None, W.KIND_W, (pair,) * 6), "winner None"),
           ((0.0, pose, -2, W.KIND_W, (pair,) * 6), "winner -2"),
           ((0.0, pose, 1, W.KIND_W, (pair, None) + (pair,) * 4), "not iterable"),
           ((math.inf, pose, 1, W.KIND_W, (pair,) * 6), "simulated time"),
           ((2.0**32, pose, 1, W.KIND_W, (pair,) * 6), "< 2.32 s"),
           ((-1.0, pose, 1, W.KIND_W, (pair,) * 6), "simulated time")]
    with Recorder(tmp_path / "a.mcap") as rec:
        rec.training_step(0.0, pose, 1, W.KIND_W, (np.array(pair),) * 6)
        for args, match in bad:
            with pytest.raises((ValueError, TypeError, OverflowError), match=match):
                rec.training_step(*args)
        rec.training_step(1.0, np.zeros(3), 2, W.KIND_W, (pair,) * 6)
    assert _topics(tmp_path / "a.mcap") == [("/tf", 0), ("/controller", 0),
                                            ("/tf", 10**9), ("/controller", 10**9)]


def test_a_bad_number_is_refused_with_everything_before_it_written(tmp_path):
    """training_step checks its numbers when the batch is encoded: the steps and the /log
    event held before the bad one reach the file (a .partial: the run failed); the checked
    path refuses a number that is not real at its call, as '%.9g' would."""
    pair, pose = [0.5, 0.25], (0.0, 0.0, 0.0)
    path = tmp_path / "b.mcap"
    with pytest.raises(ValueError, match="every value must be a real number.*at 3.0 s"):
        with Recorder(path) as rec:
            for k in range(3):
                rec.training_step(float(k), pose, 1, W.KIND_W, (pair,) * 6)
            rec.log(2.5, "WARNING", "contact with wall", name="contact")
            rec.training_step(3.0, pose, 1, W.KIND_W, (["x", 0.25],) + (pair,) * 5)
            rec.training_step(4.0, pose, 1, W.KIND_W, (pair,) * 6)
    assert not path.exists()
    assert _topics(W.partial_path(path)) == [
        ("/tf", 0), ("/controller", 0), ("/tf", 10**9), ("/controller", 10**9),
        ("/tf", 2 * 10**9), ("/controller", 2 * 10**9), ("/log", 2_500_000_000)]
    with pytest.raises(ValueError, match="non-finite pose"):
        with Recorder(tmp_path / "c.mcap") as rec:
            rec.training_step(0.0, (math.nan, 0.0, 0.0), 1, W.KIND_W, (pair,) * 6)
    with Recorder(tmp_path / "d.mcap") as rec:
        for value in ("1.5", None, b"7", 1 + 2j, 10**400):
            with pytest.raises(ValueError, match="each a real number"):
                rec.tf_and_controller(0.0, 0.0, 0.0, 0.0, pair, 1, pair, pair, pair, [0.25, value])
        with pytest.raises(ValueError, match="index >= 0"):
            rec.controller_values(0.0, pair, 2**63, pair, pair, pair, pair)


@pytest.mark.parametrize("method", ["indirect", "direct"])
def test_the_training_logs_fast_path_writes_the_checked_paths_file(tmp_path, monkeypatch, method):
    """RunLogger's training log through Recorder.training_step, and through the checked
    tf_and_controller (a module whose neurons are not the EKM's shapes takes that one): the
    same bytes."""
    from hybridnav.experiments import logging as L
    from hybridnav.experiments import protocols
    from hybridnav.experiments.config import load_experiment

    cfg = load_experiment("configs/ci_small.yaml")
    cfg = dataclasses.replace(cfg, training=dataclasses.replace(
        cfg.training, steps=600, snapshot_every=600, log_every=1))
    monkeypatch.setattr(L, "_PROVENANCE", {"git": "test"})

    def run(name):
        protocols.train(cfg, method, 0, tmp_path / name, show_progress=False,
                        logger_factory=L.training_logger_factory(tmp_path / f"{name}.mcap", cfg,
                                                                 method, 0))
        return (tmp_path / f"{name}.mcap").read_bytes()

    fast = run("fast")
    monkeypatch.setattr(L, "_neuron_layout", lambda ekm: None)  # every step the checked path
    assert run("checked") == fast


def _messages(path):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return [(ch.topic, m.log_time, m.data) for _, ch, m in make_reader(f).iter_messages(
            log_time_order=False)]


def _neurons(rng, n=6):
    return rng.normal(0, 1, (n, 2)), rng.normal(0, 10, (n, 2, 2)), rng.normal(0, 10, (n, 2))


def _checked_parts(lay, k, u_p, c_p, c_o, c, wheels, w, out):
    """training_step's parts of a step of layout ``lay``: the pairs, then w[k] and out[k]
    (M's two rows or c) as the layout has them, built here apart from the writer's own."""
    parts = (u_p, c_p, c_o, c, wheels)
    if lay & W.KIND_W:
        parts += (w[k],)
    if lay & W.KIND_M:
        parts += tuple(out[k])
    elif lay & W.KIND_C:
        parts += (out[k],)
    return parts


@pytest.mark.parametrize("kind", [0, W.KIND_W, W.KIND_W | W.KIND_M, W.KIND_W | W.KIND_C])
def test_the_step_holder_writes_what_training_step_writes(tmp_path, kind):
    """Recorder.step_holder's compiled hold (_kernels.hold_step / hold_step_m) gives the
    messages training_step gives for the same numbers, in every layout, winner -1 (layout
    0) included, with /log events held among the steps in their places."""
    rng = np.random.default_rng(kind)
    w, M, c_out = _neurons(rng)
    out = M if kind & W.KIND_M else c_out if kind & W.KIND_C else w
    steps = []
    for i in range(300):  # more than a batch
        k = int(rng.integers(-1, len(w))) if kind else -1
        steps.append((0.512 * i, tuple(rng.normal(0, 1, 3).tolist()), k,
                      tuple(rng.normal(0, 1, 2).tolist()), rng.normal(0, 9, 2), rng.normal(0, 9, 2),
                      rng.normal(0, 9, 2), (float(rng.normal()), float(rng.normal()))))
    with Recorder(tmp_path / "held.mcap") as rec:
        hold = rec.step_holder(kind)
        for i, (t, pose, k, u_p, c_p, c_o, c, wheels) in enumerate(steps):
            hold(t, pose, k, u_p, c_p, c_o, c, wheels, w, out)
            if i % 37 == 5:
                rec.log(t, "INFO", f"step {i} at {t:.1f} s", name="probe")
    with Recorder(tmp_path / "checked.mcap") as rec:
        for i, (t, pose, k, u_p, c_p, c_o, c, wheels) in enumerate(steps):
            lay = kind if k >= 0 else 0
            rec.training_step(t, pose, k, lay, _checked_parts(lay, k, u_p, c_p, c_o, c, wheels, w, out))
            if i % 37 == 5:
                rec.log(t, "INFO", f"step {i} at {t:.1f} s", name="probe")
    held, checked = _messages(tmp_path / "held.mcap"), _messages(tmp_path / "checked.mcap")
    assert len(held) == 600 + 8
    assert held == checked


def test_the_step_holder_refuses_what_training_step_refuses(tmp_path):
    """What the kernel does not take goes through training_step: a non-finite pose, a bad
    time, a winner outside the neurons, a number that is not real (with everything before
    it written), a layout without a holder; a closed recorder refuses as training_step
    does; a negative winner is no winner (layout 0)."""
    rng = np.random.default_rng(1)
    w, M, _ = _neurons(rng)
    pair, arr = (0.5, 0.25), np.array([0.5, 0.25])
    path = tmp_path / "r.mcap"
    rec = Recorder(path)
    with pytest.raises(ValueError, match="has no step holder"):
        rec.step_holder(W.KIND_M)
    hold = rec.step_holder(W.KIND_W | W.KIND_M)
    with pytest.raises(RuntimeError, match="not open"):
        hold(0.0, (0.0, 0.0, 0.0), len(w), pair, arr, arr, arr, pair, w, M)
    with pytest.raises(ValueError, match="every value must be a real number.*at 2.0 s"):
        with rec:
            hold(0.0, (0.0, 0.0, 0.0), 1, pair, arr, arr, arr, pair, w, M)
            hold(1.0, (0.0, 0.0, 0.0), -2, pair, arr, arr, arr, pair, w, M)  # layout 0
            with pytest.raises(ValueError, match="non-finite pose"):
                hold(1.5, (math.nan, 0.0, 0.0), 1, pair, arr, arr, arr, pair, w, M)
            with pytest.raises(ValueError, match="simulated time"):
                hold(-1.0, (0.0, 0.0, 0.0), 1, pair, arr, arr, arr, pair, w, M)
            with pytest.raises(IndexError):
                hold(1.5, (0.0, 0.0, 0.0), len(w), pair, arr, arr, arr, pair, w, M)
            hold(2.0, (0.0, 0.0, 0.0), 1, pair, arr * 1j, arr, arr, pair, w, M)
    assert [(t, ns) for t, ns, _ in _messages(W.partial_path(path))] == [
        ("/tf", 0), ("/controller", 0), ("/tf", 10**9), ("/controller", 10**9)]


def _held_or_refused(tmp_path, name, kind, steps):
    """Each step through a step holder and through training_step, each in a recorder of
    its own: what each wrote, or the error's type and message."""
    out = []
    for way in ("held", "checked"):
        path = tmp_path / f"{name}_{way}.mcap"
        try:
            with Recorder(path) as rec:
                hold = rec.step_holder(kind)
                for t, pose, k, u_p, c_p, c_o, c, wheels, w, o in steps:
                    if way == "held":
                        hold(t, pose, k, u_p, c_p, c_o, c, wheels, w, o)
                        continue
                    lay = kind if k >= 0 else 0
                    parts = _checked_parts(lay, k, u_p, c_p, c_o, c, wheels, w, o)
                    rec.training_step(t, pose, k if k >= 0 else -1, lay,
                                      tuple(W.as_python(p) for p in parts))
            out.append(_messages(path))
        except (ValueError, TypeError, IndexError) as e:
            out.append((type(e).__name__, str(e)[:40]))
    return out


@pytest.mark.parametrize("case", ["c_p of 1", "c_p of 3", "u_p of 3", "wheels of 3", "w of 1 column",
                                  "w of 3 columns", "M of 3x3", "c of 3 columns", "float32 time",
                                  "lists", "float16 arrays", "np.int64 winner", "winner -2"])
def test_the_step_holder_takes_only_what_it_can_hold_as_training_step_would(tmp_path, case):
    """Numbers of other sizes, types or a time that is not a float go the checked way: the
    holder writes what training_step writes for them, or refuses as it does (the kernel
    reads no number it has not checked the size of)."""
    rng = np.random.default_rng(7)
    w, M, c_out = _neurons(rng, 4)
    kind = W.KIND_W | (W.KIND_C if case.startswith("c of") else W.KIND_M)
    pair, arr = (0.5, 0.25), np.array([0.5, -0.25])
    step = dict(t=1.0, pose=(0.1, 0.2, 0.3), k=2, u_p=pair, c_p=arr, c_o=arr * 2, c=arr * 3,
                wheels=pair, w=w, o=c_out if kind & W.KIND_C else M)
    change = {"c_p of 1": {"c_p": np.array([5.0])}, "c_p of 3": {"c_p": np.array([1.0, 2.0, 3.0])},
              "u_p of 3": {"u_p": (0.1, 0.2, 0.3)}, "wheels of 3": {"wheels": (0.1, 0.2, 0.3)},
              "w of 1 column": {"w": w[:, :1].copy()}, "w of 3 columns": {"w": rng.normal(size=(4, 3))},
              "M of 3x3": {"o": rng.normal(size=(4, 3, 3))},
              "c of 3 columns": {"o": rng.normal(size=(4, 3))},
              "float32 time": {"t": np.float32(153.089)},
              "lists": {"c_p": [0.5, 0.25], "u_p": [0.1, 0.2]},
              "float16 arrays": {"c_p": arr.astype(np.float16), "c_o": arr.astype(np.float16)},
              "np.int64 winner": {"k": np.int64(3)}, "winner -2": {"k": -2}}[case]
    steps = [tuple({**step, "t": 0.0}.values()), tuple({**step, **change}.values()),
             tuple({**step, "t": 2.0}.values())]
    held, checked = _held_or_refused(tmp_path, "x", kind, steps)
    assert held == checked


def test_a_held_log_message_is_the_one_logged_at_once(tmp_path):
    """A /log message held among training steps (built at the flush) has the bytes of one
    logged with nothing held."""
    pose, pair = (0.0, 0.0, 0.0), [0.5, 0.25]
    with Recorder(tmp_path / "a.mcap") as rec:
        rec.log(0.5, "WARNING", "contact with wall/w1 (état)", name="contact", file="x.py", line=7)
    with Recorder(tmp_path / "b.mcap") as rec:
        rec.training_step(0.25, pose, 1, W.KIND_W, (pair,) * 6)
        rec.log(0.5, "WARNING", "contact with wall/w1 (état)", name="contact", file="x.py", line=7)
    held = [m for m in _messages(tmp_path / "b.mcap") if m[0] == "/log"]
    assert held == _messages(tmp_path / "a.mcap")
