"""Figs. 7-9: one scenario run of §3.2 drawn to scale (shared by fig7, fig8 and fig9).

Reads ``<scenarios>/<method>/<scenario>/``: ``trajectory.parquet`` (t_s, x, y, theta and
``<mover>_x``/``<mover>_y`` per moving obstacle), ``summary.json`` (``first_plan``,
``checkpoints``, ``replaced_checkpoints``, ``enabled``) and, if present, ``events.json``
(``door`` and ``replan`` events). Draws the rooms, the obstacles (a moving obstacle's
circular path and its body at a few times), the checkpoints (black dots; a new
checkpoint as a triangle and a replaced one hollow), the robot's path and its body
outline (gray) every target-reaching period.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import patches
from matplotlib.lines import Line2D

from hybridnav.core.errors import DataError
from hybridnav.figures.common import (
    ROBOT_GRAY,
    draw_bodies,
    draw_body,
    draw_world,
    figure,
    mover_columns,
    mover_xy,
    mover_xy_at,
    need,
    sample_times,
    savefig,
    style_of,
)

SCENARIO_OF_FIGURE = {7: "static_obstacle", 8: "moving_obstacle", 9: "changed_environment"}
#: elements each scenario enables, when summary.json does not say (experiments/scenarios.py)
DEFAULT_ENABLE = {"static_obstacle": ["static_box"], "moving_obstacle": ["circler"],
                  "changed_environment": ["lower_door"]}
N_MOVER_BODIES = 6  # moving-obstacle bodies drawn at evenly spaced times
SAME_POINT_M = 1e-6  # checkpoints closer than this are the same checkpoint
TICKS_X = (-0.5, -0.25, 0.0, 0.25, 0.5)  # [m] the paper's axes
TICKS_Y = (-0.25, 0.0, 0.25)


def run_dir(scenarios: str | Path, method: str, scenario: str) -> Path:
    return Path(scenarios) / method / scenario


def inputs(scenarios: str | Path, method: str, scenario: str) -> list[Path]:
    d = run_dir(scenarios, method, scenario)
    return [d / "trajectory.parquet", d / "summary.json"]


def _xy(p: Any) -> tuple[float, float]:
    """A checkpoint as (x, y): from [x, y], {"x", "y"} or {"xy": [x, y]}."""
    if isinstance(p, dict):
        if "xy" in p:
            p = p["xy"]
        elif "x" in p and "y" in p:
            return float(p["x"]), float(p["y"])
        else:
            raise DataError(f"checkpoint {p!r}: needs x, y or xy")
    return float(p[0]), float(p[1])


def _contains(pts: list[tuple[float, float]], p: tuple[float, float]) -> bool:
    return any(math.dist(p, q) <= SAME_POINT_M for q in pts)


def _read_json(path: Path, what: str):
    try:
        return json.loads(need(path, what).read_text())
    except json.JSONDecodeError as e:
        raise DataError(f"{path}: not valid JSON ({e.msg} at line {e.lineno})") from None


def load_run(scenarios: str | Path, method: str, scenario: str) -> dict:
    """The run's trajectory (DataFrame), summary and events; DataError naming a missing file."""
    import pandas as pd

    traj_path, summary_path = inputs(scenarios, method, scenario)
    need(traj_path, f"{scenario} trajectory ({method})")
    summary = _read_json(summary_path, f"{scenario} summary ({method})")
    try:
        traj = pd.read_parquet(traj_path)
    except Exception as e:
        raise DataError(f"{traj_path}: not a readable parquet table ({type(e).__name__})") from None
    missing = [c for c in ("t_s", "x", "y") if c not in traj.columns]
    if missing:
        raise DataError(f"{traj_path}: missing column(s) {', '.join(missing)}")
    ev_path = summary_path.with_name("events.json")
    events = _read_json(ev_path, "events") if ev_path.is_file() else []
    return {"trajectory": traj.sort_values("t_s").reset_index(drop=True), "summary": summary,
            "events": events}


