"""The deliberative planner: checkpoints from start to goal over a cell decomposition.

:func:`plan` decomposes the planner's free workspace (:mod:`hybridnav.planning.cells`),
finds the shortest route through the cell adjacency graph and places checkpoints where
the route crosses from one cell to the next, plus the goal (the paper's Figs. 7-9:
checkpoints "located at the doorways and the goal position").

Route cost (the choice the brief leaves open): the length of the polyline
start -> portal midpoint -> portal midpoint -> ... -> goal, where a portal is the
boundary segment shared by two consecutive cells. It is minimised exactly by a shortest
path (networkx Dijkstra) over a *state graph* whose nodes are (portal, cell entered),
so the geometrically shorter route is chosen even when the cells are large (cell
centroids would misjudge large rooms).

Checkpoints: the midpoint of each crossed portal, except that a *narrow cell* the route
passes through (a doorway gap inside a wall: the smaller extent of the cell is at most
max(2 x the thickest wall, the robot diameter)) gets ONE checkpoint at the centre of
the doorway, the mean of its entry and exit portal midpoints, instead of one on each
face. If the start (goal) lies in a narrow cell, the robot is already (will be) in the
doorway and that cell's exit (entry) face gets no checkpoint. Crossing checkpoints
within ``skip_tol_m`` of the start are skipped (already there: the paper's 5 mm reach
criterion).

Errors raise :class:`~hybridnav.core.errors.PlanningError` with a one-line message: start or
goal outside the bounds, inside an obstacle or closer to one than the robot radius, or a
goal that no passage reaches (portals shorter than the robot diameter are impassable).
Pure Python (shapely, networkx); no PyBullet.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass, field

import networkx as nx
from shapely.geometry import Point

from hybridnav.core.errors import PlanningError
from hybridnav.core.world import WorldConfig
from hybridnav.planning.cells import (
    Cell,
    _segment_rect,
    adjacency,
    decompose,
    free_space,
    locate,
    obstacles,
)

XY = tuple[float, float]


@dataclass
class Plan:
    """The planner's output.

    ``checkpoints`` ends with the goal. ``cell_path`` lists the ids of the cells the route
    passes through, from the start cell to the goal cell. ``cells`` and ``graph`` are the
    decomposition and its adjacency graph (after removing impassable portals).
    """

    checkpoints: list[XY]
    cell_path: list[int]
    cells: list[Cell]
    graph: nx.Graph
    start: XY = (0.0, 0.0)
    goal: XY = (0.0, 0.0)
    closed_doors: frozenset[str] = field(default_factory=frozenset)
    narrow_cells: frozenset[int] = field(default_factory=frozenset)
    doorway_cells: frozenset[int] = field(default_factory=frozenset)


def _fmt(p: XY) -> str:
    return f"({p[0]:.4g}, {p[1]:.4g})"


def _check_point(
    label: str,
    p: XY,
    world: WorldConfig,
    obs: list,
    robot_radius_m: float,
    clearance_tol_m: float,
) -> None:
    if not all(math.isfinite(v) for v in p):
        raise PlanningError(f"{label} {p} is not a finite point")
    xmin, ymin, xmax, ymax = world.bounds
    if not (xmin <= p[0] <= xmax and ymin <= p[1] <= ymax):
        raise PlanningError(f"{label} {_fmt(p)} lies outside the world bounds {world.bounds}")
    pt = Point(p)
    for name, poly in obs:
        if poly.covers(pt):
            raise PlanningError(f"{label} {_fmt(p)} lies inside obstacle {name!r}")
    need = robot_radius_m - clearance_tol_m
    if need > 0:
        for name, poly in obs:
            d = poly.distance(pt)
            if d < need:
                raise PlanningError(
                    f"{label} {_fmt(p)} is {d * 1000:.1f} mm from obstacle {name!r}, closer "
                    f"than the robot radius {robot_radius_m * 1000:.1f} mm"
                )


def _in_wall_line(cell: Cell, world: WorldConfig) -> bool:
    """True if the cell is a gap in a wall (or door) line: it lies inside the infinite
    band of that wall's thickness along its centre line."""
    xmin, ymin, xmax, ymax = world.bounds
    L = 2.0 * math.hypot(xmax - xmin, ymax - ymin)
    poly = cell.polygon
    for w in [*world.walls, *world.doors]:
        (ax, ay), (bx, by) = w.from_, w.to
        n = math.hypot(bx - ax, by - ay)
        ux, uy = (bx - ax) / n, (by - ay) / n
        band = _segment_rect((ax - L * ux, ay - L * uy), (bx + L * ux, by + L * uy),
                             w.thickness_m + 1e-9)
        if band.covers(poly):
            return True
    return False


def _prune(start: XY, cps: list[XY], keep: list[bool], obs: list, r: float) -> list[XY]:
    import shapely
    from shapely.geometry import LineString

    blocked = shapely.union_all([p for _, p in obs]) if obs else None

    def clear(a: XY, b: XY) -> bool:
        return blocked is None or LineString([a, b]).distance(blocked) >= r

    out: list[XY] = []
    prev = start
    for i, c in enumerate(cps):
        if not keep[i] and clear(prev, cps[i + 1]):
            continue
        out.append(c)
        prev = c
    return out


