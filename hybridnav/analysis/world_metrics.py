"""Difficulty metrics of a world (issue 28): BARN's, on an occupancy grid, and the rooms'.

BARN (Perille et al., "Benchmarking Metric Ground Navigation", SSRR 2020) orders its
worlds by five metrics of a map and the path through it. Here they are computed on an
occupancy grid of the world (:class:`OccupancyGrid`, ``RESOLUTION_M`` = 5 mm): a cell is
occupied when its centre lies within half a cell of a wall, a box or cylinder (known to
the planner or not) or a door closed as the doors end up (:func:`end_closed` of the
generator; the caller passes the closed set), and the bounds' outside counts as occupied.
The path is the shortest 8-connected grid path of the robot's centre through the free
configuration space (cells farther than the body radius from every occupied cell), from
start to goal; BARN's metrics average over that path's cells:

- ``dco_m``, distance to the closest obstacle: the Euclidean distance transform of the
  occupancy grid at each path cell [m] (the distance from the robot's centre);
- ``visibility_m``: the mean, over the 8 grid directions, of the free length of a ray from
  the cell to the first occupied cell [m];
- ``dispersion``: the number of changes between "the ray meets an obstacle" and "it does
  not" around 16 rays (the 8 grid directions and the 8 between them) cast up to
  ``DISPERSION_RADIUS`` clearances (2 x the robot's quiet clearance: 148 mm for the
  Khepera, what its avoidance reacts to with room to turn) from the cell: the number of
  openings the sensing horizon sees, BARN's "dispersion";
- ``characteristic_dimension_m``: the least, over 4 axes (x, y and the diagonals), of the
  free length through the cell in both directions of the axis [m]; small in doorways;
- ``tortuosity``: the optimal path's length over the straight distance start-goal (the
  arc-chord ratio).

Rooms add what BARN's open fields do not have: ``narrowest_doorway_m`` (the narrowest
gap between two collinear wall pieces, wall ends as the simulator builds them, or door),
``narrowest_on_path_m`` (the least characteristic dimension on the path), the numbers of
unknown obstacles, movers and doors that change, and ``optimal_path_m``, the length of
the grid path shortened by line of sight on the grid (string pulling: from each kept
point, the farthest later path point seen through free configuration space), with
``optimal_time_s`` = it / the robot's top speed, and ``planner_path_m``, the planner's
route (start, checkpoints, goal) in the true world with the doors as they end up.

:func:`rank` combines them into one ``difficulty`` in [0, 1] for a suite: the mean of
each metric's percentile rank over the suite, oriented so that higher is harder (less
clearance, visibility, characteristic dimension and narrower doorways; more dispersion,
tortuosity, unknown obstacles, movers, closing doors and path), equal weights; the suite
is ordered by it (``difficulty_rank`` 1 = easiest).
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Collection
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hybridnav.core.world import WorldConfig

XY = tuple[float, float]

#: [m] the occupancy grid's cell size
RESOLUTION_M = 0.005
#: dispersion's ray length, in the robot's quiet clearances (avoidance falls silent beyond one)
DISPERSION_RADIUS = 2.0
DIRS8 = [(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1)]
DIRS16 = [(1, 0), (2, 1), (1, 1), (1, 2), (0, 1), (-1, 2), (-1, 1), (-2, 1),
          (-1, 0), (-2, -1), (-1, -1), (-1, -2), (0, -1), (1, -2), (1, -1), (2, -1)]
#: (metric, +1 if a larger value is harder, -1 if easier): the parts of ``difficulty``
DIFFICULTY_PARTS = (
    ("dco_m", -1), ("visibility_m", -1), ("dispersion", +1), ("characteristic_dimension_m", -1),
    ("tortuosity", +1), ("narrowest_doorway_m", -1), ("unknown_obstacles", +1), ("movers", +1),
    ("closing_doors", +1), ("optimal_path_m", +1),
)


@dataclass
class OccupancyGrid:
    """``occupied[row, col]``: row along y, col along x; cell (r, c) has its centre at
    (x0 + (c + 0.5) res, y0 + (r + 0.5) res)."""

    occupied: np.ndarray
    x0: float
    y0: float
    res: float

    @classmethod
    def of(cls, world: WorldConfig, closed: Collection[str] = (), res: float = RESOLUTION_M) -> OccupancyGrid:
        """The grid of ``world``: walls, every enabled box and cylinder (known to the planner
        or not) and the doors named in ``closed``, which are exactly the closed ones (a door
        closed at t = 0 and not named counts as opened)."""
        import shapely

        from hybridnav.planning.cells import obstacles

        xmin, ymin, xmax, ymax = world.bounds
        nc, nr = int(math.ceil((xmax - xmin) / res)), int(math.ceil((ymax - ymin) / res))
        initially_closed = {d.name for d in world.doors if not d.open}
        obs = obstacles(world, closed, include_unknown=True, open_doors=initially_closed - set(closed))
        xs = xmin + (np.arange(nc) + 0.5) * res
        ys = ymin + (np.arange(nr) + 0.5) * res
        X, Y = np.meshgrid(xs, ys)
        occ = np.zeros((nr, nc), bool)
        if obs:
            union = shapely.union_all([p for _, p in obs]).buffer(0.5 * res)
            occ = shapely.contains_xy(union, X, Y)
        return cls(np.asarray(occ, bool), float(xmin), float(ymin), float(res))

    def cell(self, p: XY) -> tuple[int, int]:
        r = int(np.clip((p[1] - self.y0) // self.res, 0, self.occupied.shape[0] - 1))
        c = int(np.clip((p[0] - self.x0) // self.res, 0, self.occupied.shape[1] - 1))
        return r, c

    def xy(self, rc) -> XY:
        return (self.x0 + (rc[1] + 0.5) * self.res, self.y0 + (rc[0] + 0.5) * self.res)

    def distance(self) -> np.ndarray:
        """[m] each cell centre's distance to the nearest occupied cell centre (0 inside),
        the bounds' outside counted as occupied."""
        from scipy import ndimage

        padded = np.pad(~self.occupied, 1, constant_values=False)
        return ndimage.distance_transform_edt(padded)[1:-1, 1:-1] * self.res

    def free_for(self, radius_m: float) -> np.ndarray:
        """The configuration space of a disc of ``radius_m``: cells farther than it from
        every occupied cell."""
        return self.distance() > radius_m

    def shortest_path(self, start: XY, goal: XY, radius_m: float) -> list[tuple[int, int]] | None:
        """The shortest 8-connected path of cells from start to goal through
        :meth:`free_for` ``radius_m`` (None if there is none)."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import dijkstra

        free = self.free_for(radius_m)
        s, g = self.cell(start), self.cell(goal)
        if not (free[s] and free[g]):
            return None
        nr, nc = free.shape
        idx = np.arange(nr * nc).reshape(nr, nc)
        rows, cols, w = [], [], []
        for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
            a = free[max(0, -dr):nr - max(0, dr), max(0, -dc):nc - max(0, dc)]
            b = free[max(0, dr):nr - max(0, -dr), max(0, dc):nc - max(0, -dc)]
            ia = idx[max(0, -dr):nr - max(0, dr), max(0, -dc):nc - max(0, dc)]
            ib = idx[max(0, dr):nr - max(0, -dr), max(0, dc):nc - max(0, -dc)]
            ok = a & b
            rows.append(ia[ok])
            cols.append(ib[ok])
            w.append(np.full(int(ok.sum()), math.hypot(dr, dc)))
        r_, c_, w_ = np.concatenate(rows), np.concatenate(cols), np.concatenate(w)
        graph = coo_matrix((np.concatenate([w_, w_]), (np.concatenate([r_, c_]), np.concatenate([c_, r_]))),
                           shape=(nr * nc, nr * nc)).tocsr()
        dist, pred = dijkstra(graph, indices=int(idx[s]), return_predecessors=True)
        if not np.isfinite(dist[idx[g]]):
            return None
        out, k = [], int(idx[g])
        while k >= 0:
            out.append((k // nc, k % nc))
            if k == idx[s]:
                break
            k = int(pred[k])
        return out[::-1]

    def sees(self, free: np.ndarray, a, b) -> bool:
        """Whether the straight line between cells a and b stays in ``free``."""
        n = int(max(abs(b[0] - a[0]), abs(b[1] - a[1])) * 2) + 1
        rr = np.rint(np.linspace(a[0], b[0], n + 1)).astype(int)
        cc = np.rint(np.linspace(a[1], b[1], n + 1)).astype(int)
        return bool(free[rr, cc].all())

    def ray_lengths(self, cells: np.ndarray, dirs, max_cells: int | None = None) -> np.ndarray:
        """[cells] (n, len(dirs)): steps along each direction from each cell until the first
        occupied cell or the grid's edge (capped at ``max_cells`` steps)."""
        nr, nc = self.occupied.shape
        cap = max_cells if max_cells is not None else nr + nc
        out = np.full((len(cells), len(dirs)), cap, dtype=np.int64)
        for j, (dc, dr) in enumerate(dirs):
            alive = np.ones(len(cells), bool)
            for k in range(1, cap + 1):
                r = cells[:, 0] + k * dr
                c = cells[:, 1] + k * dc
                inside = (r >= 0) & (r < nr) & (c >= 0) & (c < nc)
                hit = ~inside
                hit[inside] |= self.occupied[r[inside], c[inside]]
                stop = alive & hit
                out[stop, j] = k - 1
                alive &= ~hit
                if not alive.any():
                    break
        return out


