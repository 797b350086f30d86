"""The planner's world model as free workspace, and its decomposition into convex cells.

The paper's planner (§2.1) runs "a variation of the cell decomposition method" in the
robot's *workspace*, not its configuration space: obstacles are not inflated by the robot
radius. Here:

- :func:`obstacles` lists the planner-visible obstacles of a world as shapely polygons
  (walls, enabled boxes and cylinders that are ``known_to_planner``, closed doors; never
  the moving obstacles);
- :func:`free_space` is the world bounds rectangle minus those obstacles;
- :func:`decompose` cuts the free space into vertical slabs at every vertex x-coordinate
  (a trapezoidal decomposition: every slab piece is a convex trapezoid) and then greedily
  merges adjacent cells whose union is convex, which leaves few cells: for the three-room
  world one cell per room plus one thin cell per doorway gap inside a wall;
- :func:`adjacency` is the cell adjacency graph, an edge per pair of cells sharing a
  boundary segment of positive length, with the segment stored on the edge.

Pure Python (shapely, networkx); no PyBullet.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Iterable
from dataclasses import dataclass

import networkx as nx
import shapely
from shapely.geometry import LineString, MultiPolygon, Point, Polygon, box

from hybridnav.core.world import WorldConfig

XY = tuple[float, float]

#: [m] geometric tolerance for touching cells (well below any world feature size)
EPS = 1e-9
#: relative area tolerance of the convexity test (union area vs. convex hull area)
CONVEX_RTOL = 1e-9
#: segments of the circle polygon used for a cylinder (circumscribed, so it covers the disc)
CYLINDER_SEGMENTS = 16


@dataclass(frozen=True)
class Cell:
    """A convex cell of the free workspace; ``band``: it lies in a doorway band of
    :func:`decompose` (a gap of a horizontal wall line)."""

    id: int
    polygon: Polygon
    band: bool = False

    @property
    def centroid(self) -> XY:
        c = self.polygon.centroid
        return (c.x, c.y)

    @property
    def min_extent(self) -> float:
        """The smaller side of the cell's minimum rotated bounding rectangle [m]."""
        r = self.polygon.minimum_rotated_rectangle
        if not isinstance(r, Polygon):  # degenerate
            return 0.0
        xs, ys = r.exterior.coords.xy
        a = math.dist((xs[0], ys[0]), (xs[1], ys[1]))
        b = math.dist((xs[1], ys[1]), (xs[2], ys[2]))
        return min(a, b)


# ----------------------------------------------------------------------------- geometry


def _segment_rect(a: XY, b: XY, thickness: float, extend: float = 0.0) -> Polygon:
    """The rectangle of ``thickness`` around the segment a-b, its flat ends ``extend`` [m]
    beyond a and b.

    Built from the unit normal directly (not shapely's buffer) so that axis-aligned walls
    get exact corner coordinates and touching walls share vertices exactly.
    """
    dx, dy = b[0] - a[0], b[1] - a[1]
    n = math.hypot(dx, dy)
    if extend:
        ex, ey = extend * dx / n, extend * dy / n
        a, b = (a[0] - ex, a[1] - ey), (b[0] + ex, b[1] + ey)
    if dx == 0.0:
        nx_, ny_ = (-1.0 if dy > 0 else 1.0), 0.0
    elif dy == 0.0:
        nx_, ny_ = 0.0, (1.0 if dx > 0 else -1.0)
    else:
        nx_, ny_ = -dy / n, dx / n
    h = thickness / 2.0
    ox, oy = nx_ * h, ny_ * h
    return Polygon(
        [
            (a[0] + ox, a[1] + oy),
            (b[0] + ox, b[1] + oy),
            (b[0] - ox, b[1] - oy),
            (a[0] - ox, a[1] - oy),
        ]
    )


