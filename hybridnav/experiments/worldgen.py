"""Generated worlds for the benchmark (issue 28): rooms of the paper's family, validated.

:func:`generate` draws ``count`` worlds from one seed, each from its own stream
(``numpy.random.default_rng([seed, i])``), so world ``i`` is the same whatever ``count``
is and the same seed gives the same bytes. A world is drawn from :data:`FAMILY`, the
ranges fixed (issue 28) before any controller ran on the suite, at the paper world's
scale (configs/worlds/three_rooms.yaml: 1 m x 0.5 m, rooms about 0.33 m wide, 110 mm
doorways, a 55 mm Khepera):

- two to five rooms on a lattice: in a row, an L (a row, then a column up from its last
  room) or a 2 x 2 grid; each lattice column its own width, each row its own height;
- every wall between two rooms has one doorway (two with ``second_doorway_p``), of a
  width in ``doorway_width_m`` and a centre anywhere along the wall where a checkpoint
  beside it keeps the avoidance clearance from the walls it meets;
- unknown boxes (``known_to_planner: false``) on the straight legs between the planner's
  checkpoints, as the paper's Fig. 7 box stands;
- circling movers (the Fig. 8 obstacle, never yielding) inside a room;
- with ``closing_door_p``, a door across a doorway of the robot's first route that
  closes when the robot moves on from the checkpoint before the one at that doorway
  (the Fig. 9 rule; the route's first doorway: at half the time its checkpoint takes at
  the robot's top speed), where another way round exists (in a row or an L one wall,
  drawn uniformly, then has two doorways).

Validation (:func:`validate`), before a world is kept, else it is redrawn from the same
stream: the world file is valid; the planner (:func:`hybridnav.planning.plan`, the
scenarios' settings) finds a route from the start in the robot's world model with the
doors as they are at t = 0 (its first plan) and as they end up (its replan), and every
checkpoint of both keeps the clearance at which the robot's avoidance falls silent
(:func:`hybridnav.experiments.scenarios.checkpoint_clearance_m`: no planner warning); it
finds one in the true world (unknown boxes included) with the doors as they end up; no
unknown box stands within that clearance of the start or of a checkpoint of either plan; a shortest path for the robot's body (grid, see
:mod:`hybridnav.analysis.world_metrics`) joins start and goal with the doors as they end
up; every mover's circle keeps off the walls, the boxes, the start, the goal and the
other movers. A world with no path is never written. Doorways narrower than
``doorway_width_m``'s lower end (85 mm, the narrowest hand-written world,
tests/worlds/zigzag.yaml) are not in the family.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hybridnav.core.errors import PlanningError, UserError
from hybridnav.core.world import Box, Door, MovingObstacle, Pose2D, Wall, WorldConfig

XY = tuple[float, float]

#: the family of generated worlds (issue 28), written down before any controller ran on it
FAMILY: dict[str, Any] = {
    "rooms": [2, 5],                       # rooms per world, uniform
    "layouts": {"row": [2, 5], "L": [3, 5], "grid": [4, 4]},  # layout: the room counts it takes
    "room_width_m": [0.28, 0.40],          # each lattice column (paper: 0.33)
    "room_height_m": [0.30, 0.50],         # each lattice row (paper: 0.50)
    "wall_thickness_m": 0.01,              # as the paper world's
    "doorway_width_m": [0.085, 0.16],      # paper 0.11; 85 mm as tests/worlds/zigzag.yaml
    "second_doorway_p": 0.3,               # a wall between two rooms has a second doorway
    "middle_jamb_m": 0.03,                 # the least wall beside a doorway (corner, or between two)
    "unknown_boxes": [0, 3],               # count, uniform
    "box_side_m": [0.02, 0.05],            # each side (paper: 0.04)
    "box_leg_fraction": [0.25, 0.75],      # where along a checkpoint leg
    "box_offset_m": [-0.03, 0.03],         # off that leg, perpendicular
    "movers": [0, 2],                      # count, uniform
    "mover_radius_m": [0.05, 0.10],        # circle radius (paper: 0.08)
    "mover_speed_m_s": [0.02, 0.04],       # (paper: 0.03)
    "mover_margin_m": 0.01,                # mover body to walls, boxes, other movers
    "closing_door_p": 0.4,                 # a door on the first route closes (Fig. 9)
    "time_limit": {"base_s": 60.0, "per_m_s": 60.0},  # [s] time limit: base + per metre of optimal path
}

#: draws before generation gives up on one world (each from the world's own stream)
MAX_ATTEMPTS = 200
#: [m] rounding of every generated coordinate (0.1 mm)
DIGITS = 4


@dataclass(frozen=True)
class Room:
    """A lattice room: its cell (column i, row j) and its rectangle [m]."""

    i: int
    j: int
    rect: tuple[float, float, float, float]  # xmin, ymin, xmax, ymax


def _r(v: float) -> float:
    return round(float(v), DIGITS)


def _u(rng: np.random.Generator, lo_hi) -> float:
    return float(rng.uniform(lo_hi[0], lo_hi[1]))


def _layout(rng: np.random.Generator) -> tuple[str, list[tuple[int, int]]]:
    lo, hi = FAMILY["rooms"]
    n = int(rng.integers(lo, hi + 1))
    names = [k for k, (a, b) in FAMILY["layouts"].items() if a <= n <= b]
    kind = names[int(rng.integers(len(names)))]
    if kind == "row":
        cells = [(i, 0) for i in range(n)]
    elif kind == "L":
        k = int(rng.integers(2, n))  # rooms along the row; the rest go up from its last room
        cells = [(i, 0) for i in range(k)] + [(k - 1, j) for j in range(1, n - k + 1)]
    else:
        cells = [(0, 0), (1, 0), (1, 1), (0, 1)]  # in visiting order: start (0,0), goal (0,1)
    return kind, cells


class _Drawer:
    """One world drawn from one generator (the geometry; validation is :func:`validate`)."""

    def __init__(self, rng: np.random.Generator, robot, reach_m: float):
        from hybridnav.experiments.scenarios import checkpoint_clearance_m

        self.rng = rng
        self.robot = robot
        self.body = float(robot.body_radius_m)
        self.clearance = checkpoint_clearance_m(robot, reach_m)

    def rooms(self, cells) -> tuple[list[Room], tuple[float, float, float, float]]:
        rng = self.rng
        ncol = max(i for i, _ in cells) + 1
        nrow = max(j for _, j in cells) + 1
        widths = [_r(_u(rng, FAMILY["room_width_m"])) for _ in range(ncol)]
        heights = [_r(_u(rng, FAMILY["room_height_m"])) for _ in range(nrow)]
        W, H = sum(widths), sum(heights)
        xs = [_r(-W / 2 + sum(widths[:i])) for i in range(ncol + 1)]
        ys = [_r(-H / 2 + sum(heights[:j])) for j in range(nrow + 1)]
        rooms = [Room(i, j, (xs[i], ys[j], xs[i + 1], ys[j + 1])) for i, j in cells]
        return rooms, (xs[0], ys[0], xs[-1], ys[-1])

    def walls(self, rooms: list[Room], extra_door_wall: int | None):
        """Walls of every lattice edge with a room on one side (outer) or both (interior,
        with its doorways); returns (walls, doorways), a doorway ``(wall name, from, to)``."""
        rng = self.rng
        at = {(r.i, r.j): r for r in rooms}
        edges = []  # (a, b, room on one side, room on the other or None)
        for r in rooms:
            x0, y0, x1, y1 = r.rect
            for (a, b), nb in ((((x0, y0), (x1, y0)), (r.i, r.j - 1)), (((x0, y1), (x1, y1)), (r.i, r.j + 1)),
                               (((x0, y0), (x0, y1)), (r.i - 1, r.j)), (((x1, y0), (x1, y1)), (r.i + 1, r.j))):
                other = at.get(nb)
                if other is not None and (other.i, other.j) < (r.i, r.j):
                    continue  # an interior edge, once
                edges.append((a, b, r, other))
        walls: list[Wall] = []
        doorways: list[tuple[str, XY, XY]] = []
        t = FAMILY["wall_thickness_m"]
        interior = 0
        for k, (a, b, _r0, other) in enumerate(edges):
            if other is None:
                walls.append(Wall(f"w{k}", a, b, t))
                continue
            L = math.dist(a, b)
            n_doors = 2 if (rng.random() < FAMILY["second_doorway_p"] or interior == extra_door_wall) else 1
            interior += 1
            # each doorway's centre where a checkpoint beside it keeps the clearance from
            # the walls it meets, with a jamb of at least middle_jamb_m at a corner; the gap
            # between the wall centre lines is the width plus the thickness (each wall end
            # extends by half of it). A second doorway is drawn after the first, beyond a
            # middle jamb of at least middle_jamb_m; where the wall is too short for both,
            # it has the first only.
            jamb = FAMILY["middle_jamb_m"]
            widths = [_u(rng, FAMILY["doorway_width_m"]) for _ in range(n_doors)]
            edges = [max(self.clearance + t, (w + t) / 2 + jamb) for w in widths]
            if n_doors == 2:
                sep = (widths[0] + widths[1]) / 2 + t + jamb
                if L - edges[1] - sep < edges[0]:
                    widths, edges = widths[:1], edges[:1]
            if len(widths) == 2:
                s1 = _u(rng, (edges[0], L - edges[1] - sep))
                centres = [s1, _u(rng, (s1 + sep, L - edges[1]))]
            else:
                centres = [_u(rng, (edges[0], L - edges[0]))]
            gaps = [(_r(c - (w + t) / 2), _r(c + (w + t) / 2)) for c, w in zip(centres, widths, strict=True)]
            ux, uy = (b[0] - a[0]) / L, (b[1] - a[1]) / L

            def pt(s: float, a=a, ux=ux, uy=uy) -> XY:
                return (_r(a[0] + s * ux), _r(a[1] + s * uy))

            cuts = [0.0] + [v for g in gaps for v in g] + [L]
            names = []
            for p in range(0, len(cuts), 2):
                name = f"w{k}_{p // 2}"
                walls.append(Wall(name, pt(cuts[p]), pt(cuts[p + 1]), t))
                names.append(name)
            for q, (g0, g1) in enumerate(gaps):
                doorways.append((names[q], pt(g0), pt(g1)))
        return walls, doorways

    def point_in(self, room: Room, margin: float) -> XY:
        x0, y0, x1, y1 = room.rect
        return (_r(self.rng.uniform(x0 + margin, x1 - margin)), _r(self.rng.uniform(y0 + margin, y1 - margin)))


def draw(rng: np.random.Generator, robot, reach_m: float, name: str) -> tuple[WorldConfig, dict]:
    """One world of :data:`FAMILY` from ``rng`` (not yet validated: :func:`validate`) and
    what it was drawn as (``layout``, ``rooms``)."""
    d = _Drawer(rng, robot, reach_m)
    kind, cells = _layout(rng)
    rooms, bounds = d.rooms(cells)
    closing = bool(rng.random() < FAMILY["closing_door_p"])
    n_interior = len(cells) - 1 + (1 if kind == "grid" else 0)
    extra = int(rng.integers(n_interior)) if closing and kind != "grid" else None
    walls, doorways = d.walls(rooms, extra)
    margin = d.clearance + FAMILY["wall_thickness_m"] / 2
    start = d.point_in(rooms[0], margin)
    goal = d.point_in(rooms[-1], margin)
    heading = _r(rng.uniform(-180.0, 180.0))
    world = WorldConfig(name=name, bounds=bounds, walls=walls, start=Pose2D(start, heading),
                        goal=goal, time_limit_s=300.0)
    if closing:
        world = _closing_door(world, doorways, d, rng)
    world = _boxes(world, d, rng)
    world = _movers(world, rooms, d, rng)
    return world, {"layout": kind, "rooms": len(rooms)}


def _first_plan(world: WorldConfig, d: _Drawer, closed: frozenset = frozenset()) -> list[XY]:
    from hybridnav.experiments.scenarios import make_planner

    return make_planner(world, d.body, d.clearance)(world.start.xy, closed)


def _closing_door(world: WorldConfig, doorways, d: _Drawer, rng) -> WorldConfig:
    """A door across a doorway of the first route that closes after the checkpoint before
    the doorway's own (none if no doorway of the route has another way round)."""
    try:
        cps = _first_plan(world, d)
    except PlanningError:
        return world  # validation rejects the world
    for k in rng.permutation(len(doorways)):
        wall, a, b = doorways[int(k)]
        c = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
        near = [i for i, p in enumerate(cps[:-1]) if math.dist(p, c) <= 2 * d.clearance]
        if not near:
            continue  # not on the route
        if near[0] >= 1:
            when = {"toggle_after_checkpoint": near[0] - 1}
        else:  # the route's first doorway: at half the time its checkpoint takes at top speed
            when = {"toggle_at_s": _r(round(0.5 * math.dist(world.start.xy, cps[0]) / d.robot.v_max_m_s, 1))}
        door = Door("door", wall, a, b, FAMILY["wall_thickness_m"], open=True, **when)
        w = replace(world, doors=[door])
        try:
            _first_plan(w, d, frozenset({"door"}))
        except PlanningError:
            continue
        return w
    return world