def plan(
    world: WorldConfig,
    start_xy: XY,
    goal_xy: XY,
    closed_doors: Collection[str] = frozenset(),
    robot_radius_m: float = 0.0275,
    *,
    open_doors: Collection[str] = frozenset(),
    include_unknown: bool = False,
    skip_tol_m: float = 0.005,
    clearance_tol_m: float = 1e-3,
    prune: bool = False,
) -> Plan:
    """Plan checkpoints from ``start_xy`` to ``goal_xy`` in ``world``.

    ``closed_doors`` names doors closed now in addition to those that start closed;
    ``open_doors`` names initially-closed doors that have opened since. Unknown obstacles
    (``known_to_planner: false``) and moving obstacles are not in the model unless
    ``include_unknown``. ``clearance_tol_m`` forgives a start or goal that is up to that
    much closer than ``robot_radius_m`` to an obstacle (contact slop of a replan while the
    robot touches a wall). ``prune`` (off by default) drops a crossing checkpoint that is
    not a doorway centre when the straight line from the previous kept point to the next
    checkpoint keeps ``robot_radius_m`` clear of every obstacle (fewer checkpoints around
    cluttered rooms, where slab cuts add crossings; no change for the three-room world).
    """
    start = (float(start_xy[0]), float(start_xy[1]))
    goal = (float(goal_xy[0]), float(goal_xy[1]))
    closed = frozenset(closed_doors)
    obs = obstacles(world, closed, include_unknown, open_doors)
    _check_point("start", start, world, obs, robot_radius_m, clearance_tol_m)
    _check_point("goal", goal, world, obs, robot_radius_m, clearance_tol_m)

    free = free_space(world, closed, include_unknown, open_doors)
    cells = decompose(free)
    graph = adjacency(cells)
    diameter = 2.0 * robot_radius_m
    too_narrow = [(u, v) for u, v, L in graph.edges(data="length") if L < diameter]
    graph.remove_edges_from(too_narrow)

    s_cell = locate(cells, start)
    g_cell = locate(cells, goal)
    if s_cell is None or g_cell is None:  # pragma: no cover - guarded by _check_point
        which = "start" if s_cell is None else "goal"
        raise PlanningError(f"{which} is not in the free workspace")

    thick = max([w.thickness_m for w in world.walls] + [d.thickness_m for d in world.doors] + [0.0])
    narrow_lim = max(2.0 * thick, diameter)
    narrow = frozenset(c.id for c in cells if c.min_extent <= narrow_lim + 1e-12)
    doorways = frozenset(c.id for c in cells if c.id in narrow and _in_wall_line(c, world))

    # state graph: ("s",) -> (portal, cell entered) -> ... -> ("g",)
    sg = nx.DiGraph()
    mid = {frozenset((u, v)): d["midpoint"] for u, v, d in graph.edges(data=True)}
    S, G = ("s",), ("g",)
    if s_cell.id == g_cell.id:
        sg.add_edge(S, G, weight=math.dist(start, goal))
    for x in graph.nodes:
        for y in graph.neighbors(x):  # crossing x -> y
            p = frozenset((x, y))
            state = (p, y)
            if x == s_cell.id:
                sg.add_edge(S, state, weight=math.dist(start, mid[p]))
            if y == g_cell.id:
                sg.add_edge(state, G, weight=math.dist(mid[p], goal))
            for z in graph.neighbors(y):
                if z != x:
                    q = frozenset((y, z))
                    sg.add_edge(state, (q, z), weight=math.dist(mid[p], mid[q]))
    if S not in sg or G not in sg or not nx.has_path(sg, S, G):
        shut = sorted(
            d.name for d in world.doors if world.is_enabled(d) and d.name in {n for n, _ in obs}
        )
        extra = f" (closed doors: {', '.join(shut)})" if shut else ""
        raise PlanningError(
            f"goal {_fmt(goal)} is unreachable from start {_fmt(start)}: no passage at "
            f"least {diameter * 1000:.0f} mm wide connects them{extra}"
        )
    states = nx.shortest_path(sg, S, G, weight="weight")[1:-1]

    cell_path = [s_cell.id] + [c for _, c in states]
    crossings = [mid[p] for p, _ in states]  # crossing i leaves cell_path[i], enters [i+1]
    cps: list[XY] = []
    doorway: list[bool] = []
    i = 0
    n = len(crossings)
    while i < n:
        leaving, entering = cell_path[i], cell_path[i + 1]
        if i == 0 and leaving in narrow:
            i += 1  # start is inside a doorway: no checkpoint on its exit face
            continue
        if entering in narrow:
            if i + 1 < n:  # passes through the doorway: one checkpoint at its centre
                a, b = crossings[i], crossings[i + 1]
                cps.append(((a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0))
                doorway.append(entering in doorways)
                i += 2
                continue
            i += 1  # the goal lies in the doorway: no checkpoint on its entry face
            continue
        cps.append(crossings[i])
        doorway.append(False)
        i += 1
    out: list[XY] = []
    kinds: list[bool] = []
    for c, k in zip(cps, doorway, strict=True):
        if math.dist(c, start) <= skip_tol_m or math.dist(c, goal) <= 1e-9:
            continue
        if out and math.dist(out[-1], c) <= 1e-9:
            continue
        out.append((float(c[0]), float(c[1])))
        kinds.append(k)
    out.append(goal)
    kinds.append(True)
    if prune and len(out) > 1:
        out = _prune(start, out, kinds, obs, robot_radius_m)
    return Plan(
        checkpoints=out,
        cell_path=cell_path,
        cells=cells,
        graph=graph,
        start=start,
        goal=goal,
        closed_doors=closed,
        narrow_cells=narrow,
        doorway_cells=doorways,
    )