def checkpoint_sets(summary: dict, events: list[dict], world) -> dict:
    """First plan, executed, replaced and new checkpoints [m] of a run."""
    executed = [_xy(p) for p in summary.get("checkpoints", [])]
    replaced = [_xy(p) for p in summary.get("replaced_checkpoints", [])]
    if summary.get("first_plan"):
        first = [_xy(p) for p in summary["first_plan"]]
    else:  # older summaries: what the planner plans in the initial world
        from hybridnav.planning import plan

        try:
            first = [tuple(map(float, p)) for p in plan(world, world.start.xy, world.goal).checkpoints]
        except Exception:
            first = [p for p in executed]
    replanned = [_xy(p) for e in events if e.get("kind") == "replan" for p in e.get("checkpoints", [])]
    new: list[tuple[float, float]] = []
    for p in executed + replanned:
        if not _contains(first, p) and not _contains(replaced, p) and not _contains(new, p):
            new.append(p)
    kept = [p for p in dict.fromkeys(first + executed)
            if not _contains(replaced, p) and not _contains(new, p)]
    return {"first_plan": first, "executed": executed, "replaced": replaced, "new": new, "kept": kept,
            "reached": summary.get("checkpoints_reached", [])}


def door_states(world, events: list[dict], t_end: float) -> dict[str, dict]:
    """Each enabled door's state at the end of the run and when it changed [s]."""
    out = {}
    for d in world.doors:
        if not world.is_enabled(d):
            continue
        is_open, changes = d.open, []
        for e in events:
            if e.get("kind") == "door" and e.get("door") == d.name:
                is_open = bool(e.get("open", not is_open))
                changes.append({"t_s": float(e["t_s"]), "open": is_open})
        out[d.name] = {"open_at_end": is_open, "changes": changes,
                       "toggle_after_checkpoint": d.toggle_after_checkpoint, "toggle_at_s": d.toggle_at_s,
                       "t_end_s": t_end}
    return out