def end_closed(world: WorldConfig) -> frozenset[str]:
    """The doors closed at the end of a run that fires every toggle (the doors "as they
    end up"): a door with a toggle ends opposite its initial state."""
    return frozenset(d.name for d in world.doors if world.is_enabled(d)
                     and (d.open == (d.toggle_at_s is not None or d.toggle_after_checkpoint is not None)))


def _plans(world: WorldConfig, d: _Drawer) -> list[list[XY]]:
    """The robot's plans in its world model (unknown obstacles left out) with the doors at
    t = 0 and as they end up; PlanningError if either has no route or a checkpoint without
    the clearance, or if the true world (unknown boxes in) has no route with the doors as
    they end up."""
    from hybridnav.planning import plan

    initially_closed = frozenset(x.name for x in world.doors if not x.open)
    end = end_closed(world)
    out = []
    for closed, unknown in ((initially_closed, False), (end, False), (end, True)):
        p = plan(world, world.start.xy, world.goal, closed, d.body, prune=True,
                 clearance_m=0.0 if unknown else d.clearance, include_unknown=unknown,
                 open_doors=initially_closed - closed)
        if p.warnings:
            raise PlanningError(p.warnings[0])
        if not unknown:
            out.append([tuple(c) for c in p.checkpoints])
    return out


