"""The baselines (hybridnav/control/baselines.py, hybridnav/experiments/baselines.py): the
motion model they plan with is the simulator's, the oracle and the DWA choose what they
should, every one is deterministic, and they run through the paper's protocols."""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import forked_cli
import numpy as np
import pytest
from conftest import proportional

from hybridnav.control.baselines import DynamicWindow, KinematicOracle, Proportional
from hybridnav.control.motion_model import MotionModel
from hybridnav.core.kinematics import arc_step, speed_response
from hybridnav.experiments import protocols
from hybridnav.experiments import scenarios as S
from hybridnav.experiments.baselines import BASELINES, make_baseline

ROOT = Path(__file__).resolve().parents[1]



@pytest.fixture(scope="module")
def robot(cfg):
    return cfg.load_robot()


def scalar_rollout(robot, v0, cmd, n):
    """The simulator's per-step motor response and arc, one candidate at a time."""
    gain, dv = robot.motor_gains()
    vl, vr = v0
    x = y = th = 0.0
    for _ in range(n):
        vl, vr = speed_response(vl, cmd[0], gain, dv), speed_response(vr, cmd[1], gain, dv)
        v, w = 0.5 * (vl + vr), (vr - vl) / robot.axle_length_m
        x, y, th = arc_step(x, y, th, v, w, robot.physics_dt_s)
    return x, y, th, (vl, vr)


@pytest.mark.parametrize("robot_file", ["khepera.yaml", "khepera_position_mode.yaml"])
def test_the_vectorised_model_is_the_scalar_motor_and_arc(robot_file):
    from hybridnav.core.robot import load_robot

    robot = load_robot(ROOT / "configs" / "robots" / robot_file)
    m = MotionModel.from_robot(robot)
    rng = np.random.default_rng(3)
    unit = robot.speed_unit_m_s
    v0 = rng.integers(-20, 21, (12, 2)) * unit
    cmd = rng.integers(-20, 21, (12, 2)) * unit
    r = m.rollout(v0, cmd, 64)
    for i in range(12):
        x, y, th, v = scalar_rollout(robot, v0[i], cmd[i], 64)
        assert r.x[i] == pytest.approx(x, abs=1e-12) and r.y[i] == pytest.approx(y, abs=1e-12)
        assert r.theta[i] == pytest.approx(th, abs=1e-12)
        assert tuple(r.v[i]) == pytest.approx(v, abs=1e-15)


def test_the_model_predicts_the_simulated_robot_without_noise(cfg):
    """The oracle's prediction is where the simulated robot (no noise) ends in free space."""
    from hybridnav.sim import Simulation

    robot = dataclasses.replace(cfg.load_robot(), motion_noise=0.0)
    m = MotionModel.from_robot(robot)
    with Simulation(cfg.load_train_world(), robot, np.random.default_rng(0)) as sim:
        sim.command(7, 15)
        sim.step(64)
        sim.command(-3, 4)
        sim.step(64)
        pose = sim.pose
    unit = robot.speed_unit_m_s
    r1 = m.rollout(np.zeros(2), np.array([[7, 15]]) * unit, 64)
    r2 = m.rollout(r1.v, np.array([[-3, 4]]) * unit, 64, pose0=(r1.x, r1.y, r1.theta))
    assert (r2.x[0], r2.y[0], r2.theta[0]) == pytest.approx(pose, abs=1e-9)


def test_every_command_of_the_oracle_is_an_integer_after_fusion(cfg):
    o, _ = make_baseline(cfg, "oracle")
    beta = cfg.architecture.beta
    for a, d in ((0.0, 0.3), (2.5, 0.05), (-1.0, 0.01)):
        c, k = o.control(a, d)
        assert k == -1 and np.allclose(beta * c, np.round(beta * c), atol=1e-12)


def test_the_oracle_heads_for_a_target_and_stops_on_it(cfg):
    o, _ = make_baseline(cfg, "oracle")
    c, _ = o.control(0.0, 0.1)  # 10 cm straight ahead: forward, no turn
    assert c[0] > 0 and c[0] == c[1]
    o.reset()
    c, _ = o.control(1.2, 0.1)  # ahead on the left: the right wheel faster
    assert c[1] > c[0]
    o.reset()
    c, _ = o.control(0.3, 0.0002)  # 0.2 mm away, at rest: nothing gets nearer than standing
    assert not c.any()


