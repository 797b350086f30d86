"""The scenarios of §3.2: every registered scenario runs and writes a complete summary,
the planner's first plan and replan, the CLI (--world, errors), variants, determinism.

Most tests drive the robot with an inverse-kinematics stand-in for a trained map, so the
scenario machinery is tested independently of the EKM; ``test_trained_indirect_map_*``
(slow) runs the real thing with a paper-scale indirect map.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from hybridnav.cli import main
from hybridnav.core.world import load_world
from hybridnav.experiments import protocols
from hybridnav.experiments import scenarios as S
from hybridnav.experiments.config import load_experiment

CONFIG = "configs/paper.yaml"
CUSTOM = "configs/worlds/custom_example.yaml"
THREE = ["static_obstacle", "moving_obstacle", "changed_environment"]


class InverseKinematicsMap:
    """Stand-in for a trained map: turn on the spot toward a target more than
    ``turn_rad`` off the heading, else the constant-speed arc through it in one step
    (fused through beta, clipped at c* = limit / beta). Not the paper's controller."""

    method = "direct"
    step = 0
    w = np.zeros((1, 2))
    c = np.zeros((1, 2))

    def __init__(self, robot, beta, period_s=1.024, turn_rad=0.3):
        self.robot, self.beta, self.T, self.turn = robot, beta, period_s, turn_rad
        self.c_star = robot.speed_limit_units / beta

    def control(self, alpha, d):
        r = self.robot
        if d < 0.002:  # within 2 mm: stop (turning to face a point under the robot never ends)
            return np.zeros(2), 0
        if abs(alpha) > self.turn:
            v, w = 0.0, alpha / self.T
        else:
            s = d if abs(alpha) < 1e-9 else d * alpha / math.sin(alpha)
            v, w = s / self.T, 2.0 * alpha / self.T
        half = 0.5 * r.axle_length_m
        c = np.array([v - w * half, v + w * half]) / r.speed_unit_m_s / self.beta
        m = np.max(np.abs(c))
        if m > self.c_star:
            c *= self.c_star / m
        return c, 0



@pytest.fixture(scope="module")
def ik(cfg):
    return InverseKinematicsMap(cfg.load_robot(), cfg.architecture.beta)


@pytest.fixture(scope="module")
def runs(cfg, ik, tmp_path_factory):
    out = tmp_path_factory.mktemp("scenarios")
    return {n: (S.run_scenario(cfg, S.scenario_world(cfg, n), ik, seed=0, out_dir=out / n, name=n),
                out / n) for n in THREE}


@pytest.fixture(scope="module")
def snapshot(cfg, tmp_path_factory):
    """A (barely trained) snapshot file for the CLI tests."""
    p = tmp_path_factory.mktemp("snap") / "snap.npz"
    protocols.new_ekm(cfg, "indirect", 0).save(p, {"method": "indirect", "seed": 0})
    return p


def test_registry_has_the_three_scenarios():
    assert set(THREE) <= set(S.SCENARIOS)
    for n in THREE:
        assert S.SCENARIOS[n].doc  # variant ranges documented


@pytest.mark.parametrize("name", THREE)
def test_scenario_writes_complete_summary(runs, name):
    s, out = runs[name]
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk == json.loads(json.dumps(s))
    assert set(S.SUMMARY_KEYS) <= set(on_disk)
    assert on_disk["scenario"] == name
    n = len(on_disk["checkpoints"])
    assert len(on_disk["checkpoints_reached"]) == n == len(on_disk["checkpoint_distances_m"])
    assert on_disk["success"] == (all(on_disk["checkpoints_reached"]) and on_disk["stopped_at_goal"]
                                  and on_disk["contacts"] == 0)
    traj = pd.read_parquet(out / "trajectory.parquet")
    for col in ("t_s", "x", "y", "theta", "c_l", "c_r", "contacts", "clearance_m"):
        assert col in traj
    assert np.all(np.diff(traj["t_s"]) > 0)
    assert on_disk["min_clearance_m"] == pytest.approx(traj["clearance_m"].min())
    assert isinstance(json.loads((out / "events.json").read_text()), list)
    assert not list(out.glob("*.tmp")) and not list(out.glob(".*.tmp"))