def _boxes(world: WorldConfig, d: _Drawer, rng) -> WorldConfig:
    """Unknown boxes on the first route's legs, each centre at least the clearance plus
    its half diagonal from both ends of its leg (legs too short for one hold none)."""
    lo, hi = FAMILY["unknown_boxes"]
    n = int(rng.integers(lo, hi + 1))
    try:
        cps = _first_plan(world, d)
    except PlanningError:
        return world
    pts = [world.start.xy, *cps]
    boxes = []
    for k in range(n):
        size = (_r(_u(rng, FAMILY["box_side_m"])), _r(_u(rng, FAMILY["box_side_m"])))
        keep = d.clearance + 0.5 * math.hypot(*size)
        legs = [i for i in range(len(pts) - 1) if math.dist(pts[i], pts[i + 1]) > 2 * keep]
        if not legs:
            break
        leg = legs[int(rng.integers(len(legs)))]
        (ax, ay), (bx, by) = pts[leg], pts[leg + 1]
        L = math.hypot(bx - ax, by - ay)
        f0, f1 = FAMILY["box_leg_fraction"]
        t = float(rng.uniform(max(f0, keep / L), min(f1, 1 - keep / L))) if keep / L < f1 else 0.5
        off = _u(rng, FAMILY["box_offset_m"])
        cx, cy = ax + t * (bx - ax) - off * (by - ay) / L, ay + t * (by - ay) + off * (bx - ax) / L
        yaw = _r(rng.uniform(0.0, 90.0))
        boxes.append(Box(f"box{k}", (_r(cx), _r(cy)), size, yaw, known_to_planner=False))
    return replace(world, boxes=boxes)