def _mover_track(traj, m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, x, y) of moving obstacle ``m``: from the trajectory's ``<name>_x``/``_y``
    (or ``mover_x``/``mover_y``) columns, else from its circle."""
    t = traj["t_s"].to_numpy(float)
    cols = mover_columns(traj, m.name)
    if cols is not None:
        return t, traj[cols[0]].to_numpy(float), traj[cols[1]].to_numpy(float)
    xy = np.array([mover_xy(m, float(ti)) for ti in t]).reshape(-1, 2)
    return t, xy[:, 0], xy[:, 1]


def contact_points(traj, summary: dict) -> list[dict]:
    """Where the robot was at each contact of the run (its position interpolated in the
    trajectory at the contact's time), with the body touched
    (:func:`hybridnav.experiments.scenarios.contact_positions`); none without a trajectory."""
    from hybridnav.experiments.scenarios import contact_positions

    return contact_positions(summary, traj) if len(traj) else []


FAIL_RED = "#d62728"
NO_FAULT = "#ff7f0e"  # a contact counted but not at fault (an obstacle closed on the robot)


def _surface_point(world, body: str | None, t: float, xy: tuple[float, float], traj=None):
    """The point of the touched body's surface nearest the robot centre ``xy`` at time t
    (walls together as ``walls``; a box, cylinder or door by name; a moving obstacle at
    its place at t), or None for a body the world does not name."""
    from shapely.geometry import Point
    from shapely.ops import nearest_points, unary_union

    from hybridnav.planning.cells import obstacles

    p = Point(xy)
    if body is None:
        return None
    for m in world.moving_obstacles:
        if m.name == body:
            shape = Point(mover_xy_at(m, t, traj)).buffer(m.body_radius_m, 32)
            break
    else:
        doors = [d.name for d in world.doors]
        obs = obstacles(world, closed_doors=doors, include_unknown=True)
        walls = {w.name for w in world.walls}
        polys = [poly for name, poly in obs if (name in walls if body == "walls" else name == body)]
        if not polys:
            return None
        shape = unary_union(polys)
    q = nearest_points(shape, p)[0]
    return float(q.x), float(q.y)


def failure_marks(world, traj, summary: dict, events: list[dict]) -> dict:
    """``{"failure", "failure_causes", "outcome"}`` of a run: its summary's (or, for a run
    written before those fields existed, :func:`hybridnav.experiments.scenarios.failure_analysis`
    of its data), each contact with ``surface``, the point of the touched body it touched."""
    from hybridnav.experiments.scenarios import failure_analysis, outcome_line

    if "failure_causes" in summary:
        fa = {"failure": summary.get("failure"), "failure_causes": list(summary["failure_causes"])}
    else:
        fa = failure_analysis(summary, events, traj)
    causes = []
    for c in fa["failure_causes"]:
        c = dict(c)
        if c["kind"] == "contact" and c.get("x") is not None:
            c["surface"] = _surface_point(world, c.get("body"), float(c["t_s"]), (c["x"], c["y"]), traj)
        causes.append(c)
    return {"failure": fa["failure"], "failure_causes": causes,
            "outcome": outcome_line({**summary, **fa, "success": summary.get("success")})}


def draw_failure(ax, marks: dict, traj, robot_radius_m: float) -> list:
    """Mark why a run failed (red): each contact where the body was touched (a cross on its
    surface, the robot's outline there), a checkpoint given up (a square, a dotted line from
    where the robot stopped, how far short), the circling at the goal (the band of
    distances, the last part of the path), a stop short of the goal or where the robot
    stood stuck. Returns the legend handles."""
    handles: list = []
    causes = marks.get("failure_causes") or []
    if not causes:
        return handles
    t = traj["t_s"].to_numpy(float)
    x, y = traj["x"].to_numpy(float), traj["y"].to_numpy(float)
    kinds = set()
    for c in causes:
        k = c["kind"]
        if k == "contact" and c.get("x") is not None:
            draw_body(ax, c["x"], c["y"], None, robot_radius_m, color=FAIL_RED, lw=0.6, zorder=9)
            sx, sy = c.get("surface") or (c["x"], c["y"])
            ax.plot([sx], [sy], marker="x", markersize=6, markeredgewidth=1.2, color=FAIL_RED, zorder=10)
        elif k == "gave_up_checkpoint" and c.get("checkpoint") and c["checkpoint"][0] is not None:
            cx, cy = map(float, c["checkpoint"])
            ax.plot([cx], [cy], marker="s", markersize=7, markerfacecolor="none", markeredgecolor=FAIL_RED,
                    markeredgewidth=1.0, linestyle="none", zorder=10)
            if c.get("robot_x") is not None:
                ax.plot([c["robot_x"], cx], [c["robot_y"], cy], color=FAIL_RED, linestyle=":", linewidth=0.8,
                        zorder=10)
            short = c.get("closest_m")
            ax.annotate(f"given up{'' if short is None else f', {short * 1000:.0f} mm short'}", xy=(cx, cy),
                        xytext=(cx + 0.02, cy + 0.03), fontsize=5.5, color=FAIL_RED, zorder=10,
                        arrowprops={"arrowstyle": "-", "linewidth": 0.4, "color": FAIL_RED})
        elif k in ("circling_at_goal", "circling_at_checkpoint") and (c.get("goal") or c.get("checkpoint")):
            gx, gy = map(float, c.get("goal") or c["checkpoint"])
            d = c.get("distance_m") or {}
            for r in (d.get("min"), d.get("max")):
                if r:
                    ax.add_patch(patches.Circle((gx, gy), float(r), fill=False, edgecolor=FAIL_RED,
                                                linestyle=(0, (2, 2)), linewidth=0.7, zorder=9))
            w = t >= float(c["t_s"])
            ax.plot(x[w], y[w], color=FAIL_RED, linewidth=0.8, zorder=9)
        elif k in ("stopped_short_of_goal", "stuck", "time_limit") and t.size:
            ax.plot([x[-1]], [y[-1]], marker="D", markersize=5, markerfacecolor="none", markeredgecolor=FAIL_RED,
                    linestyle="none", zorder=10)
        kinds.add(k)
    labels = {"contact": ("x", "contact: where it touched"), "gave_up_checkpoint": ("s", "checkpoint given up"),
              "circling_at_goal": ("o", "circling at the goal (band, path)"),
              "circling_at_checkpoint": ("o", "circling at a checkpoint (band, path)"),
              "stopped_short_of_goal": ("D", "stopped short of the goal"), "stuck": ("D", "stuck"),
              "time_limit": ("D", "time limit")}
    for k in [k for k in labels if k in kinds]:
        m, text = labels[k]
        handles.append(Line2D([], [], linestyle="none", marker=m, markersize=5, markerfacecolor="none"
                              if m != "x" else FAIL_RED, markeredgecolor=FAIL_RED, label=text))
    return handles


def draw_run(ax, world, run: dict, robot_radius_m: float, period_s: float, label: str,
             base_world=None, overlay: dict | None = None) -> tuple[dict, list]:
    """Draw one scenario run on ``ax`` to scale: the world (walls, obstacles, doors as they
    ended, with a note where one changed; the moving obstacles' paths and bodies at a few
    times, the closest approach filled), the checkpoints (first plan, new as a triangle,
    replaced hollow), the robot's path and footprint every ``period_s``, and every contact
    (a red cross where the robot was). ``overlay`` ({"label", "trajectory"}) adds another
    run's path, light. Returns (the numbers drawn, the legend handles)."""
    traj, summary, events = run["trajectory"], run["summary"], run["events"]
    t = traj["t_s"].to_numpy(float)
    x, y = traj["x"].to_numpy(float), traj["y"].to_numpy(float)
    theta = traj["theta"].to_numpy(float) if "theta" in traj.columns else None
    t_end = float(t[-1]) if t.size else 0.0
    doors = door_states(world, events, t_end)
    closed_now = [name for name, s in doors.items() if not s["open_at_end"]]
    flip = [name for name in closed_now if next(d for d in world.doors if d.name == name).open]
    geo = draw_world(ax, world, closed_doors=flip)
    handles = [Line2D([], [], color=ROBOT_GRAY, marker="o", markerfacecolor="none", markersize=6,
                      linewidth=0.8, label=f"robot ({label}), every {period_s:g} s")]
    overlay_numbers = None
    if overlay is not None:
        other = overlay["trajectory"]
        st = style_of(overlay["label"])
        ax.plot(other["x"], other["y"], color=st["color"], alpha=0.45, linewidth=0.7, zorder=3)
        handles.append(Line2D([], [], color=st["color"], alpha=0.45, linewidth=0.7,
                              label=f"path ({overlay['label']})"))
        overlay_numbers = {"method": overlay["label"], "t_s": other["t_s"].to_numpy(float),
                           "x": other["x"].to_numpy(float), "y": other["y"].to_numpy(float)}
    idx = sample_times(t, period_s)
    draw_bodies(ax, x, y, theta, idx, robot_radius_m, lw=0.45)
    ax.plot(x, y, color="0.35", linewidth=0.7, zorder=5)
    movers = []
    for m in world.moving_obstacles:
        if not world.is_enabled(m) or t.size == 0:
            continue
        mt, mx, my = _mover_track(traj, m)
        gap = np.hypot(mx - x, my - y)
        k_close = int(np.argmin(gap))
        picks = np.unique(np.linspace(0, len(mt) - 1, N_MOVER_BODIES).round().astype(int))
        for k in picks:
            draw_body(ax, float(mx[k]), float(my[k]), None, m.body_radius_m, color="black", lw=0.6, zorder=6)
            ax.text(float(mx[k]), float(my[k]), f"{mt[k]:.0f}", ha="center", va="center", fontsize=5, zorder=7)
        draw_body(ax, float(mx[k_close]), float(my[k_close]), None, m.body_radius_m, color="black", fill=True,
                  zorder=6)
        draw_body(ax, float(x[k_close]), float(y[k_close]), None if theta is None else float(theta[k_close]),
                  robot_radius_m, color="0.2", lw=0.9, zorder=6)
        movers.append({"name": m.name, "t_s": mt[picks], "x": mx[picks], "y": my[picks],
                       "closest": {"t_s": mt[k_close], "x": mx[k_close], "y": my[k_close],
                                   "robot_x": x[k_close], "robot_y": y[k_close],
                                   "centre_distance_m": gap[k_close]}})
        handles.append(Line2D([], [], color="black", marker="o", markerfacecolor="none", linestyle=(0, (3, 2)),
                              linewidth=0.6, label="moving obstacle (t in s), filled: closest"))
    cps = checkpoint_sets(summary, events, base_world if base_world is not None else world)
    dot = {"linestyle": "none", "zorder": 8}
    if cps["kept"]:
        k = np.array(cps["kept"])
        ax.plot(k[:, 0], k[:, 1], marker="o", markersize=3, color="black", **dot)
    handles.append(Line2D([], [], marker="o", markersize=3, color="black", linestyle="none", label="checkpoints"))
    if cps["replaced"]:
        r = np.array(cps["replaced"])
        ax.plot(r[:, 0], r[:, 1], marker="o", markersize=4.5, markerfacecolor="white", markeredgecolor="black",
                markeredgewidth=0.8, **dot)
        handles.append(Line2D([], [], marker="o", markersize=4.5, markerfacecolor="white", markeredgecolor="black",
                              linestyle="none", label="replaced checkpoint"))
    if cps["new"]:
        q = np.array(cps["new"])
        ax.plot(q[:, 0], q[:, 1], marker="^", markersize=5, color="black", **dot)
        handles.append(Line2D([], [], marker="^", markersize=5, color="black", linestyle="none",
                              label="new checkpoint"))
    contacts = contact_points(traj, summary)
    marks = failure_marks(world, traj, summary, events)
    if marks["failure_causes"]:
        handles += draw_failure(ax, marks, traj, robot_radius_m)
    elif any(c["at_fault"] for c in contacts):  # (a success has none; an older run may)
        hit = [c for c in contacts if c["at_fault"]]
        ax.plot([c["x"] for c in hit], [c["y"] for c in hit], linestyle="none", marker="x",
                markersize=5, markeredgewidth=1.0, color=FAIL_RED, zorder=9)
        handles.append(Line2D([], [], linestyle="none", marker="x", markersize=5, color=FAIL_RED,
                              label=f"contact ({len(hit)})"))
    free = [c for c in contacts if not c["at_fault"] and c.get("x") is not None]
    if free:  # counted and drawn, but failing no run (hybridnav.analysis.contacts)
        ax.plot([c["x"] for c in free], [c["y"] for c in free], linestyle="none", marker="o",
                markersize=6, markerfacecolor="none", markeredgecolor=NO_FAULT, markeredgewidth=1.0,
                zorder=9)
        kinds = ", ".join(sorted({str(c.get("class")).replace("_", " ") for c in free}))
        handles.append(Line2D([], [], linestyle="none", marker="o", markersize=5, markerfacecolor="none",
                              markeredgecolor=NO_FAULT, label=f"contact not at fault ({len(free)}: {kinds})"))
    for name, s in doors.items():
        d = next(dd for dd in world.doors if dd.name == name)
        mx_, my_ = 0.5 * (d.from_[0] + d.to[0]), 0.5 * (d.from_[1] + d.to[1])
        if s["changes"]:
            last = s["changes"][-1]
            note = f"{name.replace('_', ' ')} {'opened' if last['open'] else 'closed'}\nat t = {last['t_s']:.1f} s"
        elif d.toggle_after_checkpoint is not None:
            note = f"{name.replace('_', ' ')}: closes after\ncheckpoint {d.toggle_after_checkpoint + 1} (not in this run)"
        else:
            continue
        ax.annotate(note, xy=(mx_, my_), xytext=(mx_ + 0.045, my_ - 0.035), fontsize=5.5, ha="left", va="top",
                    arrowprops={"arrowstyle": "-", "linewidth": 0.4, "color": "0.3"}, zorder=9)
    numbers = {
        "enabled": list(world.enable),
        "success": summary.get("success"), "stopped_at_goal": summary.get("stopped_at_goal"),
        "contacts": summary.get("contacts"), "contact_points": contacts,
        "failure": marks["failure"], "failure_causes": marks["failure_causes"], "outcome": marks["outcome"],
        "checkpoints": cps, "doors": doors, "movers": movers, "world": geo,
        "robot_body_radius_m": robot_radius_m, "outline_period_s": period_s,
        "outlines": {"t_s": t[idx], "x": x[idx], "y": y[idx],
                     "theta": theta[idx] if theta is not None else None},
        "trajectory": {"t_s": t, "x": x, "y": y},
        "overlay": overlay_numbers,
    }
    return numbers, handles


