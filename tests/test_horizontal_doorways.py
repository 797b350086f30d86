"""architecture.horizontal_doorways (beyond the paper, off by default; issue 28,
benchmarks/studies/benchmark_validation/ question 5): a doorway in a horizontal wall is a
cell of the planner's decomposition, as one in a vertical wall is."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from hybridnav.core.world import load_world
from hybridnav.experiments.config import load_experiment
from hybridnav.experiments.scenarios import make_planner
from hybridnav.planning import decompose, plan
from hybridnav.planning.cells import doorway_bands, free_space

ROOT = Path(__file__).resolve().parents[1]
WORLDS = [ROOT / "configs/worlds/three_rooms.yaml", ROOT / "configs/worlds/custom_example.yaml",
          *sorted((ROOT / "tests/worlds").glob("*.yaml"))]


def _swap(p):
    return (p[1], p[0])


def mirrored(w):
    """The world mirrored in the line y = x: its vertical walls are horizontal."""
    R = dataclasses.replace
    b = w.bounds
    return R(w, bounds=(b[1], b[0], b[3], b[2]),
             walls=tuple(R(x, from_=_swap(x.from_), to=_swap(x.to)) for x in w.walls),
             doors=tuple(R(x, from_=_swap(x.from_), to=_swap(x.to)) for x in w.doors),
             boxes=tuple(R(x, center=_swap(x.center), size=_swap(x.size), yaw_deg=-x.yaw_deg)
                         for x in w.boxes),
             start=R(w.start, xy=_swap(w.start.xy), heading_deg=90.0 - w.start.heading_deg),
             goal=_swap(w.goal))


def _rounded(cps):
    return [(round(x, 9), round(y, 9)) for x, y in cps]


@pytest.mark.parametrize("clearance", [0.0, 0.04])
def test_the_mirrored_three_room_world_gets_the_mirrored_plan(clearance):
    w = load_world(ROOT / "configs/worlds/three_rooms.yaml")
    m = mirrored(w)
    assert len(doorway_bands(m)) == 3 and doorway_bands(w) == []  # the left doorway, the right two
    want = _rounded(plan(w, w.start.xy, w.goal, prune=True, clearance_m=clearance).checkpoints)
    on = plan(m, m.start.xy, m.goal, prune=True, clearance_m=clearance, doorways_across_slabs=True)
    assert _rounded(_swap(p) for p in on.checkpoints) == want
    # as the planner was: the vertical slabs run through the mirrored doorways, no checkpoint
    # at their centres (the defect the key answers)
    off = plan(m, m.start.xy, m.goal, prune=True, clearance_m=clearance)
    assert _rounded(_swap(p) for p in off.checkpoints) != want
    assert not any(abs(x - 0.0) < 1e-6 and abs(y + 0.17) < 1e-6 for x, y in off.checkpoints)


@pytest.mark.parametrize("path", WORLDS, ids=lambda p: p.stem)
def test_worlds_without_horizontal_doorways_decompose_as_before(path):
    w = load_world(path)
    assert doorway_bands(w) == []
    free = free_space(w)
    assert [c.polygon.wkt for c in decompose(free, doorway_bands(w))] == [c.polygon.wkt for c in decompose(free)]


def test_a_doorway_band_is_the_gap_between_two_pieces_of_one_wall_line():
    w = mirrored(load_world(ROOT / "configs/worlds/three_rooms.yaml"))
    got = sorted(tuple(round(v, 9) for v in b.bounds) for b in doorway_bands(w))
    # the mirrored doorways, between wall pieces extended by half their 10 mm thickness: the
    # left one, y = -0.17 for x in (-0.06, 0.06); the right two, y = 0.17 for x in
    # (-0.17, -0.05) and (0.05, 0.17), beside its middle piece
    assert got == [(-0.165, 0.165, -0.055, 0.175), (-0.055, -0.175, 0.055, -0.165),
                   (0.055, 0.165, 0.165, 0.175)]


def test_the_key_is_off_left_out_of_the_config_and_reaches_the_planner():
    cfg = load_experiment(ROOT / "configs/paper.yaml")
    assert cfg.architecture.horizontal_doorways is False
    assert "horizontal_doorways" not in cfg.as_dict()["architecture"]
    on = dataclasses.replace(cfg.architecture, horizontal_doorways=True)
    assert on.horizontal_doorways and cfg.fingerprint() == load_experiment(ROOT / "configs/paper.yaml").fingerprint()
    m = mirrored(load_world(ROOT / "configs/worlds/three_rooms.yaml"))
    planned = make_planner(m, 0.0275, 0.04, horizontal_doorways=True)(m.start.xy, frozenset())
    assert _rounded(planned) == _rounded(plan(m, m.start.xy, m.goal, prune=True, clearance_m=0.04,
                                              doorways_across_slabs=True).checkpoints)