#: draws of one mover's circle before the world is drawn again
MOVER_TRIES = 20


def _movers(world: WorldConfig, rooms: list[Room], d: _Drawer, rng) -> WorldConfig:
    """Circling movers, each redrawn (up to MOVER_TRIES) until it keeps off the walls,
    the boxes, the start, the goal and the movers before it."""
    lo, hi = FAMILY["movers"]
    n = int(rng.integers(lo, hi + 1))
    movers: list[MovingObstacle] = []
    for k in range(n):
        for _ in range(MOVER_TRIES):
            room = rooms[int(rng.integers(len(rooms)))]
            r = _u(rng, FAMILY["mover_radius_m"])
            margin = r + d.body + FAMILY["mover_margin_m"] + FAMILY["wall_thickness_m"] / 2
            x0, y0, x1, y1 = room.rect
            if x1 - x0 <= 2 * margin or y1 - y0 <= 2 * margin:
                continue
            m = MovingObstacle(
                f"mover{k}", d.point_in(room, margin), _r(r), _r(_u(rng, FAMILY["mover_speed_m_s"])),
                "ccw" if rng.random() < 0.5 else "cw", _r(rng.uniform(0.0, 360.0)), d.body)
            if not _mover_problems(replace(world, moving_obstacles=[*movers, m]), d):
                movers.append(m)
                break
    return replace(world, moving_obstacles=movers)


