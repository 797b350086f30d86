"""Shared figure machinery: style, deterministic saving, the numbers file, world drawing.

Every figure script writes ``figN.png``, ``figN.pdf`` and ``figN.json`` (the numbers it
plots) through :func:`savefig`. No timestamps or version strings go into the files, so a
rerun on the same inputs gives the same bytes (showyourwork!, STYLE.md).
"""

from __future__ import annotations

import argparse
import json
import math
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # headless; set before pyplot is imported anywhere

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import patches  # noqa: E402

from hybridnav.core.errors import DataError  # noqa: E402

DPI = 150
SIG_DIGITS = 9
PNG_METADATA = {"Software": None}
PDF_METADATA = {"CreationDate": None, "ModDate": None, "Producer": None, "Creator": None}

#: one colour / line style per method, the same in every figure
METHOD_STYLE = {
    "indirect": {"color": "#1f77b4", "linestyle": "-", "marker": "o"},
    "direct": {"color": "#d62728", "linestyle": "--", "marker": "s"},
    # the baselines (hybridnav/experiments/baselines.py)
    "proportional": {"color": "#2ca02c", "linestyle": "-.", "marker": "^"},
    "oracle": {"color": "0.15", "linestyle": ":", "marker": "D"},
    "oracle_2step": {"color": "0.5", "linestyle": ":", "marker": "d"},
    "dwa": {"color": "#9467bd", "linestyle": (0, (5, 1)), "marker": "v"},
}
ROBOT_GRAY = "0.55"
OBSTACLE_BLACK = "black"

STYLE = {
    "font.size": 8,
    "axes.titlesize": 8,
    "axes.labelsize": 8,
    "legend.fontsize": 7,
    "xtick.labelsize": 7,
    "ytick.labelsize": 7,
    "lines.linewidth": 1.0,
    "axes.linewidth": 0.6,
    "savefig.dpi": DPI,
    "pdf.fonttype": 42,
    "svg.hashsalt": "hybridnav",
    "path.simplify": False,
}


def figure(*args, **kwargs):
    """``plt.subplots`` under the shared style (applied to rcParams, since text made
    after the figure reads them at creation)."""
    matplotlib.rcParams.update(STYLE)
    return plt.subplots(*args, **kwargs)


# --------------------------------------------------------------------------- numbers


def round_sig(x: float, digits: int = SIG_DIGITS) -> float | None:
    """``x`` rounded to ``digits`` significant digits; NaN/inf -> None (valid JSON)."""
    x = float(x)
    if not math.isfinite(x):
        return None
    if x == 0.0:
        return 0.0
    return float(f"{x:.{digits}g}")


