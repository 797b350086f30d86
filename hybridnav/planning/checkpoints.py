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

Clearance-aware checkpoints (``clearance_m`` > 0; the scenarios pass the distance at
which the robot's obstacle avoidance falls silent, see
:func:`hybridnav.control.avoidance.quiet_clearance_m`): a checkpoint must be reachable
within 5 mm by a robot under its own avoidance, so it is placed where every wall, wall
end and known obstacle is at least ``clearance_m`` away, and avoidance adds nothing
there (c_o = 0):

- a doorway (narrow cell) whose centre has that clearance keeps its one checkpoint
  there; a narrower one (the three-room world's 110 mm gaps: 55 mm from centre to jamb)
  gets TWO, on its centre line (the line through its entry and exit midpoints), one
  before it and one after it, each at the nearest distance from the doorway where the
  clearance holds. The robot passes the doorway on the straight line between them, along
  the centre line, where the jambs are beside it and only its side sensors see them;
- a crossing of two wide cells moves along its portal to the point nearest the midpoint
  that has the clearance; ``prune`` drops one only where the straight line keeps the
  clearance less the reach (avoidance silent all along it);
- a leg (start to checkpoint, or between two) passing nearer a known obstacle than
  midway between the robot radius and that clearance (two crossings on one straight wall:
  the leg runs along it) gets a detour checkpoint out in the free space;
- where no such point exists (a doorway into a corridor narrower than 2 ``clearance_m``,
  a portal between close obstacles, a goal beside a wall), the checkpoint goes to the
  best available place (the most clearance on the centre line or the portal; the goal
  stays) and :attr:`Plan.warnings` gets one line naming it and the nearest obstacle.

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
import numpy as np
import shapely
from shapely.geometry import LineString, Point

from hybridnav.core.errors import PlanningError
from hybridnav.core.world import WorldConfig
from hybridnav.planning.cells import (
    Cell,
    _segment_rect,
    adjacency,
    decompose,
    doorway_bands,
    free_space_around,
    locate,
    obstacle_union,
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
    #: each checkpoint's clearance from the planner's obstacles [m] (the world model's)
    clearances_m: list[float] = field(default_factory=list)
    #: one line per checkpoint nearer an obstacle than ``clearance_m`` (none when 0)
    warnings: list[str] = field(default_factory=list)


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


def _prune(start: XY, cps: list[XY], keep: list[bool], blocked, r: float) -> list[XY]:
    """The checkpoints ``cps`` without each one not marked in ``keep`` where the straight
    line from the previous kept point to the next checkpoint keeps ``r`` [m] from
    ``blocked`` (the obstacles' union; None: no obstacle)."""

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


# ----------------------------------------------------------------- clearance-aware places

#: [m] step of the searches along a doorway's centre line and along a portal
SEARCH_STEP_M = 0.001
#: how far from a doorway the search for a checkpoint with the clearance goes, in clearances
SEARCH_REACH = 3.0


class _Clearance:
    """Distances from points to the planner's obstacles (shapely, vectorised)."""

    def __init__(self, obs: list, free):
        self.names = [n for n, _ in obs]
        self.polys = np.array([p for _, p in obs], dtype=object)
        self.free = free

    def of(self, pts) -> np.ndarray:
        """Clearance [m] of each point (n x 2) from the nearest obstacle (inf without any)."""
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        if not len(self.polys):
            return np.full(len(pts), math.inf)
        d = shapely.distance(self.polys[:, None], shapely.points(pts)[None, :])
        return d.min(axis=0)

    def nearest(self, p: XY) -> tuple[str, float]:
        """(name, distance [m]) of the obstacle nearest to ``p``."""
        if not len(self.polys):
            return "", math.inf
        d = shapely.distance(self.polys, Point(p))
        k = int(np.argmin(d))
        return self.names[k], float(d[k])

    def passable(self, a: XY, b: XY, r: float) -> bool:
        """Whether the straight segment a-b keeps ``r`` [m] from every obstacle and lies
        in the free workspace."""
        seg = LineString([a, b]) if math.dist(a, b) > 0 else Point(a)
        if not self.free.covers(seg):
            return False
        return not len(self.polys) or float(shapely.distance(self.polys, seg).min()) >= r


def _along(origin: XY, u: XY, clear: _Clearance, need: float, reach: float, r: float, within=None):
    """The point origin + s u, s in [0, reach] (and inside the polygon ``within``, the cell
    the point belongs to), nearest the origin whose clearance is at least ``need`` and that
    the robot (radius ``r``) reaches straight from the origin; else the one with the most
    clearance. Returns (point, clearance [m], ok)."""
    s = np.arange(0.0, reach + 0.5 * SEARCH_STEP_M, SEARCH_STEP_M)
    pts = np.c_[origin[0] + s * u[0], origin[1] + s * u[1]]
    if within is not None:
        inside = shapely.intersects_xy(within.buffer(1e-9), pts[:, 0], pts[:, 1])
        # the run of points from the origin that stays inside (the cell is convex)
        stop = int(np.argmin(inside)) if not inside.all() else len(pts)
        pts = pts[:max(1, stop)]
    c = clear.of(pts)
    best = None
    for k in np.flatnonzero(c >= need):
        p = (float(pts[k, 0]), float(pts[k, 1]))
        if clear.passable(origin, p, r):
            return p, float(c[k]), True
        break  # the first point with the clearance is cut off: take the best reachable one
    for k in np.argsort(-c, kind="stable"):
        p = (float(pts[k, 0]), float(pts[k, 1]))
        if clear.passable(origin, p, r):
            best = (p, float(c[k]), False)
            break
    return best if best is not None else (origin, float(c[0]), False)


#: [m] grid of the search beside a doorway's centre line when the line itself has no place
LATERAL_STEP_M = 0.002


def _beside_line(origin: XY, u: XY, half_width: float, clear: _Clearance, need: float,
                 reach: float, r: float, within=None):
    """As :func:`_along`, but on lines parallel to the centre line, up to ``half_width``
    [m] to either side (an asymmetric doorway: a post beside a wide corridor, whose centre
    line runs nearer one wall than the corridor's): the point with the clearance nearest
    the doorway, then nearest the centre line, that the robot reaches straight from the
    origin. None when there is none."""
    s = np.arange(0.0, reach + 0.5 * LATERAL_STEP_M, LATERAL_STEP_M)
    o = np.arange(-half_width, half_width + 0.5 * LATERAL_STEP_M, LATERAL_STEP_M)
    S, O = np.meshgrid(s, o, indexing="ij")
    pts = np.c_[(origin[0] + S * u[0] - O * u[1]).ravel(), (origin[1] + S * u[1] + O * u[0]).ravel()]
    keep = np.ones(len(pts), dtype=bool)
    if within is not None:
        keep = shapely.intersects_xy(within.buffer(1e-9), pts[:, 0], pts[:, 1])
    c = np.where(keep, clear.of(pts), -np.inf)
    order = np.lexsort((np.abs(O.ravel()), S.ravel()))  # nearest the doorway, then the line
    for k in order[c[order] >= need]:
        p = (float(pts[k, 0]), float(pts[k, 1]))
        if clear.passable(origin, p, r):
            return p, float(c[k]), True
    return None


def _on_portal(seg, clear: _Clearance, need: float):
    """The point of a portal segment nearest its midpoint whose clearance is at least
    ``need``, else the one with the most clearance. Returns (point, clearance [m], ok)."""
    (ax, ay), (bx, by) = seg.coords[0], seg.coords[-1]
    n = max(2, int(math.ceil(seg.length / SEARCH_STEP_M)) + 1)
    f = np.linspace(0.0, 1.0, n)
    pts = np.c_[ax + f * (bx - ax), ay + f * (by - ay)]
    c = clear.of(pts)
    off = np.abs(f - 0.5)
    ok = np.flatnonzero(c >= need)
    if len(ok):
        k = int(ok[np.argmin(off[ok])])
        return (float(pts[k, 0]), float(pts[k, 1])), float(c[k]), True
    k = int(np.lexsort((off, -c))[0])  # most clearance; ties: nearest the midpoint
    return (float(pts[k, 0]), float(pts[k, 1])), float(c[k]), False


#: [m] grid of the search for a detour point beside a leg that grazes an obstacle
DETOUR_GRID_M = 0.01


def _detours(start: XY, cps: list[XY], clear: _Clearance, blocked, need_leg: float,
             need_point: float, robot_radius_m: float) -> list[XY]:
    """Insert a checkpoint where a leg (start -> first checkpoint, or between two) passes
    nearer than ``need_leg`` to an obstacle, as two crossings on one straight wall do (the
    leg runs along the wall between them): of the free points within ``2 need_point`` of
    the leg's box with at least ``need_point`` clearance (or the most there is), the one
    whose two legs keep the most clearance, up to ``need_leg``, and of those the shortest
    detour; only when that beats the direct leg. Once per leg. ``blocked``: the union of
    ``clear``'s obstacles (None: no obstacle)."""
    if blocked is None:
        return cps
    out: list[XY] = []
    prev = start
    for c in cps:
        direct = float(LineString([prev, c]).distance(blocked)) if math.dist(prev, c) > 0 else math.inf
        if direct < need_leg:
            pad = 2.0 * need_point
            x0, x1 = min(prev[0], c[0]) - pad, max(prev[0], c[0]) + pad
            y0, y1 = min(prev[1], c[1]) - pad, max(prev[1], c[1]) + pad
            gx, gy = np.meshgrid(np.arange(x0, x1, DETOUR_GRID_M), np.arange(y0, y1, DETOUR_GRID_M))
            pts = np.c_[gx.ravel(), gy.ravel()]
            pts = pts[shapely.contains_xy(clear.free, pts[:, 0], pts[:, 1])]
            pc = clear.of(pts) if len(pts) else np.zeros(0)
            if len(pts):
                pts, pc = pts[pc >= min(need_point, float(pc.max()))], pc[pc >= min(need_point, float(pc.max()))]
                legs_a = shapely.linestrings(np.stack([np.broadcast_to(prev, pts.shape), pts], axis=1))
                legs_b = shapely.linestrings(np.stack([pts, np.broadcast_to(c, pts.shape)], axis=1))
                score = np.minimum(shapely.distance(legs_a, blocked), shapely.distance(legs_b, blocked))
                ok = shapely.covers(clear.free, legs_a) & shapely.covers(clear.free, legs_b)
                score = np.where(ok, np.minimum(score, need_leg), -np.inf)
                length = (np.hypot(pts[:, 0] - prev[0], pts[:, 1] - prev[1])
                          + np.hypot(pts[:, 0] - c[0], pts[:, 1] - c[1]))
                k = int(np.lexsort((length, -np.round(score / SEARCH_STEP_M)))[0])
                if score[k] > max(direct, robot_radius_m) + SEARCH_STEP_M:
                    out.append((float(pts[k, 0]), float(pts[k, 1])))
        out.append(c)
        prev = c
    return out


def _unit(a: XY, b: XY) -> XY | None:
    d = math.dist(a, b)
    return None if d < 1e-12 else ((b[0] - a[0]) / d, (b[1] - a[1]) / d)


def _into(seg, cell: Cell) -> XY:
    """The unit normal of a portal segment pointing into ``cell``."""
    (ax, ay), (bx, by) = seg.coords[0], seg.coords[-1]
    L = math.hypot(bx - ax, by - ay)
    nx_, ny_ = -(by - ay) / L, (bx - ax) / L
    m = ((ax + bx) / 2.0, (ay + by) / 2.0)
    cx, cy = cell.centroid
    return (nx_, ny_) if (cx - m[0]) * nx_ + (cy - m[1]) * ny_ >= 0 else (-nx_, -ny_)


def _doorway_name(cell: Cell, world: WorldConfig, clear: _Clearance) -> str:
    """A doorway for a message: its door, else the two obstacles nearest its centre."""
    for d in world.doors:
        if world.is_enabled(d):
            mid = ((d.from_[0] + d.to[0]) / 2.0, (d.from_[1] + d.to[1]) / 2.0)
            if cell.polygon.buffer(1e-6).covers(Point(mid)):
                return f"the doorway of door {d.name!r}"
    c = cell.centroid
    if len(clear.polys) >= 2:
        d = shapely.distance(clear.polys, Point(c))
        i, j = (int(k) for k in np.argsort(d, kind="stable")[:2])
        return f"the doorway between {clear.names[i]!r} and {clear.names[j]!r}"
    return f"the passage at {_fmt(c)}"


def _grow_seen(world: WorldConfig, obs, names: frozenset, margin_m: float, points,
               robot_radius_m: float) -> list:
    """The seen unknown obstacles of ``names`` grown by ``margin_m`` (map_unknown_margin_m),
    each by less where one of ``points`` (the start, the goal) would fall inside: by as much
    as leaves it the robot radius and 1 mm, never by a negative amount."""
    unknown = world.unknown_obstacle_names()
    out = []
    for name, poly in obs:
        if name in names and name in unknown:
            room = min(Point(p).distance(poly) for p in points) - robot_radius_m - 1e-3
            m = min(margin_m, room)
            # mitred: a box stays a rectangle (a round buffer's many vertices cut the free
            # space into slivers, and the route then has a checkpoint every few mm)
            poly = poly.buffer(m, join_style="mitre") if m > 0 else poly
        out.append((name, poly))
    return out


def plan(
    world: WorldConfig,
    start_xy: XY,
    goal_xy: XY,
    closed_doors: Collection[str] = frozenset(),
    robot_radius_m: float = 0.0275,
    *,
    open_doors: Collection[str] = frozenset(),
    include_unknown: bool | Collection[str] = False,
    skip_tol_m: float = 0.005,
    clearance_tol_m: float = 1e-3,
    prune: bool = False,
    clearance_m: float = 0.0,
    unknown_margin_m: float = 0.0,
    horizontal_doorways: bool = False,
    horizontal_doorways_prunable: bool = False,
) -> Plan:
    """Plan checkpoints from ``start_xy`` to ``goal_xy`` in ``world``.

    ``closed_doors`` names doors closed now in addition to those that start closed;
    ``open_doors`` names initially-closed doors that have opened since. Unknown obstacles
    (``known_to_planner: false``) and moving obstacles are not in the model unless
    ``include_unknown`` (True: every unknown obstacle; a collection: those it names, each
    grown by ``unknown_margin_m``, or by less where the start or the goal is nearer it than
    the robot radius plus that margin: by as much as leaves them the robot radius, 1 mm
    spare, and not at all where they have less). ``clearance_tol_m`` forgives a start or goal that is up to that
    much closer than ``robot_radius_m`` to an obstacle (contact slop of a replan while the
    robot touches a wall). ``prune`` (off by default) drops a crossing checkpoint that is
    not a doorway centre when the straight line from the previous kept point to the next
    checkpoint keeps ``robot_radius_m`` clear of every obstacle (fewer checkpoints around
    cluttered rooms, where slab cuts add crossings; no change for the three-room world).
    ``clearance_m`` > 0 places every checkpoint at least that far from the planner's
    obstacles where it can (see the module docstring: clearance-aware checkpoints) and
    lists the ones it cannot place so in ``Plan.warnings``; 0 keeps portal midpoints and
    doorway centres. ``horizontal_doorways`` (off: as the planner was) makes a doorway in
    a horizontal wall a cell of its own (:func:`hybridnav.planning.cells.doorway_bands`), so
    it gets a doorway's checkpoints; with ``horizontal_doorways_prunable`` too, ``prune``
    may drop those as it drops a crossing's (``architecture.horizontal_doorways[_prunable]``).
    """
    start = (float(start_xy[0]), float(start_xy[1]))
    goal = (float(goal_xy[0]), float(goal_xy[1]))
    closed = frozenset(closed_doors)
    obs = obstacles(world, closed, include_unknown, open_doors)
    if unknown_margin_m > 0 and isinstance(include_unknown, (set, frozenset, list, tuple)):
        obs = _grow_seen(world, obs, frozenset(include_unknown), unknown_margin_m, (start, goal),
                         robot_radius_m)
    _check_point("start", start, world, obs, robot_radius_m, clearance_tol_m)
    _check_point("goal", goal, world, obs, robot_radius_m, clearance_tol_m)

    blocked = obstacle_union(obs)  # once per plan: the free space, prune and detours use it
    free = free_space_around(world, blocked)
    cells = decompose(free, doorway_bands(world) if horizontal_doorways else ())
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
    # with horizontal_doorways_prunable, a doorway cell of a horizontal wall's gap keeps its
    # checkpoints only where prune would keep a crossing's (the line grazes a known obstacle)
    prunable = frozenset(c.id for c in cells if horizontal_doorways_prunable and c.band and c.id in doorways)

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
    portals = [graph.edges[tuple(p)]["segment"] for p, _ in states]
    by_id = {c.id: c for c in cells}
    clear = _Clearance(obs, free) if clearance_m > 0 else None
    short: dict[XY, str] = {}  # checkpoints placed without the clearance -> what they are

    def warn(p: XY, what: str) -> None:
        short[(float(p[0]), float(p[1]))] = what

    def beside(i: int) -> list[XY]:
        """Checkpoints for a pass through narrow cell cell_path[i + 1], entered by crossing
        i and left by crossing i + 1 (either may be absent: start or goal in the cell)."""
        cell = by_id[cell_path[i + 1]]
        a = crossings[i] if i >= 0 else None
        b = crossings[i + 1] if i + 1 < n else None
        centre = ((a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0) if a and b else None
        if clear is None:
            return [centre] if centre else []
        if centre and clear.of([centre])[0] >= clearance_m:
            return [centre]  # a doorway wide enough: its centre, as the paper draws it
        u = _unit(a, b) if a and b else None
        reach = SEARCH_REACH * clearance_m

        def place(o: XY, d: XY, portal, room: Cell, other: XY, what: str) -> list[XY]:
            """The checkpoint on the line from crossing ``o`` along ``d`` (away from the
            doorway) into ``room``, or beside that line; none if ``other`` (the start before
            the doorway, the goal after it) already lies between it and the doorway."""
            p, _, ok = _along(o, d, clear, clearance_m, reach, robot_radius_m, room.polygon)
            if not ok:
                side = _beside_line(o, d, 0.5 * portal.length - robot_radius_m, clear, clearance_m,
                                    reach, robot_radius_m, room.polygon)
                if side is not None:
                    p, _, ok = side
            ahead = (other[0] - o[0]) * d[0] + (other[1] - o[1]) * d[1]
            off = abs((other[0] - o[0]) * d[1] - (other[1] - o[1]) * d[0])
            if 0.0 <= ahead <= math.dist(o, p) and off <= 0.5 * portal.length:
                return []  # a replan at the doorway: the robot is already past that point
            if not ok:
                warn(p, f"checkpoint {what} {_doorway_name(cell, world, clear)}")
            return [p]

        out = []
        if a is not None:
            ui = u or _into(portals[i], cell)
            out += place(a, (-ui[0], -ui[1]), portals[i], by_id[cell_path[i]], start, "before")
        if b is not None:
            uo = u or _into(portals[i + 1], by_id[cell_path[i + 2]])
            out += place(b, uo, portals[i + 1], by_id[cell_path[i + 2]], goal, "after")
        return out

    cps: list[XY] = []
    doorway: list[bool] = []
    i = 0
    n = len(crossings)
    while i < n:
        leaving, entering = cell_path[i], cell_path[i + 1]
        if i == 0 and leaving in narrow:
            # start is inside a doorway: no checkpoint on its exit face (one after it, when
            # the checkpoints keep their clearance)
            if clear is not None:
                extra = beside(-1)
                cps += extra
                doorway += [leaving in doorways and leaving not in prunable] * len(extra)
            i += 1
            continue
        if entering in narrow:
            # passes through the doorway (or the goal lies in it): its centre, or a
            # checkpoint before and after it
            extra = beside(i)
            cps += extra
            doorway += [entering in doorways and entering not in prunable] * len(extra)
            i += 2 if i + 1 < n else 1
            continue
        c = crossings[i]
        if clear is not None:
            c, _, ok = _on_portal(portals[i], clear, clearance_m)
            if not ok:
                warn(c, "checkpoint between two cells")
        cps.append(c)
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
        # with clearance-aware checkpoints a crossing is dropped only where the straight line
        # keeps the clearance too, less the reach (skip_tol_m): avoidance stays silent for a
        # robot on that line. A line that grazes a known obstacle is one avoidance deflects
        # the robot from, into whatever lies beside it.
        out = _prune(start, out, kinds, blocked, max(robot_radius_m, clearance_m - skip_tol_m))
    if clear is not None:
        # a leg nearer an obstacle than midway between touching it (the robot radius) and
        # silence (the clearance less the reach) gets a detour: the robot following it would
        # be pushed off it all along, or scrape the obstacle
        graze = 0.5 * (robot_radius_m + clearance_m - skip_tol_m)
        out = _detours(start, out, clear, blocked, graze, clearance_m, robot_radius_m)
    clearances = [float(v) for v in (clear or _Clearance(obs, free)).of(out)]
    warnings: list[str] = []
    for p, c in zip(out[:-1], clearances[:-1], strict=True):  # those that survived pruning
        if p in short:
            name, _ = clear.nearest(p)
            warnings.append(
                f"{short[p]} {_fmt(p)} is {c * 1000:.0f} mm from {name!r}, nearer than the "
                f"{clearance_m * 1000:.0f} mm at which obstacle avoidance falls silent: the robot "
                f"may be held off it (no place with that clearance within reach)")
    if clear is not None and clearances[-1] < clearance_m:
        name, _ = clear.nearest(goal)
        warnings.append(
            f"goal {_fmt(goal)} is {clearances[-1] * 1000:.0f} mm from {name!r}, nearer than "
            f"the {clearance_m * 1000:.0f} mm at which obstacle avoidance falls silent: the "
            f"robot may not come to rest within reach of it")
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
        clearances_m=clearances,
        warnings=list(dict.fromkeys(warnings)),
    )
