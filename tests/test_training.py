"""Training and the fixed test through the architecture: learning helps, runs repeat exactly."""

from __future__ import annotations

import dataclasses

import pandas as pd
import pytest

from hybridnav.analysis import metrics
from hybridnav.control.ekm import EKM
from hybridnav.experiments import protocols
from hybridnav.experiments.config import load_experiment


def small_cfg(steps=3000, n_targets=10):
    cfg = load_experiment("configs/paper.yaml")
    return dataclasses.replace(
        cfg,
        training=dataclasses.replace(cfg.training, steps=steps, snapshot_every=steps),
        ekm=dataclasses.replace(cfg.ekm, schedule_steps=steps),
        test=dataclasses.replace(cfg.test, n_targets=n_targets),
    )


@pytest.mark.parametrize("method", ["indirect", "direct"])
def test_short_training_lowers_E(tmp_path, method):
    """10,000 steps (schedule compressed to them) at least halve E on 10 test targets. The
    direct map, whose N(0, 5^2) commands start small, needs them: at 3000 steps its E had
    risen (0.17 -> 0.32 m, seed 0), at 10,000 it is 0.022 m."""
    cfg = small_cfg(steps=10000)
    paths = protocols.train(cfg, method, 0, tmp_path, show_progress=False)
    assert [p.name for p in paths] == ["snap_000000.npz", "snap_010000.npz"]
    E = [metrics.E(protocols.evaluate(cfg, EKM.load(p)[0], seed=0)) for p in paths]
    assert E[1] < 0.5 * E[0], E


def test_same_seed_same_snapshot_bytes_other_seed_differs(tmp_path):
    cfg = small_cfg(steps=500)
    a = protocols.train(cfg, "indirect", 7, tmp_path / "a", show_progress=False)[-1]
    b = protocols.train(cfg, "indirect", 7, tmp_path / "b", show_progress=False)[-1]
    c = protocols.train(cfg, "indirect", 8, tmp_path / "c", show_progress=False)[-1]
    assert a.read_bytes() == b.read_bytes()
    assert a.read_bytes() != c.read_bytes()


def test_evaluation_is_deterministic_and_complete(tmp_path):
    cfg = small_cfg(steps=500, n_targets=5)
    snap = protocols.train(cfg, "indirect", 1, tmp_path, show_progress=False)[-1]
    ekm = EKM.load(snap)[0]
    d1 = protocols.evaluate(cfg, ekm, seed=1)
    d2 = protocols.evaluate(cfg, EKM.load(snap)[0], seed=1)
    assert len(d1) == 5 and d1.equals(d2)
    assert set(d1.reason) <= {"stopped", "step_cap"}
    # every target's trace has one entry per step and the distances are consistent
    for _, r in d1.iterrows():
        assert len(r.dist_min_m) == r.steps == len(r.dist_end_m)
        assert all(m <= e + 1e-12 for m, e in zip(r.dist_min_m, r.dist_end_m, strict=True))


def test_test_targets_fixed_and_validation_differs():
    cfg = load_experiment("configs/paper.yaml")
    t = protocols.test_targets(cfg.test)
    assert t == protocols.test_targets(cfg.test) and len(t) == 50
    assert t != protocols.test_targets(cfg.validation)
    xmin, ymin, xmax, ymax = cfg.test.region
    assert all(xmin <= x <= xmax and ymin <= y <= ymax for x, y in t)