# The first plan: the left doorway, the lower doorway (each 110 mm wide, too narrow for
# a checkpoint at its centre to be as far from the jambs as the avoidance acts, so one
# before it and one after it on its centre line, 57 mm from the wall line), the goal.
FIRST_PLAN = [(-0.232, 0.0), (-0.108, 0.0), (0.108, -0.11), (0.232, -0.11), (0.36, -0.04)]


@pytest.mark.parametrize("name", THREE)
def test_first_plan_is_doorway_lower_doorway_goal(runs, name):
    s, _ = runs[name]
    assert np.allclose(s["first_plan"], FIRST_PLAN, atol=1e-9)


def test_moving_obstacle_is_in_the_trajectory(runs):
    traj = pd.read_parquet(runs["moving_obstacle"][1] / "trajectory.parquet")
    r = np.hypot(traj["circler_x"] - 0.0, traj["circler_y"] + 0.02)
    assert np.allclose(r, 0.08)


def test_changed_environment_replans_through_the_upper_doorway(runs):
    s, out = runs["changed_environment"]
    assert s["replans"] >= 1
    assert any(np.allclose(c["xy"], (0.108, -0.11)) for c in s["replaced_checkpoints"])
    assert any(np.allclose(c, (0.108, 0.11)) for c in s["checkpoints"])  # before the upper doorway
    kinds = [e["kind"] for e in json.loads((out / "events.json").read_text())]
    i_door, i_plan = kinds.index("door"), kinds.index("replan")
    # checkpoints 0 and 1 (through the left doorway) -> the door closes -> a replan
    assert kinds[:i_door].count("checkpoint_reached") == 2 and i_door < i_plan


def test_stand_in_map_completes_the_scenarios(runs):
    """With a good controller every checkpoint is reached and the robot stops at the goal
    (contacts are not asserted: the stand-in grazes doorway jambs in some variants)."""
    for n in THREE:
        s, _ = runs[n]
        assert all(s["checkpoints_reached"]) and s["stopped_at_goal"], (n, s["checkpoint_distances_m"])


def test_door_rules_from_the_world_file(cfg):
    w = S.scenario_world(cfg, "changed_environment")
    events, triggers = S.door_rules(w)
    assert events == [] and triggers == {1: [("lower_door", False)]}
    events, triggers = S.door_rules(load_world(CUSTOM))
    assert events == [(1.0, "lower_gate", False)] and triggers == {}


def test_planner_hides_unknown_obstacles(cfg):
    w = S.scenario_world(cfg, "static_obstacle")
    p = S.make_planner(w, 0.0275, S.checkpoint_clearance_m(cfg.load_robot(), 0.005))
    # the static box sits on the straight line between the doorways; the planner ignores it
    assert np.allclose(p((-0.108, 0.0), frozenset()), FIRST_PLAN[2:], atol=1e-9)


def test_same_seed_same_run(cfg, ik):
    w = S.scenario_world(cfg, "moving_obstacle")
    a = S.simulate(cfg, w, ik, seed=5)
    b = S.simulate(cfg, w, ik, seed=5)
    for s in (a.summary, b.summary):
        s.pop("wall_time_s")
    assert a.summary == b.summary
    pd.testing.assert_frame_equal(a.trajectory, b.trajectory)


def test_decapitated_heads_for_the_goal(cfg, ik):
    import dataclasses

    c = dataclasses.replace(cfg, architecture=dataclasses.replace(cfg.architecture, use_planner=False))
    s = S.simulate(c, S.scenario_world(cfg, "changed_environment"), ik, seed=0).summary
    assert s["first_plan"] == [[0.36, -0.04]] and s["replans"] == 0


