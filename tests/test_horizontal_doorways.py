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
    on = plan(m, m.start.xy, m.goal, prune=True, clearance_m=clearance, horizontal_doorways=True)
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
    assert cfg.architecture.horizontal_doorways is False and cfg.architecture.horizontal_doorways_prunable is False
    assert not {"horizontal_doorways", "horizontal_doorways_prunable"} & set(cfg.as_dict()["architecture"])
    on = dataclasses.replace(cfg.architecture, horizontal_doorways=True)
    assert on.horizontal_doorways and cfg.fingerprint() == load_experiment(ROOT / "configs/paper.yaml").fingerprint()
    m = mirrored(load_world(ROOT / "configs/worlds/three_rooms.yaml"))
    planned = make_planner(m, 0.0275, 0.04, horizontal_doorways=True)(m.start.xy, frozenset())
    assert _rounded(planned) == _rounded(plan(m, m.start.xy, m.goal, prune=True, clearance_m=0.04,
                                              horizontal_doorways=True).checkpoints)


def _stacked_rooms(start, goal):
    """Two 0.6 m x 0.4 m rooms, one above the other; the wall between them has a 200 mm
    doorway at x = 0 (walls 10 mm thick)."""
    from hybridnav.core.world import Pose2D, Wall, WorldConfig

    x0, y0, x1, y1 = -0.3, -0.4, 0.3, 0.4
    walls = [Wall("s", (x0, y0), (x1, y0)), Wall("n", (x0, y1), (x1, y1)), Wall("w", (x0, y0), (x0, y1)),
             Wall("e", (x1, y0), (x1, y1)), Wall("m0", (x0, 0.0), (-0.1, 0.0)), Wall("m1", (0.1, 0.0), (x1, 0.0))]
    return WorldConfig(name="stacked", bounds=(x0, y0, x1, y1), walls=walls, start=Pose2D(start, 90.0), goal=goal)


@pytest.mark.parametrize("start,goal", [((0.0, -0.25), (0.0, 0.25)), ((-0.2, -0.3), (0.2, 0.3))])
def test_prunable_drops_a_horizontal_doorways_checkpoint_where_the_straight_line_keeps_clear(start, goal):
    w = _stacked_rooms(start, goal)
    kept = plan(w, start, goal, prune=True, clearance_m=0.04, horizontal_doorways=True).checkpoints
    assert _rounded(kept) == _rounded([(0.0, 0.0), goal])  # the doorway's centre, then the goal
    pruned = plan(w, start, goal, prune=True, clearance_m=0.04, horizontal_doorways=True,
                  horizontal_doorways_prunable=True).checkpoints
    assert _rounded(pruned) == _rounded([goal])


def test_prunable_keeps_a_horizontal_doorways_checkpoints_where_the_line_would_graze():
    m = mirrored(load_world(ROOT / "configs/worlds/three_rooms.yaml"))
    for clearance in (0.0, 0.04):
        args = dict(prune=True, clearance_m=clearance, horizontal_doorways=True)
        assert plan(m, m.start.xy, m.goal, horizontal_doorways_prunable=True, **args).checkpoints == \
            plan(m, m.start.xy, m.goal, **args).checkpoints