def _mover_problems(world: WorldConfig, d: _Drawer) -> list[str]:
    from shapely.geometry import Point

    from hybridnav.planning.cells import obstacles

    obs = obstacles(world, include_unknown=True)
    gap = FAMILY["mover_margin_m"]
    out = []
    ms = world.moving_obstacles
    for m in ms:
        ring = Point(m.center).buffer(m.radius_m, 64).exterior
        for name, poly in obs:
            if poly.distance(ring) < m.body_radius_m + gap:
                out.append(f"mover {m.name!r} passes within {m.body_radius_m + gap:.3f} m of {name!r}")
                break
        for label, p in (("start", world.start.xy), ("goal", world.goal)):
            if abs(math.dist(m.center, p) - m.radius_m) < m.body_radius_m + d.body + 2 * gap:
                out.append(f"mover {m.name!r} passes over the {label}")
    for a in range(len(ms)):
        for b in range(a + 1, len(ms)):
            dc = math.dist(ms[a].center, ms[b].center)
            need = ms[a].radius_m + ms[b].radius_m + ms[a].body_radius_m + ms[b].body_radius_m + gap
            if dc < need:
                out.append(f"movers {ms[a].name!r} and {ms[b].name!r} can collide")
    return out


def validate(world: WorldConfig, robot, reach_m: float) -> list[str]:
    """Why ``world`` may not be kept (empty: it is valid); see the module docstring."""
    from shapely.geometry import Point

    from hybridnav.analysis.world_metrics import OccupancyGrid
    from hybridnav.core.errors import ConfigError

    d = _Drawer(np.random.default_rng(0), robot, reach_m)
    try:
        world.validate(world.name)
    except ConfigError as e:
        return [str(e)]
    if world.goal is None:
        return ["no goal"]
    try:
        plans = _plans(world, d)
    except PlanningError as e:
        return [f"planner: {e}"]
    out = []
    from hybridnav.planning.cells import obstacles

    unknown = {e.name for e in [*world.boxes, *world.cylinders] if not e.known_to_planner}
    if unknown:
        pts = [world.start.xy] + [p for cps in plans for p in cps]
        for name, poly in obstacles(world, include_unknown=True):
            if name not in unknown:
                continue
            dmin = min(poly.distance(Point(p)) for p in pts)
            if dmin < d.clearance:
                out.append(f"unknown box {name!r} is {dmin * 1000:.0f} mm from a checkpoint or the "
                           f"start, within the avoidance clearance {d.clearance * 1000:.0f} mm")
    grid = OccupancyGrid.of(world, closed=end_closed(world))
    if grid.shortest_path(world.start.xy, world.goal, d.body) is None:
        out.append("no grid path for the robot's body with the doors as they end up")
    return out + _mover_problems(world, d)


def time_limit_s(optimal_path_m: float) -> float:
    """[s] A generated world's time limit from its optimal path length [m] (:data:`FAMILY`)."""
    tl = FAMILY["time_limit"]
    return float(math.ceil(tl["base_s"] + tl["per_m_s"] * optimal_path_m))


def generate_one(seed: int, index: int, robot, reach_m: float) -> tuple[WorldConfig, dict]:
    """World ``index`` of the suite of ``seed``: drawn from its own stream until valid;
    (world with its time limit, metrics with the draws it took)."""
    from hybridnav.analysis.world_metrics import world_metrics

    rng = np.random.default_rng([int(seed), int(index)])
    name = f"world_{index:03d}"
    rejected: dict[str, int] = {}
    for attempt in range(1, MAX_ATTEMPTS + 1):
        w, info = draw(rng, robot, reach_m, name)
        problems = validate(w, robot, reach_m)
        if problems:
            key = problems[0].split(":")[0].split(" ")[0]
            rejected[key] = rejected.get(key, 0) + 1
            continue
        m = world_metrics(w, robot, closed=end_closed(w))
        w = replace(w, time_limit_s=time_limit_s(m["optimal_path_m"]))
        m.update({**info, "world": name, "seed": int(seed), "index": int(index), "draws": attempt,
                  "rejected": dict(sorted(rejected.items())), "time_limit_s": w.time_limit_s})
        return w, m
    raise UserError(f"world {index} of seed {seed}: no valid world in {MAX_ATTEMPTS} draws "
                    f"(rejected: {rejected})")