def test_train_and_evaluate_write_their_mcap_logs_unless_told_not_to(tmp_path):
    from hybridnav.cli import main
    from hybridnav.recording import summarize

    base = ["--config", "configs/ci_small.yaml", "--method", "indirect", "--seed", "0", "--steps", "30"]
    assert main(["train", *base, "--out", str(tmp_path / "a")]) == 0
    s = summarize(tmp_path / "a" / "train.mcap")
    assert s["complete"] and s["message_counts"]["/controller"] == 15  # log_every 2
    assert "/robot/pose" not in s["message_counts"]  # a lean training log: /tf only
    assert main(["train", *base, "--out", str(tmp_path / "b"), "--no-mcap"]) == 0
    assert not list((tmp_path / "b").glob("*.mcap"))
    for snap in ("snap_000000.npz", "snap_000030.npz"):  # the log changes no result
        assert (tmp_path / "a" / snap).read_bytes() == (tmp_path / "b" / snap).read_bytes()
    snap = str(tmp_path / "a" / "snap_000030.npz")
    out = tmp_path / "e" / "step30.parquet"
    out.parent.mkdir()
    assert main(["evaluate", "--config", "configs/ci_small.yaml", "--snapshot", snap, "--out", str(out)]) == 0
    assert summarize(out.with_suffix(".mcap"))["complete"]
    assert main(["evaluate", "--config", "configs/ci_small.yaml", "--snapshot", snap,
                 "--out", str(tmp_path / "e" / "n.parquet"), "--no-mcap"]) == 0
    assert not (tmp_path / "e" / "n.mcap").exists()
    pd.testing.assert_frame_equal(pd.read_parquet(out), pd.read_parquet(tmp_path / "e" / "n.parquet"),
                                  check_exact=True)
    # the free world: every target-reaching tick (/tf, /controller), no avoidance-rate pose
    # or IR scan unless --full-log; the table is the same either way
    lean = summarize(out.with_suffix(".mcap"))["message_counts"]
    assert lean["/tf"] == lean["/controller"] > 0
    assert "/robot/pose" not in lean and "/sensors/ir" not in lean
    full = tmp_path / "e" / "f.parquet"
    assert main(["evaluate", "--config", "configs/ci_small.yaml", "--snapshot", snap,
                 "--out", str(full), "--full-log"]) == 0
    counts = summarize(full.with_suffix(".mcap"))["message_counts"]
    assert counts["/sensors/ir"] == counts["/robot/pose"] == counts["/tf"] > 7 * lean["/tf"]
    assert counts["/controller"] == lean["/controller"]
    pd.testing.assert_frame_equal(pd.read_parquet(out), pd.read_parquet(full), check_exact=True)


def test_one_evaluate_of_several_snapshots_equals_one_run_each(tmp_path):
    # the DAG's evaluate job: every snapshot of a trial in one process, {step} from the name
    from hybridnav.cli import main

    base = ["--config", "configs/ci_small.yaml"]
    assert main(["train", *base, "--method", "direct", "--seed", "1", "--steps", "20",
                 "--out", str(tmp_path / "t"), "--no-mcap"]) == 0
    snaps = sorted(str(p) for p in (tmp_path / "t").glob("snap_*.npz"))
    assert len(snaps) == 2
    assert main(["evaluate", *base, "--snapshot", *snaps,
                 "--out", str(tmp_path / "all" / "step{step}.parquet")]) == 0
    for snap, step in zip(snaps, (0, 20), strict=True):
        one = tmp_path / "one" / f"step{step}.parquet"
        assert main(["evaluate", *base, "--snapshot", snap, "--out", str(one), "--no-mcap"]) == 0
        assert (tmp_path / "all" / f"step{step}.parquet").read_bytes() == one.read_bytes()
        assert (tmp_path / "all" / f"step{step}.mcap").is_file()