def test_the_proportional_controller_turns_to_a_target_behind_and_the_reverse_one_backs(cfg):
    """The shipped proportional (reverse=False): a target behind is turned to on the spot
    (the wheels opposite, no backward speed); the baseline proportional_reverse drives to it
    backward; ahead they are the same controller."""
    fwd, back_ctrl = make_baseline(cfg, "proportional")[0], make_baseline(cfg, "proportional_reverse")[0]
    assert isinstance(back_ctrl, Proportional) and not fwd.reverse and back_ctrl.reverse
    assert not proportional(cfg).reverse  # the conftest helper builds the shipped one
    assert (fwd.method, back_ctrl.method) == ("proportional", "proportional_reverse")  # in summaries
    for alpha in (2.0, -2.5, math.pi):
        back, _ = back_ctrl.control(alpha, 0.2)
        assert back.sum() < 0  # the reverse one backs
        c, _ = fwd.control(alpha, 0.2)
        assert c[0] == -c[1] != 0 and math.copysign(1, c[1]) == math.copysign(1, alpha)
    for alpha in (0.0, 0.7, -1.5):
        assert np.array_equal(fwd.control(alpha, 0.2)[0], back_ctrl.control(alpha, 0.2)[0])


def test_the_proportional_controller_moves_on_until_the_smallest_move_gets_no_nearer(cfg):
    """Its proportional speed falls below the motors' dead zone 5.7 mm from a target
    (beta 0.8): there it sends the smallest command (1 unit after fusion) instead of one
    that rounds to zero short of the 5 mm reach; within 4.1 mm (half that move) it stops."""
    from hybridnav.core.kinematics import quantize_command

    p = proportional(cfg)
    beta = p.beta
    assert beta == 0.8
    for d in (0.0045, 0.0055, 0.0065):
        c, _ = p.control(0.0, d)
        assert max(abs(quantize_command(beta * v, 20)) for v in c) == 1
    c, _ = proportional(cfg, reverse=True).control(math.pi, 0.0055)  # behind: backward, the same minimum
    assert [quantize_command(beta * v, 20) for v in c] == [-1, -1]
    c, _ = p.control(math.pi, 0.0055)  # the shipped one turns to it on the spot first
    assert c[0] == -c[1] != 0
    assert not np.any(p.control(0.3, 0.0040)[0])  # the 1-unit move would end no nearer
    assert not np.any(p.control(0.0, 0.0025)[0])  # inside stop_m
    old = proportional(cfg, min_units=0.0)
    assert [quantize_command(beta * v, 20) for v in old.control(0.0, 0.0055)[0]] == [0, 0]
    c, _ = p.control(0.0, 0.05)  # far out: untouched by the minimum
    assert np.allclose(c, old.control(0.0, 0.05)[0])
    with pytest.raises(ValueError, match="beta"):
        Proportional(beta=0.0)


def test_the_noise_blind_oracle_dithers_where_the_noise_aware_one_stops(cfg, robot):
    """Why the oracle weighs the motion noise: without it, a tiny spin with a drift always
    promises to end nearer than standing still (docstring of KinematicOracle)."""
    period = round(cfg.architecture.target_reaching_period_s / robot.physics_dt_s)
    blind = KinematicOracle(MotionModel.from_robot(robot), period, cfg.architecture.beta, noise_aware=False)
    aware = KinematicOracle(MotionModel.from_robot(robot), period, cfg.architecture.beta)
    assert blind.control(0.7, 0.0006)[0].any()
    assert not aware.control(0.7, 0.0006)[0].any()


def test_the_two_step_oracle_scores_plans_and_stops(cfg):
    o, _ = make_baseline(cfg, "oracle_2step")
    assert o.settles and o.lookahead == 2 and o.method == "oracle_2step"
    c, _ = o.control(0.0, 0.25)
    assert c[0] > 0 and c[1] > 0
    o.reset()
    assert not o.control(0.3, 0.0002)[0].any()


