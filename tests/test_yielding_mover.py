"""A yielding moving obstacle (``yield_m`` > 0, a non-adversarial mover): it waits while
the robot blocks its way and drives on after; the default mover (``yield_m`` 0) never
waits, and a config without the key keeps every fingerprint and header it had."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from hybridnav.core.config import to_dict
from hybridnav.core.errors import ConfigError
from hybridnav.core.robot import load_robot
from hybridnav.core.world import MovingObstacle, WorldConfig, load_world
from hybridnav.sim import Simulation

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"


def world(yield_m: float) -> WorldConfig:
    # anticlockwise round the origin, radius 0.1 m, starting at (0.1, 0): heading +y
    m = MovingObstacle(name="m", center=(0.0, 0.0), radius_m=0.1, speed_m_s=0.05, phase_deg=0.0,
                       yield_m=yield_m)
    return WorldConfig(name="yield", bounds=(-1.0, -1.0, 1.0, 1.0), moving_obstacles=[m])


def run(yield_m: float, pose, seconds: float = 3.0):
    robot = load_robot(CONFIGS / "robots" / "khepera.yaml")
    sim = Simulation(world(yield_m), robot, np.random.default_rng(0), pose=pose)
    mover = sim.arena.movers[0]
    sim.command(0, 0)
    sim.step(int(round(seconds / robot.physics_dt_s)))
    return sim, mover


def test_a_yielding_mover_waits_for_a_robot_in_its_way():
    # the robot stands on the circle 0.07 m ahead of the mover: its way is blocked
    ahead = (0.1 * math.cos(0.7), 0.1 * math.sin(0.7), 0.0)
    sim, m = run(0.01, ahead)
    assert sim.contacts == 0
    assert m.waited_s > 2.0  # it drove up to the robot, then waited
    x, y, *_ = sim.arena.mover_pose(m, sim.t)
    gap = math.hypot(x - ahead[0], y - ahead[1]) - 2 * 0.0275
    assert 0.0 < gap < 0.0101
    never, m0 = run(0.0, ahead)  # the paper's circler drives on into it
    assert never.contacts >= 1 and m0.waited_s == 0.0


def test_a_yielding_mover_does_not_wait_for_a_robot_behind_it():
    behind = (0.1 * math.cos(-0.8), 0.1 * math.sin(-0.8), 0.0)
    sim, m = run(0.01, behind, seconds=1.0)
    assert m.waited_s == 0.0 and sim.contacts == 0


def test_the_key_is_left_out_at_its_default():
    w = load_world(CONFIGS / "worlds" / "three_rooms.yaml")
    assert all("yield_m" not in d for d in to_dict(w)["moving_obstacles"])
    w2 = dataclasses.replace(w, moving_obstacles=[dataclasses.replace(m, yield_m=0.02)
                                                  for m in w.moving_obstacles])
    assert all(d["yield_m"] == 0.02 for d in to_dict(w2)["moving_obstacles"])


def test_the_paper_config_keeps_the_reference_fingerprint():
    import json

    from hybridnav.experiments.config import load_experiment

    ref = json.loads((ROOT / "results" / "reference" / "metrics.json").read_text())
    cfg = load_experiment(CONFIGS / "paper.yaml")
    assert ref["meta"]["config_fingerprint"] == cfg.fingerprint()


def test_a_negative_yield_is_refused(tmp_path):
    text = (CONFIGS / "worlds" / "three_rooms.yaml").read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("phase_deg: 90.0,", "phase_deg: 90.0, yield_m: -0.01,"))
    with pytest.raises(ConfigError, match="yield_m"):
        load_world(bad)


def test_the_study_world_changes_only_the_movers_yield():
    from conftest import benchmark_module

    from hybridnav.experiments.config import load_experiment
    from hybridnav.experiments.scenarios import scenario_world

    yc = benchmark_module("studies/yielding_circler/yielding_circler")
    cfg = load_experiment(CONFIGS / "paper.yaml")
    base, w = scenario_world(cfg, "moving_obstacle"), yc.yielding_world(cfg, 0.02)
    assert [m.yield_m for m in w.moving_obstacles] == [0.02] * len(base.moving_obstacles) != []
    assert dataclasses.replace(w, moving_obstacles=base.moving_obstacles) == base
