"""architecture.map_unknown_obstacles and map_unknown_margin_m (beyond the paper, off by
default; benchmarks/studies/benchmark_validation/): an unknown obstacle that the robot's IR
has seen joins the planner's world model, grown by the margin, and the planner replans."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
from conftest import proportional

from hybridnav.experiments import scenarios as S
from hybridnav.experiments.config import load_experiment
from hybridnav.planning.cells import obstacles

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def cfg():
    return load_experiment(ROOT / "configs" / "paper.yaml")


@pytest.fixture(scope="module")
def world(cfg):
    return S.scenario_world(cfg, "static_obstacle")  # its static_box is unknown to the planner


def test_the_planner_model_takes_the_seen_obstacles_by_name_grown_by_the_margin(world):
    def names(**kw):
        return {n: p for n, p in obstacles(world, **kw)}

    assert "static_box" not in names() and "static_box" in names(include_unknown=True)
    seen = names(include_unknown=frozenset({"static_box"}))
    assert "static_box" in seen
    assert not any(n == "static_box" for n in names(include_unknown=frozenset({"another"})))
    grown = names(include_unknown=frozenset({"static_box"}), unknown_margin_m=0.01)["static_box"]
    assert grown.area > seen["static_box"].area  # 40 mm square grown by 10 mm all round
    assert grown.bounds[2] - grown.bounds[0] == pytest.approx(0.06, abs=1e-9)
    assert names(include_unknown=True, unknown_margin_m=0.01)["static_box"].area == seen["static_box"].area


def test_off_by_default_and_left_out_of_the_config(cfg):
    arch = cfg.architecture
    assert not arch.map_unknown_obstacles and arch.map_unknown_margin_m == 0.0
    assert "map_unknown_obstacles" not in cfg.as_dict()["architecture"]  # the fingerprint stays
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
