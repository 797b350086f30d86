"""The checkpoint planner on the three-room world of Figs. 7-9."""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import pytest
import shapely

from hybridnav.core.errors import PlanningError
from hybridnav.core.world import Door, Wall, load_world
from hybridnav.planning import decompose, free_space, plan

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def world():
    return load_world(ROOT / "configs/worlds/three_rooms.yaml")


def _in_gap(p, x, ylo, yhi, tol=1e-6):
    return abs(p[0] - x) <= 0.005 + tol and ylo - tol <= p[1] <= yhi + tol


def test_checkpoints_in_the_doorways(world):
    p = plan(world, world.start.xy, world.goal)
    cps = p.checkpoints
    assert len(cps) == 3
    assert _in_gap(cps[0], -0.17, -0.06, 0.06)
    assert _in_gap(cps[1], 0.17, -0.17, -0.05)  # the lower route is shorter
    assert cps[-1] == pytest.approx(world.goal)
    # one checkpoint at the doorway centre, not two on its faces
    assert cps[0] == pytest.approx((-0.17, 0.0), abs=1e-9)
    assert cps[1] == pytest.approx((0.17, -0.11), abs=1e-9)
    assert p.cell_path[0] != p.cell_path[-1]


def test_closed_lower_door_moves_second_checkpoint_up(world):
    w = world.with_enabled(["lower_door"])
    # enabled and open: unchanged
    assert plan(w, world.start.xy, world.goal).checkpoints[1][1] < 0
    p = plan(w, world.start.xy, world.goal, closed_doors={"lower_door"})
    cps = p.checkpoints
    assert len(cps) == 3
    assert _in_gap(cps[0], -0.17, -0.06, 0.06)
    assert _in_gap(cps[1], 0.17, 0.05, 0.17)
    assert cps[-1] == pytest.approx(world.goal)


def test_disabled_door_is_absent(world):
    # lower_door is optional and not enabled: closing it by name changes nothing
    p = plan(world, world.start.xy, world.goal, closed_doors={"lower_door"})
    assert p.checkpoints[1][1] < 0


def test_replan_from_middle_room_skips_passed_doorway(world):
    w = world.with_enabled(["lower_door"])
    p = plan(w, (-0.1, -0.05), world.goal, closed_doors={"lower_door"})
    assert len(p.checkpoints) == 2
    assert _in_gap(p.checkpoints[0], 0.17, 0.05, 0.17)
    # start right at the first doorway's centre: that checkpoint is skipped
    p = plan(world, (-0.17, 0.0), world.goal)
    assert len(p.checkpoints) == 2 and p.checkpoints[0][0] == pytest.approx(0.17)


def test_start_and_goal_in_same_cell(world):
    p = plan(world, (-0.4, 0.0), (-0.3, 0.1))
    assert p.checkpoints == [(-0.3, 0.1)]


def test_start_inside_wall(world):
    with pytest.raises(PlanningError, match="left_mid_s"):
        plan(world, (-0.17, -0.15), world.goal)


def test_start_too_close_to_wall(world):
    with pytest.raises(PlanningError, match="robot radius"):
        plan(world, (-0.48, 0.0), world.goal)
    plan(world, (-0.48, 0.0), world.goal, robot_radius_m=0.0)  # a point robot fits


def test_goal_outside_bounds(world):
    with pytest.raises(PlanningError, match="outside the world bounds"):
        plan(world, world.start.xy, (0.7, 0.0))


def test_all_doorways_closed_is_unreachable(world):
    plugs = [
        Wall("plug_a", (-0.17, -0.06), (-0.17, 0.06), 0.01),
        Wall("plug_b", (0.17, 0.05), (0.17, 0.17), 0.01),
    ]
    w = dataclasses.replace(world, walls=[*world.walls, *plugs])
    t0 = time.perf_counter()
    with pytest.raises(PlanningError, match="unreachable"):
        plan(w.with_enabled(["lower_door"]), world.start.xy, world.goal,
             closed_doors={"lower_door"})
    assert time.perf_counter() - t0 < 1.0


def test_closed_doors_only(world):
    doors = [
        *world.doors,
        Door("d_left", "left_mid_s", (-0.17, -0.06), (-0.17, 0.06), open=False),
    ]
    w = dataclasses.replace(world, doors=doors)
    with pytest.raises(PlanningError, match="unreachable"):
        plan(w, world.start.xy, world.goal)
    # reopened by the world model
    p = plan(w, world.start.xy, world.goal, open_doors={"d_left"})
    assert _in_gap(p.checkpoints[0], -0.17, -0.06, 0.06)


def test_doorway_narrower_than_robot_is_impassable(world):
    # narrow the left doorway to 40 mm (< 55 mm robot diameter)
    walls = [*world.walls, Wall("narrow", (-0.17, -0.06), (-0.17, 0.02), 0.01)]
    w = dataclasses.replace(world, walls=walls)
    with pytest.raises(PlanningError, match="unreachable"):
        plan(w, world.start.xy, world.goal)
    plan(w, world.start.xy, world.goal, robot_radius_m=0.015)  # a smaller robot fits