def clean(obj: Any) -> Any:
    """JSON-ready copy of ``obj``: numpy to Python, floats rounded, tuples to lists."""
    if isinstance(obj, dict):
        return {str(k): clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return clean(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return round_sig(obj)
    if obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"cannot write {type(obj).__name__} to a figure's numbers file")


def dumps(numbers: dict) -> str:
    return json.dumps(clean(numbers), sort_keys=True, indent=1, allow_nan=False) + "\n"


# --------------------------------------------------------------------------- saving


def _atomic(path: Path, write) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def savefig(fig, out_dir: str | Path, n: int, numbers: dict) -> dict:
    """Write ``figN.png`` (dpi 150), ``figN.pdf`` and ``figN.json`` to ``out_dir``.

    Each file is written to a temporary name and renamed, so a crash never leaves a
    half-written figure. Returns the cleaned numbers (what ``figN.json`` holds).
    """
    return save_named(fig, out_dir, f"fig{n}", {"figure": n, **numbers})


def save_named(fig, out_dir: str | Path, stem: str, numbers: dict) -> dict:
    """``savefig`` for any file name: ``<stem>.png``, ``.pdf`` and ``.json`` in ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    data = clean(numbers)
    text = dumps(data)
    _atomic(out / f"{stem}.png", lambda p: fig.savefig(p, format="png", dpi=DPI, metadata=PNG_METADATA))
    _atomic(out / f"{stem}.pdf", lambda p: fig.savefig(p, format="pdf", metadata=PDF_METADATA))
    _atomic(out / f"{stem}.json", lambda p: p.write_text(text, encoding="utf-8"))
    plt.close(fig)
    return data


# --------------------------------------------------------------------------- inputs


def need(path: str | Path, what: str) -> Path:
    """``path`` if it is a file, else DataError naming it."""
    p = Path(path)
    if not p.is_file():
        raise DataError(f"{p}: {what} not found")
    return p


def read_csv(path: str | Path, what: str, columns: Sequence[str]):
    """A CSV as a DataFrame; DataError if missing or lacking one of ``columns``."""
    import pandas as pd

    p = need(path, what)
    try:
        df = pd.read_csv(p)
    except Exception as e:
        raise DataError(f"{p}: not a readable CSV ({type(e).__name__})") from None
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise DataError(f"{p}: missing column(s) {', '.join(missing)} (has {', '.join(map(str, df.columns))})")
    return df


def method_order(methods: Iterable[str]) -> list[str]:
    """Methods in the paper's order (direct first, as in its legends), unknown ones after."""
    ms = list(dict.fromkeys(methods))
    known = [m for m in ("direct", "indirect") if m in ms]
    return known + sorted(m for m in ms if m not in known)


def style_of(method: str) -> dict:
    return METHOD_STYLE.get(method, {"color": "0.3", "linestyle": ":", "marker": "^"})


# --------------------------------------------------------------------------- world drawing


def wall_polygon(a, b, thickness: float) -> np.ndarray:
    """Corners (4, 2) of a wall of ``thickness`` along a->b, extended by half the
    thickness at both ends (as the simulator builds it, so corners close)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    t = (b - a) / np.linalg.norm(b - a)
    nrm = np.array([-t[1], t[0]]) * 0.5 * thickness
    a2, b2 = a - t * 0.5 * thickness, b + t * 0.5 * thickness
    return np.array([a2 + nrm, b2 + nrm, b2 - nrm, a2 - nrm])


def box_polygon(center, size, yaw_deg: float = 0.0) -> np.ndarray:
    """Corners (4, 2) of a box of full ``size`` (sx, sy) [m] at ``center``, rotated."""
    hx, hy = 0.5 * size[0], 0.5 * size[1]
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    return local @ np.array([[c, s], [-s, c]]) + np.asarray(center, float)


def mover_xy(m, t: float) -> tuple[float, float]:
    """Centre [m] of moving obstacle ``m`` at time ``t`` [s] (the closed form of
    :func:`hybridnav.sim.world.mover_state`: a circle at constant speed)."""
    sign = 1.0 if m.direction == "ccw" else -1.0
    phi = math.radians(m.phase_deg) + sign * m.speed_m_s / m.radius_m * t
    return m.center[0] + m.radius_m * math.cos(phi), m.center[1] + m.radius_m * math.sin(phi)


def mover_columns(traj, name: str) -> tuple[str, str] | None:
    """The trajectory's columns of moving obstacle ``name``'s centre: ``<name>_x``/``_y``
    (or the older ``mover_x``/``mover_y``), None without them."""
    if traj is None:
        return None
    for cx, cy in ((f"{name}_x", f"{name}_y"), ("mover_x", "mover_y")):
        if cx in traj.columns and cy in traj.columns:
            return cx, cy
    return None


def mover_xy_at(m, t: float, traj=None) -> tuple[float, float]:
    """Centre [m] of moving obstacle ``m`` at time ``t`` [s]: :func:`mover_xy` for a mover
    that never yields; for a yielding one (``yield_m`` > 0), whose place depends on how
    long it waited, interpolated in the run's trajectory (:func:`mover_columns`, sampled
    every avoidance tick), and the closed form only without them."""
    cols = mover_columns(traj, m.name) if m.yield_m > 0 else None
    if cols is None:
        return mover_xy(m, t)
    from hybridnav.analysis.contacts import position_at

    return position_at(traj, t, cols)


def draw_world(ax, world, *, closed_doors: Iterable[str] = (), show_movers_path: bool = True) -> dict:
    """Draw walls, enabled boxes and cylinders, closed doors and the moving obstacles'
    circular paths of ``world`` to scale on ``ax``. Returns the geometry drawn [m]."""
    closed = set(closed_doors)
    geo: dict[str, Any] = {"walls": [], "boxes": [], "cylinders": [], "doors": [], "mover_paths": []}
    for w in world.walls:
        poly = wall_polygon(w.from_, w.to, w.thickness_m)
        ax.add_patch(patches.Polygon(poly, closed=True, facecolor="0.25", edgecolor="none", zorder=2))
        geo["walls"].append({"name": w.name, "from": list(w.from_), "to": list(w.to), "thickness_m": w.thickness_m})
    for b in world.boxes:
        if not world.is_enabled(b):
            continue
        poly = box_polygon(b.center, b.size, b.yaw_deg)
        ax.add_patch(patches.Polygon(poly, closed=True, facecolor=OBSTACLE_BLACK, edgecolor="none", zorder=3))
        geo["boxes"].append({"name": b.name, "center": list(b.center), "size": list(b.size), "yaw_deg": b.yaw_deg})
    for c in world.cylinders:
        if not world.is_enabled(c):
            continue
        ax.add_patch(patches.Circle(c.center, c.radius_m, facecolor=OBSTACLE_BLACK, edgecolor="none", zorder=3))
        geo["cylinders"].append({"name": c.name, "center": list(c.center), "radius_m": c.radius_m})
    for d in world.doors:
        if not world.is_enabled(d):
            continue
        is_closed = (not d.open) ^ (d.name in closed)
        if is_closed:
            poly = wall_polygon(d.from_, d.to, d.thickness_m)
            ax.add_patch(patches.Polygon(poly, closed=True, facecolor=OBSTACLE_BLACK, edgecolor="none",
                                         hatch=None, zorder=3))
        geo["doors"].append({"name": d.name, "from": list(d.from_), "to": list(d.to),
                             "thickness_m": d.thickness_m, "closed": is_closed})
    if show_movers_path:
        for m in world.moving_obstacles:
            if not world.is_enabled(m):
                continue
            ax.add_patch(patches.Circle(m.center, m.radius_m, fill=False, edgecolor="black",
                                        linestyle=(0, (3, 2)), linewidth=0.6, zorder=2))
            geo["mover_paths"].append({"name": m.name, "center": list(m.center), "radius_m": m.radius_m,
                                       "direction": m.direction, "body_radius_m": m.body_radius_m})
    xmin, ymin, xmax, ymax = world.bounds
    ax.set_xlim(xmin - 0.02, xmax + 0.02)
    ax.set_ylim(ymin - 0.02, ymax + 0.02)
    ax.set_aspect("equal")
    return geo


def sample_times(t_s: np.ndarray, period_s: float) -> np.ndarray:
    """Row indices of ``t_s`` nearest to 0, period, 2 period, ... up to its end."""
    t = np.asarray(t_s, float)
    if t.size == 0:
        return np.zeros(0, dtype=int)
    targets = np.arange(t[0], t[-1] + 1e-9, period_s)
    idx = np.searchsorted(t, targets - 1e-9)
    idx = np.clip(idx, 0, t.size - 1)
    return np.unique(idx)


def draw_body(ax, x: float, y: float, theta: float | None, radius_m: float, *, color=ROBOT_GRAY,
              lw: float = 0.5, zorder: int = 4, fill: bool = False) -> None:
    """A robot outline: a circle of ``radius_m`` and a tick from the centre along ``theta``."""
    ax.add_patch(patches.Circle((x, y), radius_m, fill=fill, facecolor=color if fill else "none",
                                edgecolor=color, linewidth=lw, zorder=zorder))
    if theta is not None and math.isfinite(theta):
        ax.plot([x, x + radius_m * math.cos(theta)], [y, y + radius_m * math.sin(theta)],
                color=color, linewidth=lw, zorder=zorder, solid_capstyle="butt")


def draw_bodies(ax, x, y, theta, idx, radius_m: float, **kw) -> None:
    for i in idx:
        draw_body(ax, float(x[i]), float(y[i]), float(theta[i]) if theta is not None else None, radius_m, **kw)


# --------------------------------------------------------------------------- CLI helpers


def parser(n: int, doc: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=f"python -m hybridnav.figures.fig{n}", description=doc)
    p.add_argument("--out", default="results/figures", help="output directory (default results/figures)")
    return p


def run_main(fn, argv=None) -> int:
    """Run a figure script's body; a UserError prints one line and exits with its code."""
    import sys

    from hybridnav.core.errors import UserError

    try:
        fn(argv)
    except UserError as e:
        print(f"hybridnav: error: {e}", file=sys.stderr)
        return e.exit_code
    return 0


def aggregate_main(n: int, doc: str, make, argv=None) -> int:
    """main() of a figure drawn from the aggregate tables alone (``--aggregate DIR``)."""

    def body(argv):
        p = parser(n, doc)
        p.add_argument("--aggregate", default="results/aggregate")
        a = p.parse_args(argv)
        make(a.aggregate, a.out)

    return run_main(body, argv)
