"""Fig. 3: the obstacle-avoidance connections drawn from the configured Z (Eq. 9).

The robot seen from above, front up: its body circle, the IR sensors at their positions
on the edge facing their directions, the two motors, and one line per entry z_ij of Z
from sensor j to motor i: dotted for negative, solid for positive, width ∝ |z_ij|.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib import patches

from hybridnav.figures.common import figure, parser, run_main, savefig

N = 3
MAX_LW = 3.0  # [pt] line width of the largest |z|
MIN_LW = 0.4  # [pt] never thinner than this


def _plot_xy(x_fwd: float, y_left: float) -> tuple[float, float]:
    """Robot frame (x forward, y left) -> page (front up, left on the left)."""
    return -y_left, x_fwd


def geometry(robot) -> dict:
    """Sensor and motor positions [m] in the robot frame (x forward, y left)."""
    r = robot.body_radius_m
    sensors = []
    for j, (pos, dirn) in enumerate(zip(robot.ir.positions_deg, robot.ir.directions_deg, strict=True)):
        p = math.radians(pos)
        sensors.append({"index": j, "position_deg": pos, "direction_deg": dirn,
                        "x_m": r * math.cos(p), "y_m": r * math.sin(p)})
    half = 0.5 * robot.axle_length_m
    motors = [{"name": "left", "x_m": 0.0, "y_m": half}, {"name": "right", "x_m": 0.0, "y_m": -half}]
    return {"body_radius_m": r, "sensors": sensors, "motors": motors}


def make(cfg, out_dir: str | Path) -> dict:
    """Draw Fig. 3 from the robot of experiment config ``cfg``; returns fig3.json's numbers."""
    robot = cfg.load_robot()
    Z = np.asarray(robot.avoidance_Z, dtype=float)
    geo = geometry(robot)
    r = geo["body_radius_m"]
    zmax = float(np.abs(Z).max()) or 1.0
    fig, ax = figure(figsize=(3.4, 3.4))
    fig.subplots_adjust(left=0.02, right=0.98, bottom=0.02, top=0.98)
    ax.add_patch(patches.Circle((0, 0), r, fill=False, edgecolor="black", linewidth=1.2))
    motor_xy = []
    for m in geo["motors"]:
        mx, my = _plot_xy(m["x_m"], m["y_m"])
        w, h = 0.12 * r, 0.45 * r  # a wheel: narrow across, long fore-aft
        ax.add_patch(patches.Rectangle((mx - w / 2, my - h / 2), w, h, facecolor="0.3", edgecolor="black"))
        ax.text(mx + (-1 if m["name"] == "left" else 1) * 0.17 * r, my - 0.32 * r, f"{m['name']}\nmotor",
                ha="center", va="top", fontsize=7)
        motor_xy.append((mx, my))
    lines = []
    for s in geo["sensors"]:
        sx, sy = _plot_xy(s["x_m"], s["y_m"])
        d = math.radians(s["direction_deg"])
        dx, dy = _plot_xy(math.cos(d), math.sin(d))
        ax.add_patch(patches.Circle((sx, sy), 0.05 * r, facecolor="black", edgecolor="black", zorder=5))
        ax.annotate("", xy=(sx + 0.28 * r * dx, sy + 0.28 * r * dy), xytext=(sx, sy),
                    arrowprops={"arrowstyle": "-|>", "linewidth": 0.7, "mutation_scale": 6, "shrinkA": 0,
                                "shrinkB": 0})
        ax.text(sx + 0.42 * r * dx, sy + 0.42 * r * dy, str(s["index"]), ha="center", va="center", fontsize=6)
        for i, (mx, my) in enumerate(motor_xy):
            z = float(Z[i, s["index"]])
            lw = max(MIN_LW, MAX_LW * abs(z) / zmax)
            style = (0, (1.0, 1.2)) if z < 0 else "-"
            ax.plot([sx, mx], [sy, my], color="black", linewidth=lw, linestyle=style, zorder=3,
                    dash_capstyle="round")
            lines.append({"sensor": s["index"], "motor": geo["motors"][i]["name"], "z": z,
                          "linewidth_pt": lw, "dotted": z < 0})
    ax.text(0, 1.5 * r, "front", ha="center", va="bottom", fontsize=8)
    ax.text(0, -1.5 * r, "rear", ha="center", va="top", fontsize=8)
    ax.text(0, -1.85 * r, "dotted: $z_{ij} < 0$,  solid: $z_{ij} > 0$,  width ∝ $|z_{ij}|$",
            ha="center", va="top", fontsize=6, color="0.3")
    lim = 2.1 * r
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.axis("off")
    numbers = {"Z": Z, "Z_rows": ["left motor", "right motor"], **geo, "lines": lines}
    return savefig(fig, out_dir, N, numbers)


def main(argv=None) -> int:
    def body(argv):
        from hybridnav.experiments.config import load_experiment

        p = parser(N, __doc__.splitlines()[0])
        p.add_argument("--config", default="configs/paper.yaml")
        a = p.parse_args(argv)
        make(load_experiment(a.config), a.out)

    return run_main(body, argv)


if __name__ == "__main__":
    raise SystemExit(main())
