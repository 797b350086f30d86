"""``hybridnav plot DIR``: a picture of any run, drawn to ``DIR/plot.{png,pdf,json}``.

- A scenario run (``DIR/summary.json`` and ``DIR/trajectory.parquet``, from ``hybridnav
  scenario``, any world file, any variant): the world as it was run (its summary's
  ``run_setup``), doors as they ended with a note where one changed, obstacles, the
  moving obstacles' paths, the checkpoints, the robot's footprint every target-reaching
  period and, for a failed run, why it failed (red: each contact where the body was
  touched, a checkpoint given up and how far short, the circling at the goal, a stop
  short of it; the outcome line under the title; ``failure`` and ``failure_causes`` in
  plot.json), by :func:`hybridnav.figures.scenario_plot.draw_run`, the drawing of Figs. 7-9.
- An evaluation (one ``*.parquet`` of ``hybridnav evaluate`` in DIR, or the one named with
  ``--eval``): the test targets in order (numbered), the robot's path (from the MCAP log
  beside it, else straight lines between where each target ended) and where the robot
  was when each target ended (a dot if it stopped, a cross at the step cap).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.lines import Line2D

from hybridnav.core.errors import DataError
from hybridnav.figures.common import draw_world, figure, save_named

STEM = "plot"
EVAL_COLUMNS = ("x", "y", "stopped", "final_error_m")


def kind(d: Path, eval_name: str | None = None) -> tuple[str, Path | None]:
    """("scenario", None) or ("evaluation", its parquet); DataError naming what is missing."""
    if not d.is_dir():
        raise DataError(f"{d}: not a directory (expected a scenario run or an evaluation directory)")
    if eval_name is not None:
        p = d / eval_name
        if not p.is_file():
            raise DataError(f"{p}: evaluation not found")
        return "evaluation", p
    if (d / "summary.json").is_file() and (d / "trajectory.parquet").is_file():
        return "scenario", None
    tables = sorted(d.glob("*.parquet"))
    tables = [p for p in tables if p.name != "trajectory.parquet"]
    if len(tables) == 1:
        return "evaluation", tables[0]
    if len(tables) > 1:
        raise DataError(f"{d}: {len(tables)} evaluations ({', '.join(p.name for p in tables[:4])}"
                        f"{', ...' if len(tables) > 4 else ''}): name one with --eval")
    raise DataError(f"{d}: neither a scenario run (summary.json, trajectory.parquet) nor an "
                    f"evaluation (*.parquet of hybridnav evaluate)")


def plot_scenario(d: Path, cfg) -> dict:
    import pandas as pd

    from hybridnav.figures import scenario_plot as sp
    from hybridnav.figures.scenario_plot import _read_json

    summary = _read_json(d / "summary.json", "run summary")
    try:
        traj = pd.read_parquet(d / "trajectory.parquet")
    except Exception as e:  # noqa: BLE001
        raise DataError(f"{d / 'trajectory.parquet'}: not a readable parquet table ({type(e).__name__})") from None
    missing = [c for c in ("t_s", "x", "y") if c not in traj.columns]
    if missing:
        raise DataError(f"{d / 'trajectory.parquet'}: missing column(s) {', '.join(missing)}")
    ev = d / "events.json"
    events = _read_json(ev, "events") if ev.is_file() else []
    setup = summary.get("run_setup") or {}

    def from_config():
        enable = summary.get("enabled") or sp.DEFAULT_ENABLE.get(summary.get("scenario"), [])
        return cfg.load_scenario_world().with_enabled(list(enable))

    world = sp.run_world(summary, from_config, str(d / "summary.json"))
    radius = float(setup.get("robot_body_radius_m") or cfg.load_robot().body_radius_m)
    period = float(setup.get("target_reaching_period_s") or cfg.architecture.target_reaching_period_s)
    run = {"trajectory": traj.sort_values("t_s").reset_index(drop=True), "summary": summary, "events": events}
    xmin, ymin, xmax, ymax = world.bounds
    width = 6.0
    height = max(2.2, min(8.0, width * (ymax - ymin) / max(1e-9, xmax - xmin))) + 0.8
    fig, ax = figure(figsize=(width, height))
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.8 / height + 0.06, top=0.93)
    label = (summary.get("model") or {}).get("method", "robot")
    drawn, handles = sp.draw_run(ax, world, run, radius, period, str(label))
    ok = "success" if summary.get("success") else f"failed ({drawn.get('failure') or 'see summary'})"
    title = (f"{summary.get('scenario', d.name)} ({world.name}), seed {summary.get('seed')}: {ok}, "
             f"{summary.get('contacts', 0)} contacts")
    if drawn.get("failure"):
        title += "\n" + drawn["outcome"]
        fig.subplots_adjust(top=0.93 - 0.25 / height)
    ax.set_title(title, fontsize=7, color="black")
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.6 / height), ncol=3, frameon=False,
              fontsize=6, handlelength=1.6, columnspacing=1.2)
    return save_named(fig, d, STEM, {"kind": "scenario", "dir": str(d), "world_name": world.name,
                                     "scenario": summary.get("scenario"), **drawn})


def plot_evaluation(d: Path, table: Path, cfg) -> dict:
    import pandas as pd

    try:
        df = pd.read_parquet(table)
    except Exception as e:  # noqa: BLE001
        raise DataError(f"{table}: not a readable parquet table ({type(e).__name__})") from None
    missing = [c for c in EVAL_COLUMNS if c not in df.columns]
    if missing:
        raise DataError(f"{table}: not an evaluation of hybridnav evaluate (missing {', '.join(missing)})")
    world = cfg.load_train_world()
    start = world.start.xy
    tx, ty = df["x"].to_numpy(float), df["y"].to_numpy(float)
    fx = df["final_x_m"].to_numpy(float) if "final_x_m" in df.columns else np.full(len(df), np.nan)
    fy = df["final_y_m"].to_numpy(float) if "final_y_m" in df.columns else np.full(len(df), np.nan)
    stopped = df["stopped"].to_numpy(bool)
    path_src, px, py = "none", np.zeros(0), np.zeros(0)
    mcap = table.with_suffix(".mcap")
    if mcap.is_file():
        try:
            from hybridnav.experiments.logging import read_poses

            pose = read_poses(mcap)
            px, py, path_src = pose["x"].to_numpy(float), pose["y"].to_numpy(float), str(mcap.name)
        except Exception:  # noqa: BLE001 - an unreadable log: fall back to the table
            path_src = "none"
    if path_src == "none" and np.isfinite(fx).all():
        px, py, path_src = np.r_[start[0], fx], np.r_[start[1], fy], "target ends (no log)"
    fig, ax = figure(figsize=(5.0, 5.4))
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.16, top=0.93)
    draw_world(ax, world)
    xmin, ymin, xmax, ymax = cfg.test.region
    pad = 0.06
    ax.set_xlim(min(xmin, np.nanmin(np.r_[fx, px, start[0]])) - pad, max(xmax, np.nanmax(np.r_[fx, px, start[0]])) + pad)
    ax.set_ylim(min(ymin, np.nanmin(np.r_[fy, py, start[1]])) - pad, max(ymax, np.nanmax(np.r_[fy, py, start[1]])) + pad)
    ax.set_aspect("equal")
    if px.size:
        ax.plot(px, py, color="0.55", linewidth=0.5, zorder=3)
    ax.plot(tx, ty, linestyle="none", marker="o", markersize=5, markerfacecolor="none", markeredgecolor="black",
            zorder=4)
    for i, (a, b) in enumerate(zip(tx, ty, strict=True)):
        ax.text(a, b + 0.018, str(i), fontsize=4.5, ha="center", va="bottom", zorder=5)
    ax.plot(fx[stopped], fy[stopped], linestyle="none", marker=".", markersize=3, color="#1f77b4", zorder=6)
    ax.plot(fx[~stopped], fy[~stopped], linestyle="none", marker="x", markersize=5, color="#d62728", zorder=6)
    ax.plot(*start, marker="s", markersize=4, color="black", zorder=6)
    e = float(np.mean(df["final_error_m"])) if len(df) else float("nan")
    method = str(df["method"].iloc[0]) if "method" in df.columns and len(df) else "?"
    seed = int(df["seed"].iloc[0]) if "seed" in df.columns and len(df) else -1
    ax.set_title(f"{table.name}: {method}, seed {seed}: {len(df)} targets, {int(stopped.sum())} stopped, "
                 f"E = {e * 1000:.2f} mm", fontsize=7)
    handles = [Line2D([], [], linestyle="none", marker="o", markerfacecolor="none", markeredgecolor="black",
                      label="targets (in order)"),
               Line2D([], [], color="0.55", linewidth=0.5, label=f"path ({path_src})"),
               Line2D([], [], linestyle="none", marker=".", color="#1f77b4", label="where it stopped"),
               Line2D([], [], linestyle="none", marker="x", color="#d62728", label="step cap (not stopped)"),
               Line2D([], [], linestyle="none", marker="s", markersize=4, color="black", label="start")]
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.07), ncol=3, frameon=False, fontsize=6)
    numbers = {"kind": "evaluation", "table": str(table), "method": method, "seed": seed,
               "targets": {"x": tx, "y": ty}, "ends": {"x": fx, "y": fy, "stopped": stopped,
                                                      "error_m": df["final_error_m"].to_numpy(float)},
               "E_m": e, "path_source": path_src, "path": {"x": px, "y": py}, "start": list(start)}
    return save_named(fig, d, STEM, numbers)


def plot(d: str | Path, cfg, eval_name: str | None = None) -> dict:
    """Draw the run in ``d`` to ``d/plot.{png,pdf,json}``; returns the numbers."""
    d = Path(d)
    k, table = kind(d, eval_name)
    return plot_scenario(d, cfg) if k == "scenario" else plot_evaluation(d, table, cfg)