def _box_poly(center: XY, size: XY, yaw_deg: float) -> Polygon:
    hx, hy = size[0] / 2.0, size[1] / 2.0
    if yaw_deg % 360.0 == 0.0:
        return box(center[0] - hx, center[1] - hy, center[0] + hx, center[1] + hy)
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    pts = [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
    return Polygon([(center[0] + c * x - s * y, center[1] + s * x + c * y) for x, y in pts])


def _circle_poly(center: XY, radius: float, n: int = CYLINDER_SEGMENTS) -> Polygon:
    """A regular n-gon circumscribing the disc (so the obstacle is never under-estimated)."""
    R = radius / math.cos(math.pi / n)
    return Polygon(
        [
            (center[0] + R * math.cos(2 * math.pi * (k + 0.5) / n),
             center[1] + R * math.sin(2 * math.pi * (k + 0.5) / n))
            for k in range(n)
        ]
    )


def door_is_closed(
    door, closed_doors: Collection[str] = (), open_doors: Collection[str] = ()
) -> bool:
    """A door is closed if it starts closed (``open: false``) or is named in
    ``closed_doors``, unless it is named in ``open_doors`` (opened since t = 0)."""
    if door.name in open_doors:
        return False
    return (not door.open) or door.name in closed_doors


def obstacles(
    world: WorldConfig,
    closed_doors: Collection[str] = (),
    include_unknown: bool | Collection[str] = False,
    open_doors: Collection[str] = (),
) -> list[tuple[str, Polygon]]:
    """The obstacles in the planner's world model as ``(name, polygon)``.

    Walls always, extended by half their thickness beyond both ends as the simulator
    builds them (docs/formats.md: walls that meet close the corner), so that a doorway's
    width and a wall end's position are those the robot meets; boxes and cylinders if
    enabled (non-optional or listed in ``world.enable``) and ``known_to_planner`` (or
    ``include_unknown``: True for all of them, or a collection of the names of those to
    include (a set, frozenset, list or tuple: the unknown obstacles the robot has seen,
    ``architecture.map_unknown_obstacles``; anything else counts by its truth));
    doors if enabled and closed (see :func:`door_is_closed`; a
    disabled optional door is absent = open). Moving obstacles are never part of the
    planner's model.
    """
    out: list[tuple[str, Polygon]] = []
    if isinstance(include_unknown, (set, frozenset, list, tuple)):
        names, include_all = frozenset(include_unknown), False
    else:
        names, include_all = frozenset(), bool(include_unknown)
    for w in world.walls:
        out.append((w.name, _segment_rect(w.from_, w.to, w.thickness_m, 0.5 * w.thickness_m)))
    for b in world.boxes:
        if world.is_enabled(b) and (b.known_to_planner or include_all or b.name in names):
            out.append((b.name, _box_poly(b.center, b.size, b.yaw_deg)))
    for c in world.cylinders:
        if world.is_enabled(c) and (c.known_to_planner or include_all or c.name in names):
            out.append((c.name, _circle_poly(c.center, c.radius_m)))
    for d in world.doors:
        if world.is_enabled(d) and door_is_closed(d, closed_doors, open_doors):
            out.append((d.name, _segment_rect(d.from_, d.to, d.thickness_m)))
    return out


def free_space(
    world: WorldConfig,
    closed_doors: Collection[str] = frozenset(),
    include_unknown: bool = False,
    open_doors: Collection[str] = frozenset(),
) -> Polygon | MultiPolygon:
    """The free workspace: the bounds rectangle minus every obstacle of :func:`obstacles`.

    Not the configuration space: obstacles are *not* inflated by the robot radius.
    """
    return free_space_around(world, obstacle_union(obstacles(world, closed_doors, include_unknown, open_doors)))


def obstacle_union(obs: list[tuple[str, Polygon]]):
    """The union of the polygons of :func:`obstacles`' list (None when it is empty)."""
    return shapely.union_all([p for _, p in obs]) if obs else None


def free_space_around(world: WorldConfig, blocked) -> Polygon | MultiPolygon:
    """:func:`free_space` from the obstacles' union ``blocked`` (:func:`obstacle_union`)."""
    bounds = box(*world.bounds)
    if blocked is None:
        return bounds
    return _polygonal(bounds.difference(blocked))


def _polygonal(g) -> Polygon | MultiPolygon:
    """Keep only the polygonal parts of a shapely result (drop stray lines and points)."""
    if isinstance(g, (Polygon, MultiPolygon)):
        return g
    polys = [p for p in getattr(g, "geoms", []) if isinstance(p, Polygon) and p.area > 0]
    if len(polys) == 1:
        return polys[0]
    return MultiPolygon(polys)


def _polygons(g) -> list[Polygon]:
    if isinstance(g, Polygon):
        return [g] if not g.is_empty and g.area > 0 else []
    return [p for q in getattr(g, "geoms", []) for p in _polygons(q)]


# ----------------------------------------------------------------------------- cells


def shared_segment(a: Polygon, b: Polygon, eps: float = EPS) -> LineString | None:
    """The boundary segment shared by two interior-disjoint convex polygons, or None.

    Tolerant to rounding: the part of ``b``'s boundary within ``eps`` of ``a``. For two
    convex cells this is one segment (or a point, which does not count).
    """
    if not a.bounds or not b.bounds:
        return None
    ax0, ay0, ax1, ay1 = a.bounds
    bx0, by0, bx1, by1 = b.bounds
    if ax0 > bx1 + eps or bx0 > ax1 + eps or ay0 > by1 + eps or by0 > ay1 + eps:
        return None
    inter = a.boundary.intersection(b.boundary)  # exact when the cells share vertices
    if inter.is_empty or inter.length <= 10 * eps:
        inter = b.boundary.intersection(a.buffer(eps, join_style="mitre"))
        if inter.is_empty or inter.length <= 10 * eps:
            return None
    pts = [c for ls in _lines(inter) for c in ls.coords]
    if len(pts) < 2:
        return None
    # the two coordinates farthest apart along the segment's direction
    p0 = pts[0]
    far = max(pts, key=lambda p: (p[0] - p0[0]) ** 2 + (p[1] - p0[1]) ** 2)
    other = max(pts, key=lambda p: (p[0] - far[0]) ** 2 + (p[1] - far[1]) ** 2)
    seg = LineString(sorted([far, other]))
    return seg if seg.length > 10 * eps else None


def _lines(g) -> list[LineString]:
    if isinstance(g, LineString):
        return [g]
    return [q for p in getattr(g, "geoms", []) for q in _lines(p)]


def _slab_xs(free: Polygon | MultiPolygon) -> list[float]:
    xs: list[float] = []
    for p in _polygons(free):
        xs.extend(x for x, _ in p.exterior.coords)
        for r in p.interiors:
            xs.extend(x for x, _ in r.coords)
    xs.sort()
    out: list[float] = []
    for x in xs:
        if not out or x - out[-1] > EPS:
            out.append(x)
    return out


def _is_convex_union(a: Polygon, b: Polygon) -> Polygon | None:
    u = a.union(b)
    if not isinstance(u, Polygon) or u.interiors:
        return None
    hull = u.convex_hull
    if u.area >= hull.area * (1.0 - CONVEX_RTOL):
        return hull
    return None


def doorway_bands(world: WorldConfig) -> list[Polygon]:
    """The gaps in the world's horizontal wall lines: for each line of horizontal walls
    (one y, one thickness), the rectangle of that thickness between two consecutive wall
    pieces on it (walls extended by half their thickness, as :func:`obstacles` builds
    them). A door standing in such a gap is inside its rectangle."""
    lines: dict[tuple[float, float], list[tuple[float, float]]] = {}
    for w in world.walls:
        (ax, ay), (bx, by) = w.from_, w.to
        if ay != by:
            continue
        h = 0.5 * w.thickness_m
        lines.setdefault((ay, w.thickness_m), []).append((min(ax, bx) - h, max(ax, bx) + h))
    out: list[Polygon] = []
    for (y, t), spans in sorted(lines.items()):
        spans.sort()
        end = spans[0][1]
        for lo, hi in spans[1:]:
            if lo > end + EPS:
                out.append(box(end, y - 0.5 * t, lo, y + 0.5 * t))
            end = max(end, hi)
    return out


def _cut_bands(p: Polygon, xa: float, xb: float, bands: list[Polygon]) -> list[Polygon] | None:
    """``p`` (a slab piece from ``xa`` to ``xb``) cut along the first of ``bands`` that
    crosses it from side to side: [the band's piece, the rest ...] ([p] where p is the
    band's piece already), else None."""
    for r in bands:
        rx0, ry0, rx1, ry1 = r.bounds
        if rx0 > xa + EPS or rx1 < xb - EPS:
            continue  # the gap does not span the slab
        cut = box(xa, ry0, xb, ry1)
        gap = p.intersection(cut)
        if not isinstance(gap, Polygon) or abs(gap.area - cut.area) > 1e-12 * max(cut.area, 1e-12) + EPS * EPS:
            continue  # the band does not lie across the piece
        rest = [q for q in _polygons(p.difference(cut)) if q.area > EPS * EPS]
        return [gap, *rest] if rest else [p]
    return None


def decompose(free: Polygon | MultiPolygon, bands: Iterable[Polygon] = ()) -> list[Cell]:
    """A decomposition of the free workspace into few convex cells.

    1. Vertical slab (trapezoidal) decomposition: cut at every vertex x-coordinate; each
       connected piece of a slab has no vertex strictly inside its x-range, so it is a
       convex trapezoid.
    2. With ``bands`` (:func:`doorway_bands`: the gaps of horizontal wall lines), a slab
       piece that a band crosses from side to side is cut along it, and its pieces in
       bands merge only with each other: a doorway in a horizontal wall, which spans its
       slabs, is then a thin cell of its own as a doorway in a vertical wall is (the thin
       slab inside the wall). Without bands (the default) the decomposition is as it was.
    3. Greedy merging: repeatedly merge the pair of adjacent cells with the longest shared
       boundary whose union is convex (union area = convex hull area within a relative
       1e-9); the merged cell is that hull (collinear vertices removed).

    Cell ids are 0..n-1 in order of (min x, min y) of the cells, so results are
    deterministic.
    """
    xs = _slab_xs(free)
    if len(xs) < 2:
        return []
    y0, y1 = free.bounds[1] - 1.0, free.bounds[3] + 1.0
    polys: list[Polygon] = []
    bands = list(bands)
    gaps: set[int] = set()  # pieces in a band: they merge only with each other
    for xa, xb in zip(xs[:-1], xs[1:], strict=True):
        piece = free.intersection(box(xa, y0, xb, y1))
        todo = [p for p in _polygons(piece) if p.area > EPS * EPS]
        while todo:
            p = todo.pop(0)
            cut = _cut_bands(p, xa, xb, bands) if bands else None
            if cut is not None:
                gaps.add(len(polys))
                p, todo = cut[0], cut[1:] + todo
            polys.append(shapely.normalize(p.simplify(0.0)))

    # adjacency among the current polygons, with shared lengths
    alive: dict[int, Polygon] = dict(enumerate(polys))
    nbrs: dict[int, dict[int, float]] = {i: {} for i in alive}
    ids = list(alive)
    for ii, i in enumerate(ids):
        for j in ids[ii + 1:]:
            s = shared_segment(alive[i], alive[j])
            if s is not None:
                nbrs[i][j] = nbrs[j][i] = s.length
    next_id = len(polys)
    rejected: set[tuple[int, int]] = set()
    while True:
        cands = sorted(
            ((L, i, j) for i in nbrs for j, L in nbrs[i].items()
             if i < j and (i, j) not in rejected and (i in gaps) == (j in gaps)),
            key=lambda t: (-t[0], t[1], t[2]),
        )
        merged = False
        for _, i, j in cands:
            hull = _is_convex_union(alive[i], alive[j])
            if hull is None:
                rejected.add((i, j))
                continue
            k = next_id
            next_id += 1
            alive[k] = hull
            if i in gaps:
                gaps.add(k)
            near = (set(nbrs[i]) | set(nbrs[j])) - {i, j}
            for n in (i, j):
                for m in nbrs.pop(n):
                    nbrs[m].pop(n, None)
                del alive[n]
            nbrs[k] = {}
            for m in near:
                s = shared_segment(alive[k], alive[m])
                if s is not None:
                    nbrs[k][m] = nbrs[m][k] = s.length
            merged = True
            break
        if not merged:
            break
    ordered = sorted(alive.items(), key=lambda kp: (round(kp[1].bounds[0], 9), round(kp[1].bounds[1], 9)))
    return [Cell(i, p, k in gaps) for i, (k, p) in enumerate(ordered)]


def adjacency(cells: Iterable[Cell]) -> nx.Graph:
    """The cell adjacency graph: nodes are cell ids (attribute ``cell``); an edge joins two
    cells that share a boundary segment of positive length, stored as the edge attribute
    ``segment`` (a LineString), with ``length`` and ``midpoint`` (x, y)."""
    cells = list(cells)
    g = nx.Graph()
    for c in cells:
        g.add_node(c.id, cell=c)
    for ii, a in enumerate(cells):
        for b in cells[ii + 1:]:
            s = shared_segment(a.polygon, b.polygon)
            if s is not None:
                m = s.interpolate(0.5, normalized=True)
                g.add_edge(a.id, b.id, segment=s, length=s.length, midpoint=(m.x, m.y))
    return g


def locate(cells: Iterable[Cell], xy: XY, tol: float = 1e-7) -> Cell | None:
    """The cell containing point ``xy`` (the first by id if it is on a shared boundary)."""
    p = Point(xy)
    best, best_d = None, math.inf
    for c in cells:
        d = c.polygon.distance(p)
        if d <= tol and d < best_d:
            best, best_d = c, d
            if d == 0.0:
                break
    return best