def string_pull(grid: OccupancyGrid, free: np.ndarray, path: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """The path's cells kept by line of sight: from each kept cell, the farthest later
    path cell seen through ``free``."""
    out = [path[0]]
    i = 0
    while i < len(path) - 1:
        j = len(path) - 1
        while j > i + 1 and not grid.sees(free, path[i], path[j]):
            j -= 1
        out.append(path[j])
        i = j
    return out


def _length(points: list[XY]) -> float:
    return float(sum(math.dist(a, b) for a, b in zip(points[:-1], points[1:], strict=True)))


def doorway_widths(world: WorldConfig) -> list[float]:
    """[m] The gaps between consecutive collinear wall pieces (the wall ends extended by
    half their thickness, as the simulator builds them) and the doors' widths."""
    lines: dict[tuple, list[tuple[float, float, float]]] = {}
    for w in world.walls:
        (ax, ay), (bx, by) = w.from_, w.to
        L = math.hypot(bx - ax, by - ay)
        ux, uy = (bx - ax) / L, (by - ay) / L
        if ux < -1e-9 or (abs(ux) <= 1e-9 and uy < 0):
            ux, uy = -ux, -uy
        off = round(-uy * ax + ux * ay, 6)
        key = (round(ux, 6), round(uy, 6), off)
        s0, s1 = sorted((ux * ax + uy * ay, ux * bx + uy * by))
        lines.setdefault(key, []).append((s0 - w.thickness_m / 2, s1 + w.thickness_m / 2, w.thickness_m))
    out = []
    for pieces in lines.values():
        pieces.sort()
        reach = pieces[0][1]
        for s0, s1, _t in pieces[1:]:
            if s0 > reach + 1e-9:
                out.append(s0 - reach)
            reach = max(reach, s1)
    out += [math.dist(d.from_, d.to) for d in world.doors if world.is_enabled(d)]
    return out


def world_metrics(world: WorldConfig, robot, closed: Collection[str] = (), res: float = RESOLUTION_M) -> dict:
    """The difficulty metrics of ``world`` for ``robot`` with the doors in ``closed``
    closed (see the module docstring); lengths in m. ``optimal_path_m`` is None (and the
    path metrics NaN) when the body has no grid path."""
    from hybridnav.control.avoidance import quiet_clearance_m
    from hybridnav.core.errors import PlanningError
    from hybridnav.planning import plan

    grid = OccupancyGrid.of(world, closed, res)
    body = float(robot.body_radius_m)
    start, goal = world.start.xy, world.goal
    path = grid.shortest_path(start, goal, body)
    widths = doorway_widths(world)
    changing = [d for d in world.doors if world.is_enabled(d)
                and (d.toggle_at_s is not None or d.toggle_after_checkpoint is not None)]
    m: dict = {
        "narrowest_doorway_m": min(widths) if widths else None,
        "doorways": len(widths),
        "unknown_obstacles": sum(1 for b in [*world.boxes, *world.cylinders]
                                 if world.is_enabled(b) and not b.known_to_planner),
        "movers": sum(1 for x in world.moving_obstacles if world.is_enabled(x)),
        "closing_doors": len(changing),
        "straight_m": math.dist(start, goal),
    }
    nan = float("nan")
    if path is None:
        m.update({"dco_m": nan, "visibility_m": nan, "dispersion": nan, "characteristic_dimension_m": nan,
                  "narrowest_on_path_m": nan, "tortuosity": nan, "optimal_path_m": None,
                  "optimal_time_s": None, "planner_path_m": None})
        return _rounded(m)
    cells = np.array(path)
    dist = grid.distance()
    rays8 = grid.ray_lengths(cells, DIRS8)
    step8 = np.array([math.hypot(*d) for d in DIRS8])
    vis = (rays8 * step8).mean(axis=1) * res
    radius_cells = int(round(DISPERSION_RADIUS * quiet_clearance_m(robot) / res))
    rays16 = grid.ray_lengths(cells, DIRS16, radius_cells)
    step16 = np.array([math.hypot(*d) for d in DIRS16])
    walled = rays16 * step16 < radius_cells  # the ray met an obstacle within the radius
    disp = (walled != np.roll(walled, 1, axis=1)).sum(axis=1)
    # 4 axes: x, diagonal, y, antidiagonal = directions j and j + 4 of DIRS8
    cd = np.min([(rays8[:, j] + rays8[:, j + 4] + 1) * step8[j] for j in range(4)], axis=0) * res
    free = grid.free_for(body)
    pulled = [grid.xy(c) for c in string_pull(grid, free, path)]
    pulled[0], pulled[-1] = tuple(start), tuple(goal)
    optimal = _length(pulled)
    try:
        p = plan(world, start, goal, closed, body, include_unknown=True, prune=True,
                 open_doors={d.name for d in world.doors if not d.open} - set(closed))
        planner_path = _length([tuple(start), *p.checkpoints])
    except PlanningError:
        planner_path = None
    m.update({
        "dco_m": float(dist[cells[:, 0], cells[:, 1]].mean()),
        "visibility_m": float(vis.mean()),
        "dispersion": float(disp.mean()),
        "characteristic_dimension_m": float(cd.mean()),
        "narrowest_on_path_m": float(cd.min()),
        "tortuosity": optimal / m["straight_m"] if m["straight_m"] > 0 else nan,
        "optimal_path_m": optimal,
        "optimal_time_s": optimal / robot.v_max_m_s,
        "planner_path_m": planner_path,
    })
    return _rounded(m)


def _rounded(m: dict) -> dict:
    return {k: (round(v, 6) if isinstance(v, float) and math.isfinite(v) else v) for k, v in m.items()}


def rank(rows: list[dict]) -> list[dict]:
    """The rows (one per world) with ``difficulty`` (the mean oriented percentile rank of
    :data:`DIFFICULTY_PARTS` over the rows, in [0, 1]; a metric a world lacks, or one all
    but one world lack, counts 0.5) and ``difficulty_rank`` (1 = the easiest), ordered by
    difficulty (ties: by world name)."""
    from scipy.stats import rankdata

    n = len(rows)
    if n == 0:
        return []
    parts = []
    for key, sign in DIFFICULTY_PARTS:
        v = np.array([np.nan if r.get(key) is None else float(r[key]) for r in rows])
        ok = np.isfinite(v)
        part = np.full(n, 0.5)  # a metric a world lacks (no doorway, no path) counts as the middle
        if ok.sum() > 1:
            part[ok] = (rankdata(sign * v[ok], method="average") - 1) / (ok.sum() - 1)
        parts.append(part)
    score = np.mean(parts, axis=0)
    out = [{**r, "difficulty": round(float(s), 6)} for r, s in zip(rows, score, strict=True)]
    out.sort(key=lambda r: (r["difficulty"], str(r.get("world"))))
    for k, r in enumerate(out, 1):
        r["difficulty_rank"] = k
    return out


def write_suite_csv(rows: list[dict], path: str | Path) -> None:
    """``suite.csv``: one row per world (nested values as text), atomically."""
    path = Path(path)
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with tmp.open("w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=keys, lineterminator="\n")
        wr.writeheader()
        for r in rows:
            wr.writerow({k: (str(v) if isinstance(v, (dict, list)) else v) for k, v in r.items()})
    os.replace(tmp, path)