def test_variants(cfg, ik, tmp_path):
    res = S.run_variants(cfg, "moving_obstacle", ik, 2, seed=3, out_dir=tmp_path)
    on_disk = json.loads((tmp_path / "variants.json").read_text())
    assert on_disk["n"] == 2 and len(on_disk["variants"]) == 2
    assert on_disk["success_rate"] == res["success_rate"]
    assert set(on_disk["ranges"]) >= {"phase_deg", "speed_factor"}
    ps = [v["params"] for v in on_disk["variants"]]
    assert ps[0] != ps[1]
    for p in ps:
        assert 0 <= p["phase_deg"] < 360 and 0.75 <= p["speed_factor"] <= 1.25
    assert (tmp_path / "variant_000" / "summary.json").is_file()


def _without_wall_time(obj):
    if isinstance(obj, dict):
        return {k: _without_wall_time(v) for k, v in obj.items() if k != "wall_time_s"}
    if isinstance(obj, list):
        return [_without_wall_time(v) for v in obj]
    return obj


def test_with_variants_equals_a_second_call_with_variants(tmp_path):
    """The DAG's scenario job: the run, then its variants in the same process; every file is
    the one a second call (--variants K --out OUT/variants) writes, byte for byte, but for
    the measured wall times of the summaries."""
    base = ["moving_obstacle", "--config", "configs/ci_small.yaml", "--baseline", "proportional", "--seed", "0"]
    assert main(["scenario", *base, "--with-variants", "2", "--out", str(tmp_path / "one")]) == 0
    assert main(["scenario", *base, "--out", str(tmp_path / "two")]) == 0
    assert main(["scenario", *base, "--variants", "2", "--out", str(tmp_path / "two" / "variants")]) == 0
    files = sorted(p.relative_to(tmp_path / "one") for p in (tmp_path / "one").rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(tmp_path / "two") for p in (tmp_path / "two").rglob("*") if p.is_file())
    assert any(f.name == "variants.json" for f in files) and any(f.suffix == ".mcap" for f in files)
    for f in files:
        a, b = (tmp_path / "one" / f), (tmp_path / "two" / f)
        if f.suffix == ".json":
            assert _without_wall_time(json.loads(a.read_text())) == _without_wall_time(json.loads(b.read_text())), f
        else:
            assert a.read_bytes() == b.read_bytes(), f


def test_static_variant_jitter_within_range(cfg):
    w = S.scenario_world(cfg, "static_obstacle")
    for vw, params, _ in S.variant_worlds(w, S.SCENARIOS["static_obstacle"].sample, 10, seed=0):
        box = next(b for b in vw.boxes if b.name == "static_box")
        assert abs(box.center[0] - 0.0) <= 0.02 and abs(box.center[1] + 0.055) <= 0.02
        assert box.center == pytest.approx((params["box_dx_m"], -0.055 + params["box_dy_m"]))


# ------------------------------------------------------------------ the CLI


def test_cli_custom_world(snapshot, tmp_path, capsys):
    out = tmp_path / "custom"
    rc = main(["scenario", "custom", "--world", CUSTOM, "--model", str(snapshot), "--out", str(out)])
    assert rc == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["world"] == "custom_example" and set(S.SUMMARY_KEYS) <= set(s)
    assert "custom_example seed 0" in capsys.readouterr().out


def test_custom_world_with_stand_in_map_replans(cfg, ik):
    s = S.simulate(cfg, load_world(CUSTOM), ik, seed=0, name="custom").summary
    # through the upper doorway: a checkpoint after it on its centre line y = 0.1
    assert s["replans"] >= 1 and any(c[0] > 0 and np.isclose(c[1], 0.1) for c in s["checkpoints"][:-1])