def test_unknown_box_ignored_by_default(world):
    w = world.with_enabled(["static_box"])
    assert free_space(w).area == pytest.approx(free_space(world).area)
    assert free_space(w, include_unknown=True).area == pytest.approx(
        free_space(world).area - 0.04 * 0.04
    )
    assert plan(w, world.start.xy, world.goal).checkpoints == plan(
        world, world.start.xy, world.goal
    ).checkpoints


def test_moving_obstacle_not_in_model(world):
    w = world.with_enabled(["circler"])
    assert free_space(w).area == pytest.approx(free_space(world).area)


@pytest.mark.parametrize("enable,unknown", [([], False), (["static_box"], True)])
def test_decomposition_convex_and_exact(world, enable, unknown):
    w = world.with_enabled(enable)
    free = free_space(w, include_unknown=unknown)
    cells = decompose(free)
    for c in cells:
        assert c.polygon.is_valid
        assert c.polygon.area == pytest.approx(c.polygon.convex_hull.area, rel=1e-9)
    assert sum(c.polygon.area for c in cells) == pytest.approx(free.area, rel=1e-9)
    union = shapely.union_all([c.polygon for c in cells])
    assert union.symmetric_difference(free).area <= 1e-9 * free.area
    assert len(cells) <= 12


def test_three_rooms_cells(world):
    p = plan(world, world.start.xy, world.goal)
    assert len(p.cells) == 6  # 3 rooms + 3 doorway gaps
    assert p.graph.number_of_edges() == 6
    for _, _, d in p.graph.edges(data=True):
        # the 120 mm gaps between wall centre lines, less the half thickness by which the
        # simulator extends each wall beyond its ends
        assert d["segment"].length == pytest.approx(0.11)
    rooms = sorted((c.polygon.area for c in p.cells), reverse=True)[:3]
    assert rooms[0] == pytest.approx(0.33 * 0.49)


def test_rotated_box_and_cylinder_geometry(world):
    from hybridnav.core.world import Box, Cylinder

    w = dataclasses.replace(
        world,
        boxes=[Box("rb", (0.0, 0.1), (0.05, 0.03), yaw_deg=30.0)],
        cylinders=[Cylinder("cy", (0.33, 0.1), 0.03)],
    )
    free = free_space(w)
    cells = decompose(free)
    assert sum(c.polygon.area for c in cells) == pytest.approx(free.area, rel=1e-9)
    # the cylinder polygon covers the whole disc
    assert not free.intersects(shapely.Point(0.33, 0.1).buffer(0.0299))
    p = plan(w, world.start.xy, world.goal)
    assert p.checkpoints[-1] == pytest.approx(world.goal)
    assert _in_gap(p.checkpoints[0], -0.17, -0.06, 0.06)


def test_planner_is_fast(world):
    w = world.with_enabled(["lower_door"])
    plan(w, world.start.xy, world.goal)
    t0 = time.perf_counter()
    for _ in range(10):
        plan(w, world.start.xy, world.goal, closed_doors={"lower_door"})
    assert (time.perf_counter() - t0) / 10 < 0.05


def test_checkpoints_are_in_free_space(world):
    p = plan(world, world.start.xy, world.goal)
    free = free_space(world)
    for c in p.checkpoints:
        assert free.covers(shapely.Point(c))
    assert all(math.isfinite(v) for c in p.checkpoints for v in c)


def test_prune_keeps_only_doorways_and_goal(world):
    from hybridnav.core.world import Box, Cylinder

    w = dataclasses.replace(
        world,
        boxes=[Box("rb", (0.0, 0.1), (0.05, 0.03), yaw_deg=30.0)],
        cylinders=[Cylinder("cy", (0.33, 0.1), 0.03)],
    )
    full = plan(w, world.start.xy, world.goal)
    pruned = plan(w, world.start.xy, world.goal, prune=True)
    assert len(pruned.checkpoints) < len(full.checkpoints)
    assert len(pruned.checkpoints) == 3
    for got, want in zip(pruned.checkpoints, [(-0.17, 0.0), (0.17, -0.11), world.goal], strict=True):
        assert got == pytest.approx(want)
    assert plan(world, world.start.xy, world.goal, prune=True).checkpoints == (
        plan(world, world.start.xy, world.goal).checkpoints
    )


# ------------------------------------------------------ clearance-aware checkpoints (issue 21)

CLEAR = 0.0739 + 0.005  # the Khepera's quiet clearance (avoidance.quiet_clearance_m) + the reach
WORLDS = sorted((ROOT / "tests" / "worlds").glob("*.yaml"))


def _clearance_plan(world, start=None, closed=frozenset(), opened=frozenset()):
    return plan(world, start or world.start.xy, world.goal, closed, 0.0275, open_doors=opened,
                prune=True, clearance_m=CLEAR)


