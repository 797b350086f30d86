"""architecture.map_unknown_obstacles and map_unknown_margin_m (beyond the paper, off by
default; benchmarks/studies/benchmark_validation/): an unknown obstacle that the robot's IR
has seen joins the planner's world model, grown by the margin, and the planner replans."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from conftest import proportional

from hybridnav.experiments import scenarios as S
from hybridnav.planning.cells import obstacles
from hybridnav.planning.checkpoints import _grow_seen, plan

ROOT = Path(__file__).resolve().parents[1]



@pytest.fixture(scope="module")
def world(cfg):
    return S.scenario_world(cfg, "static_obstacle")  # its static_box is unknown to the planner


def test_the_planner_model_takes_the_seen_obstacles_by_name_grown_by_the_margin(world):
    def names(**kw):
        return {n: p for n, p in obstacles(world, **kw)}

    assert "static_box" not in names() and "static_box" in names(include_unknown=True)
    seen = names(include_unknown=frozenset({"static_box"}))
    assert "static_box" in seen
    assert "static_box" not in names(include_unknown=frozenset({"another"}))
    assert "static_box" not in names(include_unknown=None)  # anything else by its truth
    box = seen["static_box"]
    far = [(0.3, 0.3), (-0.3, 0.3)]  # a start and a goal well away from the box
    grown = dict(_grow_seen(world, list(seen.items()), frozenset({"static_box"}), 0.01, far, 0.0275))
    assert grown["static_box"].bounds[2] - grown["static_box"].bounds[0] == pytest.approx(0.06, abs=1e-9)
    assert len(grown["static_box"].exterior.coords) == 5  # mitred: still a rectangle (no slivers)
    assert grown["west"] is seen["west"]  # a wall is never grown
    # a start 40 mm from the box: grown by only as much as leaves it the robot radius + 1 mm
    near = [(box.bounds[2] + 0.040, -0.055), (0.3, 0.3)]
    part = dict(_grow_seen(world, list(seen.items()), frozenset({"static_box"}), 0.05, near, 0.0275))
    assert part["static_box"].bounds[2] - box.bounds[2] == pytest.approx(0.040 - 0.0275 - 0.001, abs=1e-6)


def test_a_start_within_the_margin_still_plans(world):
    box = dict(obstacles(world, include_unknown=True))["static_box"]
    start = (box.bounds[2] + 0.035, -0.055)  # 35 mm from the box: inside radius + 50 mm
    args = dict(include_unknown=frozenset({"static_box"}), prune=True, clearance_m=0.0789)
    p = plan(world, start, world.goal, unknown_margin_m=0.05, **args)
    assert p.checkpoints and tuple(p.checkpoints[-1]) == tuple(world.goal)


def test_a_planner_of_two_arguments_is_a_one_line_error_with_the_key(cfg, world):
    from hybridnav.architecture import Architecture, CheckpointMission
    from hybridnav.sim import Simulation

    on = dataclasses.replace(cfg.architecture, map_unknown_obstacles=True)
    with Simulation(world, cfg.load_robot(), np.random.default_rng(0)) as sim:
        with pytest.raises(ValueError, match="third argument"):
            Architecture(sim, proportional(cfg), on, CheckpointMission([world.goal], 0.005),
                         rng=np.random.default_rng(1), planner=lambda start, closed: [world.goal])


def test_off_by_default_and_left_out_of_the_config(cfg):
    arch = cfg.architecture
    assert not arch.map_unknown_obstacles and arch.map_unknown_margin_m == 0.0
    assert not {"map_unknown_obstacles", "map_unknown_margin_m"} & set(cfg.as_dict()["architecture"])
    on = dataclasses.replace(cfg, architecture=dataclasses.replace(arch, map_unknown_obstacles=True))
    assert on.as_dict()["architecture"]["map_unknown_obstacles"] is True
    assert on.fingerprint() != cfg.fingerprint()


def test_a_seen_unknown_box_makes_the_planner_replan_with_it(cfg, world):
    on = dataclasses.replace(cfg, architecture=dataclasses.replace(cfg.architecture, map_unknown_obstacles=True))
    run_off = S.simulate(cfg, world, proportional(cfg), seed=0)
    run_on = S.simulate(on, world, proportional(on), seed=0)
    kinds_off = [e["kind"] for e in run_off.events]
    assert "obstacle_seen" not in kinds_off
    seen = [i for i, e in enumerate(run_on.events) if e["kind"] == "obstacle_seen"]
    assert [run_on.events[i]["obstacle"] for i in seen] == ["static_box"]  # once, when first seen
    replans = [e for e in run_on.events[seen[0]:] if e["kind"] == "replan"]
    assert replans, "the planner replans once told of the box"
    # after the planning delay (0.256 s), from the robot's position then
    assert replans[0]["t_s"] - run_on.events[seen[0]]["t_s"] == pytest.approx(cfg.architecture.planner_delay_s,
                                                                             abs=cfg.architecture.avoidance_period_s)