def test_holdout_out_equals_a_second_call_with_set_holdout(tmp_path):
    """The DAG's evaluate job also tests the last snapshot on the holdout set in the same
    process (--holdout-out): its parquet and log are those of `--set holdout`, byte for byte."""
    from hybridnav.cli import main

    base = ["--config", "configs/ci_small.yaml"]
    assert main(["train", *base, "--method", "indirect", "--seed", "0", "--steps", "20",
                 "--out", str(tmp_path / "t"), "--no-mcap"]) == 0
    snaps = sorted(str(p) for p in (tmp_path / "t").glob("snap_*.npz"))
    assert main(["evaluate", *base, "--snapshot", *snaps, "--out", str(tmp_path / "a" / "s{step}.parquet"),
                 "--holdout-out", str(tmp_path / "a" / "holdout.parquet")]) == 0
    assert main(["evaluate", *base, "--snapshot", snaps[-1], "--set", "holdout",
                 "--out", str(tmp_path / "b" / "holdout.parquet")]) == 0
    for name in ("holdout.parquet", "holdout.mcap"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
    assert len(pd.read_parquet(tmp_path / "a" / "holdout.parquet")) == load_experiment(
        "configs/ci_small.yaml").holdout.n_targets


def test_train_test_out_equals_a_separate_evaluate(tmp_path):
    """The sweep trial's one process (train --test-out) writes the parquet that a second
    process, `evaluate --snapshot FINAL --no-mcap`, writes: byte for byte, no log."""
    from hybridnav.cli import main

    base = ["--config", "configs/ci_small.yaml", "--method", "direct", "--seed", "1", "--steps", "20"]
    assert main(["train", *base, "--out", str(tmp_path / "a"), "--no-mcap",
                 "--test-out", str(tmp_path / "a" / "test.parquet")]) == 0
    assert main(["train", *base, "--out", str(tmp_path / "b"), "--no-mcap"]) == 0
    assert main(["evaluate", "--config", "configs/ci_small.yaml", "--snapshot",
                 str(tmp_path / "b" / "snap_000020.npz"), "--out", str(tmp_path / "b" / "test.parquet"),
                 "--no-mcap"]) == 0
    assert (tmp_path / "a" / "test.parquet").read_bytes() == (tmp_path / "b" / "test.parquet").read_bytes()
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == [
        "snap_000000.npz", "snap_000020.npz", "test.parquet"]


def test_training_log_has_one_event_per_ended_target(tmp_path):
    """The training MCAP says when each training checkpoint ended (stopped or step cap),
    as the test's log does: one /log "target_ended" per target the snapshot counts."""
    from hybridnav.experiments.logging import training_logger_factory
    from hybridnav.recording import iter_messages

    cfg = small_cfg(steps=300)
    log = tmp_path / "train.mcap"
    snap = protocols.train(cfg, "indirect", 0, tmp_path / "run", show_progress=False,
                           logger_factory=training_logger_factory(log, cfg, "indirect", 0))[-1]
    done = EKM.load(snap)[1]["meta"]["targets_done"]
    ended = [(t, m["message"]) for _, _, t, m in iter_messages(log, topics=["/log"])
             if m["name"] == "target_ended"]
    assert done > 2 and len(ended) == done
    assert [int(msg.split()[1]) for _, msg in ended] == list(range(done))
    assert all(("(stopped)" in msg or "(step_cap)" in msg) and " mm after " in msg
               for _, msg in ended)
    assert [t for t, _ in ended] == sorted(t for t, _ in ended)
    # the logger calls come in time order, so the file is too (what recovery reads)
    from mcap.reader import make_reader

    with open(log, "rb") as f:
        times = [m.log_time for _, _, m in make_reader(f).iter_messages(log_time_order=False)]
    assert len(times) > 2 * 300 // cfg.training.log_every and times == sorted(times)


def test_attributable_predicate():
    from hybridnav.architecture import attributable

    assert attributable((20.0, 20.0), (0, 0), 0.0)  # off: every move trains
    assert attributable((20.0, 20.0), (18, 20), 2.0)
    assert not attributable((20.0, 20.0), (0, 20), 16.0)  # left wheel coasts down 20 units
    assert not attributable((0.0, 0.0), (0, -17), 16.0)  # right wheel spins up 17 units
    assert attributable((-3.5, 4.0), (5, -5), 9.0)


def test_attributable_moves_switch_skips_moves_and_changes_the_map(tmp_path):
    """Off (0, the paper): every move trains and the snapshot says so. On: the moves
    that start far from their command are counted as skipped and left out of Eqs. 6-8."""
    cfg = small_cfg(steps=400)
    on = dataclasses.replace(cfg, training=dataclasses.replace(
        cfg.training, attributable_within_units=4.0))
    a = protocols.train(cfg, "indirect", 3, tmp_path / "off", show_progress=False)[-1]
    b = protocols.train(on, "indirect", 3, tmp_path / "on", show_progress=False)[-1]
    ekm_a, head_a = EKM.load(a)
    ekm_b, head_b = EKM.load(b)
    assert head_a["meta"]["moves_skipped"] == 0
    assert 0 < head_b["meta"]["moves_skipped"] < 400
    assert ekm_a.step == ekm_b.step  # skipped moves still count as training steps
    assert not (ekm_a.w == ekm_b.w).all()


def test_train_from_an_initial_map(tmp_path):
    """protocols.train(initial=...) trains the given map instead of a fresh one."""
    cfg = small_cfg(steps=50)
    fresh = protocols.new_ekm(cfg, "indirect", 5)
    fresh.M[:] = 0.0  # a map of one's own: commands nothing, so the robot never moves
    a = protocols.train(cfg, "indirect", 5, tmp_path / "a", show_progress=False, initial=fresh)
    b = protocols.train(cfg, "indirect", 5, tmp_path / "b", show_progress=False)
    ekm_a, ekm_b = EKM.load(a[0])[0], EKM.load(b[0])[0]
    assert not ekm_a.M.any() and ekm_b.M.any()  # the step-0 snapshot is the initial map
    with pytest.raises(ValueError, match="direct"):
        protocols.train(cfg, "direct", 5, tmp_path / "c", show_progress=False, initial=fresh)


class _Recorder:
    """A target-reaching module that drives 2 units straight ahead (or back, for a target
    behind) until the target is within 15 mm, then commands zero; it records what
    training hands it."""

    method = "indirect"

    def __init__(self):
        self.step = 0
        self.trained: list[tuple[float, float, tuple[float, float]]] = []

    def control(self, alpha, d):
        import numpy as np

        if d < 0.015:
            return np.zeros(2), -1
        return np.full(2, 2.5 if abs(alpha) < 1.5 else -2.5), -1

    def train(self, v_alpha, v_d, c_p):
        self.trained.append((v_alpha, v_d, tuple(float(c) for c in c_p)))
        self.step += 1

    def skip(self):
        self.step += 1


def _train_with(cfg, module, steps):
    from hybridnav.architecture import Architecture, TargetSequence
    from hybridnav.sim import Simulation

    targets = iter([(0.05, 0.0), (0.1, 0.0), (0.3, 0.0)])
    t = cfg.training
    mission = TargetSequence(targets, t.step_cap, settle=t.zero_step == "execute",
                             start_xy=(0.0, 0.0), keep_records=True, reach_m=t.checkpoint_reach_m)
    with Simulation(cfg.load_train_world(), cfg.load_robot(),
                    protocols.seed_streams(0)[protocols.STREAM_SIM]) as sim:
        Architecture(sim, module, cfg.architecture, mission, rng=protocols.seed_streams(0)[3],
                     train=True).run(max_steps=steps, stop_when_done=False)
    return mission


@pytest.mark.parametrize("zero_step", ["next_checkpoint", "execute"])
def test_zero_step_is_executed_and_trained_only_when_asked(zero_step):
    """training.zero_step: with "next_checkpoint" the next checkpoint's command replaces a
    zero at once, so Eqs. 6-8 never see a zero move (the direct map that never learns to
    stop, issue 12); with "execute" the zero step is carried out and trained on."""
    cfg = small_cfg()
    cfg = dataclasses.replace(cfg, training=dataclasses.replace(cfg.training, zero_step=zero_step))
    module = _Recorder()
    mission = _train_with(cfg, module, 12)
    zeros = [t for t in module.trained if t[2] == (0.0, 0.0)]
    ended = [r.reason for r in mission.records]
    assert ended[:2] == ["stopped", "stopped"]
    if zero_step == "execute":
        assert len(zeros) == 2  # one zero move per stopped checkpoint ...
        assert all(v_d < 0.004 for _, v_d, _ in zeros)  # ... in which the robot coasts to rest
    else:
        assert zeros == []


def test_training_checkpoint_reach_ends_a_checkpoint_when_within_reach():
    cfg = small_cfg()
    cfg = dataclasses.replace(cfg, training=dataclasses.replace(cfg.training, checkpoint_reach_m=0.03))
    mission = _train_with(cfg, _Recorder(), 12)
    assert [r.reason for r in mission.records][:2] == ["reached", "reached"]
    assert all(min(r.dist_min_m) <= 0.03 for r in mission.records[:2])