def test_narrow_doorways_get_a_checkpoint_before_and_after_on_their_centre_line(world):
    p = _clearance_plan(world)
    cps = p.checkpoints
    assert len(cps) == 5 and not p.warnings
    assert min(p.clearances_m) >= CLEAR - 1e-9
    (a, b), (c, d) = cps[0:2], cps[2:4]
    assert a[1] == b[1] == 0.0 and a[0] < -0.175 and b[0] > -0.165  # both sides of x = -0.17
    assert a[0] + b[0] == pytest.approx(2 * -0.17)  # symmetric about the wall
    assert c[1] == d[1] == pytest.approx(-0.11) and c[0] + d[0] == pytest.approx(2 * 0.17)
    # without clearance_m: the doorway centres, as before
    assert plan(world, world.start.xy, world.goal, prune=True).checkpoints[:2] == [(-0.17, 0.0), (0.17, -0.11)]


def test_a_wide_doorway_keeps_one_checkpoint_at_its_centre(world):
    walls = [w for w in world.walls if w.name not in ("left_mid_s", "left_mid_n")]
    walls += [Wall("wide_s", (-0.17, -0.25), (-0.17, -0.1)), Wall("wide_n", (-0.17, 0.1), (-0.17, 0.25))]
    p = _clearance_plan(dataclasses.replace(world, walls=walls))
    assert p.checkpoints[0] == pytest.approx((-0.17, 0.0))  # 95 mm from each jamb


def test_a_checkpoint_without_room_warns_on_one_line_naming_it(world):
    """A 130 mm corridor behind the left doorway (its walls 65 mm from the centre line,
    nearer than the 79 mm clearance): the checkpoint after the doorway goes to the best
    place in it and one warning line names the doorway and the nearest wall."""
    walls = [*world.walls, Wall("corr_s", (-0.165, -0.065), (0.1, -0.065)),
             Wall("corr_n", (-0.165, 0.065), (0.1, 0.065))]
    w = dataclasses.replace(world, walls=walls, goal=(0.0, 0.0))
    p = _clearance_plan(w)
    assert len(p.warnings) == 2 and not any("\n" in m for m in p.warnings)
    assert p.warnings[0].startswith("checkpoint after the doorway between 'left_mid_s' and 'left_mid_n'")
    assert "60 mm from 'corr_" in p.warnings[0]  # the most there is: 65 mm less half a wall
    assert p.warnings[1].startswith("goal (0, 0) is 60 mm from 'corr_")
    # a goal beside a wall is named too
    p = _clearance_plan(dataclasses.replace(world, goal=(0.36, -0.2)))
    assert p.warnings and p.warnings[-1].startswith("goal (0.36, -0.2) is 45 mm from 'south'")


def test_a_leg_along_a_wall_gets_a_detour():
    """tests/worlds/gates.yaml after its south gate closes: the route goes round the island's
    west end, between two crossings on the line of its west wall; a checkpoint out in the
    room keeps the robot off that wall."""
    import shapely
    from shapely.geometry import LineString

    from hybridnav.planning.cells import obstacles

    w = load_world(ROOT / "tests" / "worlds" / "gates.yaml")
    p = _clearance_plan(w, (-0.2, -0.13), closed={"south_gate"}, opened={"north_gate"})
    walls = shapely.union_all([q for _, q in obstacles(w, {"south_gate"}, open_doors={"north_gate"})])
    pts = [(-0.2, -0.13), *p.checkpoints]
    legs = [LineString([a, b]).distance(walls) for a, b in zip(pts[:-1], pts[1:], strict=True)]
    assert min(legs) >= 0.0275 + 0.01, legs
    assert any(x < -0.25 for x, _ in p.checkpoints)  # out west of the island


@pytest.mark.parametrize("path", [ROOT / "configs" / "worlds" / "three_rooms.yaml", *WORLDS],
                         ids=lambda p: Path(p).stem)
def test_avoidance_is_silent_at_every_checkpoint(path):
    """The criterion itself, in the simulator: the robot placed at each checkpoint of the
    first plan, facing any of 12 headings, reads nothing beyond the dead-band on any IR
    sensor (noise included), so c_o = 0 and avoidance cannot hold it off the checkpoint."""
    import numpy as np

    from hybridnav.control.avoidance import Avoidance
    from hybridnav.core.robot import load_robot
    from hybridnav.sim import Simulation

    w = load_world(path)
    w = dataclasses.replace(w, boxes=[b for b in w.boxes if b.known_to_planner],
                            cylinders=[c for c in w.cylinders if c.known_to_planner])
    robot = load_robot(ROOT / "configs" / "robots" / "khepera.yaml")
    avoid = Avoidance.from_robot(robot)
    p = _clearance_plan(w)
    assert not p.warnings
    with Simulation(w, robot, np.random.default_rng(0)) as sim:
        for x, y in p.checkpoints:
            for k in range(12):
                sim.set_pose(x, y, k * math.pi / 6)
                for _ in range(3):
                    assert np.all(avoid(sim.read_ir()) == 0.0), (x, y, k)