# ---------------------------------------------------------------------- writing


def world_yaml(world: WorldConfig, header: str = "") -> str:
    """The world file's text (docs/formats.md), one element per line, defaults left out."""

    def flow(d: dict) -> str:
        return yaml.safe_dump(d, default_flow_style=True, width=10_000, sort_keys=False).strip()

    def pt(p) -> list[float]:
        return [float(p[0]), float(p[1])]

    L = [f"# {line}" if line else "#" for line in header.splitlines()]
    L += [f"name: {world.name}", f"bounds: {flow([float(v) for v in world.bounds])}", "walls:"]
    L += [f"  - {flow({'name': w.name, 'from': pt(w.from_), 'to': pt(w.to), 'thickness_m': w.thickness_m})}"
          for w in world.walls]
    if world.boxes:
        L.append("boxes:")
        L += [f"  - {flow({'name': b.name, 'center': pt(b.center), 'size': pt(b.size), 'yaw_deg': b.yaw_deg, 'known_to_planner': b.known_to_planner})}"  # noqa: E501
              for b in world.boxes]
    if world.doors:
        L.append("doors:")
        for x in world.doors:
            e = {"name": x.name, "wall": x.wall, "from": pt(x.from_), "to": pt(x.to),
                 "thickness_m": x.thickness_m, "open": x.open}
            if x.toggle_at_s is not None:
                e["toggle_at_s"] = x.toggle_at_s
            if x.toggle_after_checkpoint is not None:
                e["toggle_after_checkpoint"] = x.toggle_after_checkpoint
            L.append(f"  - {flow(e)}")
    if world.moving_obstacles:
        L.append("moving_obstacles:")
        L += [f"  - {flow({'name': m.name, 'center': pt(m.center), 'radius_m': m.radius_m, 'speed_m_s': m.speed_m_s, 'direction': m.direction, 'phase_deg': m.phase_deg})}"  # noqa: E501
              for m in world.moving_obstacles]
    L += [f"start: {flow({'xy': pt(world.start.xy), 'heading_deg': world.start.heading_deg})}",
          f"goal: {flow(pt(world.goal))}", f"time_limit_s: {world.time_limit_s}"]
    return "\n".join(L) + "\n"


def generate(count: int, seed: int, out: str | Path, robot, reach_m: float,
             progress=None) -> list[dict]:
    """Write ``count`` worlds of ``seed`` into ``out``: ``world_<i>.yaml``, its
    ``world_<i>.metrics.json`` and ``suite.csv`` (every world's metrics with its difficulty
    score and rank, ordered by difficulty: :func:`hybridnav.analysis.world_metrics.rank`).
    Returns the metrics rows in generation order."""
    import json
    import os

    from hybridnav.analysis.world_metrics import rank, write_suite_csv

    if count < 1:
        raise UserError(f"--count: {count} (allowed: >= 1)")
    if seed < 0:
        raise UserError(f"--seed: {seed} (allowed: an integer >= 0)")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for i in range(count):
        w, m = generate_one(seed, i, robot, reach_m)
        header = (f"Generated by `hybridnav worlds generate --seed {seed}` (world {i}; "
                  f"hybridnav/experiments/worldgen.py). Do not edit.\n"
                  f"{m['layout']} of {m['rooms']} rooms, narrowest doorway "
                  f"{m['narrowest_doorway_m'] * 1000:.0f} mm, {m['unknown_obstacles']} unknown "
                  f"box(es), {m['movers']} mover(s), {m['closing_doors']} closing door(s). "
                  f"Metrics: {w.name}.metrics.json")
        for path, text in ((out / f"{w.name}.yaml", world_yaml(w, header)),
                           (out / f"{w.name}.metrics.json", json.dumps(m, indent=2, sort_keys=True) + "\n")):
            tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
            tmp.write_text(text)
            os.replace(tmp, path)
        rows.append(m)
        if progress is not None:
            progress(i, m)
    write_suite_csv(rank(rows), out / "suite.csv")
    return rows