def run_world(summary: dict, fallback, where: str):
    """The world a run ran in: its summary's ``run_setup.world`` (as run: a variant's
    shifted obstacle included), else ``fallback()``."""
    setup = summary.get("run_setup") or {}
    if isinstance(setup.get("world"), dict):
        from hybridnav.core.config import from_dict
        from hybridnav.core.world import WorldConfig

        try:
            w = from_dict(WorldConfig, setup["world"], where)
            w.validate(where)
            return w
        except Exception as e:
            raise DataError(f"{where}: run_setup.world: {e}") from None
    return fallback()


def make(n: int, cfg, scenarios: str | Path, out_dir: str | Path, method: str = "indirect",
         overlay: str | None = "direct") -> dict:
    """Draw Fig. ``n`` (7, 8 or 9) from the ``method`` run of its scenario; overlay the
    ``overlay`` method's path in a light colour when its run exists. Returns the numbers."""
    scenario = SCENARIO_OF_FIGURE[n]
    run = load_run(scenarios, method, scenario)
    summary = run["summary"]
    robot = cfg.load_robot()
    base = cfg.load_scenario_world()
    enable = summary.get("enabled") or DEFAULT_ENABLE.get(scenario, [])

    def scenario_world():
        try:
            return base.with_enabled(list(enable))
        except Exception as e:
            raise DataError(f"{inputs(scenarios, method, scenario)[1]}: enabled {enable}: {e}") from None

    world = run_world(summary, scenario_world, str(inputs(scenarios, method, scenario)[1]))
    period = cfg.architecture.target_reaching_period_s
    other = None
    if overlay and overlay != method and all(p.is_file() for p in inputs(scenarios, overlay, scenario)):
        other = {"label": overlay, "trajectory": load_run(scenarios, overlay, scenario)["trajectory"]}
    fig, ax = figure(figsize=(5.6, 3.3))
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.2, top=0.97)
    drawn, handles = draw_run(ax, world, run, robot.body_radius_m, period, method, base, other)
    ax.set_xticks(TICKS_X)
    ax.set_yticks(TICKS_Y)
    ax.tick_params(length=2)
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=3, frameon=False,
              fontsize=6, handlelength=1.6, columnspacing=1.2)
    return savefig(fig, out_dir, n, {"scenario": scenario, "method": method, **drawn})