def test_cli_unknown_scenario(snapshot, tmp_path, capsys):
    rc = main(["scenario", "nowhere", "--model", str(snapshot), "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1
    for n in THREE:
        assert n in err
    assert not (tmp_path / "x").exists()


def test_cli_missing_snapshot(tmp_path, capsys):
    rc = main(["scenario", "static_obstacle", "--model", str(tmp_path / "none.npz"), "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert rc == 2 and "snapshot not found" in err and err.count("\n") == 1


def test_cli_custom_needs_world(snapshot, tmp_path, capsys):
    assert main(["scenario", "custom", "--model", str(snapshot), "--out", str(tmp_path / "x")]) == 2


# ------------------------------------------------------------------ with a trained map


@pytest.fixture(scope="session")
def paper_indirect(tmp_path_factory):
    cfg = load_experiment(CONFIG)
    out = tmp_path_factory.mktemp("paper_indirect")
    paths = protocols.train(cfg, "indirect", 0, out, show_progress=False)
    from hybridnav.control.ekm import EKM

    return EKM.load(paths[-1])[0]


# The shipped seed-0 map (configs/paper.yaml) in the nominal runs (the DAG's
# results/scenarios/indirect/*/summary.json, failure_causes): at the first checkpoint, before
# the left doorway, it stalls 19 mm away with the checkpoint abeam (the map's c_p there,
# (0.9, 0.0) units, is so small that avoidance's c_o, (-4.4, 0.1), cancels it in Eq. 10:
# trajectory.parquet at t = 4.4-6.1 s), the mission gives that checkpoint up, and the robot
# passes the doorways within 5 mm. In static_obstacle it stops 4.3 mm from the goal; in
# moving_obstacle and changed_environment it gives up the fourth checkpoint, beyond the
# second doorway, 0.12 m away (no progress, or stalled), and still stops within 1.3 mm of
# the goal.
# Strict: a marker comes off when the map gets through.
GIVES_UP_THE_FOURTH_CHECKPOINT = pytest.mark.xfail(
    strict=True, reason="seed-0 map: gives up the fourth checkpoint 0.12 m away (and the first "
    "19 mm away); see docs/findings.md")


@pytest.mark.slow
@pytest.mark.parametrize("name", [
    "static_obstacle",
    pytest.param("moving_obstacle", marks=GIVES_UP_THE_FOURTH_CHECKPOINT),
    pytest.param("changed_environment", marks=GIVES_UP_THE_FOURTH_CHECKPOINT),
])
def test_trained_indirect_map_gets_through_the_rooms(cfg, paper_indirect, name, tmp_path):
    """Paper-scale indirect map: through both doorways to within 5 cm of the goal (an
    untrained or broken map stays in the first room)."""
    s = S.run_scenario(cfg, S.scenario_world(cfg, name), paper_indirect, seed=0, out_dir=tmp_path, name=name)
    cps = s["checkpoint_distances_m"]
    assert all(d is not None and d < 0.05 for d in cps), cps
    assert s["final_error_m"] is not None and s["final_error_m"] < 0.05, s["final_error_m"]


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="the paper's claim, not yet reproduced: the seed-0 map "
                   "stalls 19 mm from its first checkpoint, which the mission gives up, in every "
                   "scenario (avoidance cancels its small command); see docs/findings.md. "
                   "strict: this test fails once the scenario succeeds, so the marker comes off")
@pytest.mark.parametrize("name", THREE)
def test_trained_indirect_map_completes_scenario(cfg, paper_indirect, name, tmp_path):
    """Paper-scale indirect map: every checkpoint reached, stopped at the goal, no contact."""
    s = S.run_scenario(cfg, S.scenario_world(cfg, name), paper_indirect, seed=0, out_dir=tmp_path, name=name)
    assert all(s["checkpoints_reached"]), s["checkpoint_distances_m"]
    assert s["stopped_at_goal"], s["final_error_m"]
    assert s["contacts"] == 0, s["contact_events"]
    assert s["success"]


# ------------------------------------------------------------------ why a run failed (issue 21)


def _traj(t, x, y, cl, cr):
    return pd.DataFrame({"t_s": t, "x": x, "y": y, "c_l": cl, "c_r": cr})


def test_failure_analysis_names_each_cause_in_time_order():
    t = np.arange(0.0, 120.01, 0.128)
    traj = _traj(t, 0.36 + 0.02 * np.cos(t), -0.04 + 0.02 * np.sin(t), np.full(t.size, -5.0),
                 np.full(t.size, -3.0))
    summary = {"checkpoints": [[0.0, 0.0], [0.36, -0.04]], "checkpoints_reached": [False, False],
               "checkpoint_distances_m": [0.012, 0.015], "contact_events": [{"t_s": 30.0, "body": "walls"}],
               "stopped_pursuing_goal": False, "stopped_at_goal": False, "end_reason": "time_limit",
               "sim_time_s": 120.0, "success": False}
    events = [{"t_s": 10.0, "kind": "checkpoint_given_up", "index": 0, "x": 0.0, "y": 0.0}]
    fa = S.failure_analysis(summary, events, traj)
    kinds = [c["kind"] for c in fa["failure_causes"]]
    assert kinds == ["gave_up_checkpoint", "contact", "circling_at_goal"] and fa["failure"] == kinds[0]
    given, contact, circling = fa["failure_causes"]
    assert given["closest_m"] == 0.012 and contact["travel"] == "backward"
    assert 0.0 <= circling["distance_m"]["min"] <= circling["distance_m"]["max"] <= 0.021
    # the same circles while checkpoint 0, 0.36 m away, is still pursued: not circling it
    fa = S.failure_analysis({**summary, "contact_events": []}, [], traj)
    assert [c["kind"] for c in fa["failure_causes"]] == ["time_limit"]
    near = _traj(t, 0.02 * np.cos(t), 0.02 * np.sin(t), np.full(t.size, 3.0), np.full(t.size, -3.0))
    fa = S.failure_analysis({**summary, "contact_events": []}, [], near)
    assert fa["failure"] == "circling_at_checkpoint" and fa["failure_causes"][0]["index"] == 0
    # standing still at the time limit is being stuck, not circling
    still = _traj(t, np.full(t.size, 0.1), np.zeros(t.size), np.zeros(t.size), np.zeros(t.size))
    fa = S.failure_analysis({**summary, "contact_events": []}, [], still)
    assert fa["failure"] == "stuck" and fa["failure_causes"][0]["pursuing"] == "checkpoint 0"
    stop = {**summary, "contact_events": [], "stopped_pursuing_goal": True, "end_reason": "done",
            "final_error_m": 0.009}
    assert S.failure_analysis(stop, events, still)["failure_causes"][-1]["kind"] == "stopped_short_of_goal"
    assert S.failure_analysis({**stop, "success": True}, [], still) == {"failure": None, "failure_causes": []}


def test_every_variant_writes_a_lean_log(cfg, ik, tmp_path):
    """run_variants: each variant's run.mcap, without /robot/pose (in /tf), pose and IR every
    second avoidance tick, the outcome in /log; `hybridnav inspect` and `plot` read it."""
    from hybridnav.recording import read_topic, summarize

    S.run_variants(cfg, "static_obstacle", ik, 1, seed=3, out_dir=tmp_path)
    d = tmp_path / "variant_000"
    s = json.loads((d / "summary.json").read_text())
    log = d / "run.mcap"
    assert log.is_file()
    assert set(summarize(log)["topics"]) == {"/tf", "/sensors/ir", "/controller", "/log", "/scene"}
    tf = read_topic(log, "/tf")
    traj = pd.read_parquet(d / "trajectory.parquet")
    assert abs(len(tf) - len(traj) / 2) <= 2  # every second 0.128 s sample
    assert "outcome" in " ".join(read_topic(log, "/log")["message"].astype(str))
    assert main(["inspect", str(log)]) == 0
    assert main(["plot", str(d)]) == 0
    assert json.loads((d / "plot.json").read_text())["failure"] == s["failure"]
    meta = summarize(log)["metadata"]["hybridnav"]
    assert (meta["run"], meta["variant"], meta["scenario"]) == ("scenario_variant", 0, "static_obstacle")


def test_variants_without_mcap_write_no_log(cfg, ik, tmp_path):
    """mcap=False: no variant gets a log, neither its lean one nor run_scenario's full one."""
    import dataclasses

    world = dataclasses.replace(S.scenario_world(cfg, "static_obstacle"), time_limit_s=2.0)
    S.run_variants(cfg, "static_obstacle", ik, 1, seed=3, out_dir=tmp_path, world=world, mcap=False)
    d = tmp_path / "variant_000"
    assert (d / "summary.json").is_file() and not list(d.glob("*.mcap*"))