def test_dwa_reads_obstacle_points_and_will_not_drive_into_them(cfg, robot):
    dwa, avoid = make_baseline(cfg, "dwa")
    assert avoid is dwa
    bg = [0.0] * 8
    assert dwa.obstacle_points(bg).shape == (0, 2)
    front = [0, 0, 900, 900, 0, 0, 0, 0]  # the two front sensors see something close
    pts = dwa.obstacle_points(front)
    assert len(pts) == 6 and np.all(pts[:, 0] > robot.body_radius_m)
    dwa.reset()
    dwa(front)
    c_p, _ = dwa.control(0.0, 0.3)  # the goal is straight through the obstacle
    beta = cfg.architecture.beta
    fused = beta * c_p + (1 - beta) * dwa._c_o
    assert fused.sum() <= 0  # no forward motion into it
    dwa.reset()
    dwa(bg)
    c_p, _ = dwa.control(0.0, 0.3)  # free space: forward toward the goal
    fused = beta * c_p + (1 - beta) * dwa._c_o
    assert fused[0] > 0 and fused[1] > 0 and np.allclose(fused, np.round(fused))


def test_dwa_needs_both_shares_of_the_fusion(robot):
    with pytest.raises(ValueError, match="beta"):
        DynamicWindow(MotionModel.from_robot(robot), robot, 1.0, 8)


@pytest.mark.parametrize("name", sorted(BASELINES))
def test_every_baseline_is_deterministic_on_the_test(cfg, name):
    """The same config and noise seed give the same per-target records (Gymnasium's
    determinism test), and a second run of the same object starts from rest (reset)."""
    test = dataclasses.replace(cfg.test, n_targets=3)
    mod, avoid = make_baseline(cfg, name)
    a = protocols.evaluate(cfg, mod, test, seed=2, avoidance=avoid)
    b = protocols.evaluate(cfg, mod, test, seed=2, avoidance=avoid)
    assert a.drop(columns=[]).equals(b)
    assert len(a) == 3 and a["stopped"].all()
    assert np.isfinite(a["final_x_m"]).all()


def test_dwa_scenario_run_is_deterministic(cfg):
    world = dataclasses.replace(S.scenario_world(cfg, "static_obstacle"), time_limit_s=6.0)
    mod, avoid = make_baseline(cfg, "dwa")
    a = S.simulate(cfg, world, mod, seed=4, avoidance=avoid)
    b = S.simulate(cfg, world, mod, seed=4, avoidance=avoid)
    a.summary.pop("wall_time_s"), b.summary.pop("wall_time_s")
    assert a.summary == b.summary and a.trajectory.equals(b.trajectory)
    assert a.summary["model"]["method"] == "dwa" and a.summary["path_length_m"] > 0.05


def test_the_example_is_the_package_controller():
    """examples/proportional_controller.py is the how-to: its Proportional is the baseline's."""
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        import proportional_controller as ex
    finally:
        sys.path.remove(str(ROOT / "examples"))
    assert ex.Proportional is Proportional


def test_unknown_baseline_is_a_one_line_error(tmp_path):
    r = forked_cli.run(["evaluate", "--baseline", "nope", "--out", str(tmp_path / "x.parquet")], ROOT)
    lines = [ln for ln in r.stderr.splitlines() if not ln.startswith("pybullet build time")]
    assert r.returncode == 2 and lines == ["hybridnav: error: unknown baseline 'nope' (allowed: "
                                           "proportional, proportional_reverse, oracle, oracle_2step, dwa)"]
    assert not (tmp_path / "x.parquet").exists()


def test_a_baseline_evaluation_from_the_cli(tmp_path):
    import pandas as pd

    cfg_path = tmp_path / "small.yaml"
    text = (ROOT / "configs" / "ci_small.yaml").read_text().replace("n_targets: 10", "n_targets: 3", 1)
    text = text.replace("robot: robots/", f"robot: {ROOT}/configs/robots/").replace(
        "worlds/", f"{ROOT}/configs/worlds/").replace("sweeps: sweeps_ci.yaml", "")
    cfg_path.write_text(text)
    out = tmp_path / "eval" / "test.parquet"
    r = forked_cli.run(["evaluate", "--config", str(cfg_path), "--baseline", "oracle", "--seed", "3",
                        "--out", str(out)])
    assert r.returncode == 0, r.stderr
    df = pd.read_parquet(out)
    assert set(df["method"]) == {"oracle"} and set(df["seed"]) == {3} and len(df) == 3
    assert out.with_suffix(".mcap").is_file()
    assert math.isfinite(df["final_error_m"].mean())