def main_for(n: int, doc: str, argv=None) -> int:
    from hybridnav.figures.common import parser, run_main

    def body(argv):
        from hybridnav.experiments.config import load_experiment

        p = parser(n, doc)
        p.add_argument("--config", default="configs/paper.yaml")
        p.add_argument("--scenarios", default="results/scenarios")
        p.add_argument("--method", default="indirect", choices=["indirect", "direct"])
        p.add_argument("--overlay", default="direct", help="method whose path is overlaid lightly ('' for none)")
        a = p.parse_args(argv)
        make(n, load_experiment(a.config), a.scenarios, a.out, a.method, a.overlay or None)

    return run_main(body, argv)


def figure_api(n: int, doc: str):
    """``(inputs, make, main)`` of the module of Fig. ``n`` (fig7, fig8, fig9: each is its
    docstring, whose first line is its ``--help``, and these three):
    ``inputs(scenarios, method)``, the files it reads; ``make(cfg, scenarios, out_dir,
    method, overlay)``, :func:`make` for Fig. ``n``; ``main(argv)``, its command line."""
    scenario = SCENARIO_OF_FIGURE[n]

    def inputs_n(scenarios: str | Path, method: str = "indirect") -> list[Path]:
        return inputs(scenarios, method, scenario)

    def make_n(cfg, scenarios: str | Path, out_dir: str | Path, method: str = "indirect",
               overlay: str | None = "direct") -> dict:
        return make(n, cfg, scenarios, out_dir, method, overlay)

    def main_n(argv=None) -> int:
        return main_for(n, doc.splitlines()[0], argv)

    make_n.__doc__ = (f"Draw Fig. {n} from the ``method`` run in ``scenarios``; returns "
                      f"fig{n}.json's numbers.")
    return inputs_n, make_n, main_n
