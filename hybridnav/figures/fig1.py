"""Fig. 1: the hybrid architecture, drawn from the configured modules and their rates.

Planning block (the planner, its replan delay) above the reactive block (target reaching
every ``target_reaching_period_s``, obstacle avoidance every ``avoidance_period_s``,
homeostatic/motor control every physics step), the command fusion of Eq. 10 with the
configured beta, and the robot. Every label comes from the experiment config.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib import patches

from hybridnav.figures.common import figure, parser, run_main, savefig

N = 1


def _ms(t_s: float) -> str:
    """A period [s] as a short label: '1.024 s' or '128 ms'."""
    return f"{t_s:g} s" if t_s >= 1.0 else f"{t_s * 1000:g} ms"


def modules(cfg) -> dict:
    """The boxes of Fig. 1 with their periods [s] and labels, from the config."""
    arch = cfg.architecture
    robot = cfg.load_robot()
    ekm = cfg.ekm
    planner_period = (
        "on start and on world changes" if arch.planner_period_s == 0 else f"every {_ms(arch.planner_period_s)}"
    )
    return {
        "planning": {
            "label": "Planning\n(cell decomposition → checkpoints)",
            "rate": f"{planner_period}; replan delay {_ms(arch.planner_delay_s)}",
            "period_s": arch.planner_period_s,
            "delay_s": arch.planner_delay_s,
            "enabled": arch.use_planner,
        },
        "target_reaching": {
            "label": f"Target reaching\n(EKM {ekm.rows}×{ekm.cols}, Eqs. 2–8)",
            "rate": f"every {_ms(arch.target_reaching_period_s)}",
            "period_s": arch.target_reaching_period_s,
        },
        "obstacle_avoidance": {
            "label": "Obstacle avoidance\n(Braitenberg 3C, $c_o = Z u_o$)",
            "rate": f"every {_ms(arch.avoidance_period_s)}",
            "period_s": arch.avoidance_period_s,
        },
        "homeostatic": {
            "label": "Homeostatic control\n(motor state)",
            "rate": f"every {_ms(robot.physics_dt_s)}",
            "period_s": robot.physics_dt_s,
        },
        "fusion": {
            "label": f"Command fusion (Eq. 10)\n$c = \\beta c_p + (1-\\beta) c_o$\n$\\beta$ = {arch.beta:g}",
            "rate": "on every new command",
            "beta": arch.beta,
        },
        "robot": {
            "label": f"Robot ({robot.name})\ntwo wheels, {len(robot.ir.directions_deg)} IR sensors",
            "rate": f"|c| ≤ {robot.speed_limit_units} units",
            "speed_limit_units": robot.speed_limit_units,
        },
    }


# box centres and sizes in axes units (0..10 x 0..7.6)
_LAYOUT = {
    "planning": (3.2, 6.55, 4.2, 1.0),
    "target_reaching": (3.2, 4.75, 4.2, 1.0),
    "obstacle_avoidance": (3.2, 3.4, 4.2, 1.0),
    "homeostatic": (3.2, 2.05, 4.2, 1.0),
    "fusion": (7.75, 3.4, 3.3, 1.5),
    "robot": (5.0, 0.5, 9.0, 0.65),
}
_BUS_X = 0.45  # the sensor feedback line from the robot up the left side
_ARROWS = [  # (from, to, label, (x0, y0), (x1, y1), dashed)
    ("planning", "target_reaching", "checkpoints", (3.2, 6.05), (3.2, 5.25), False),
    ("target_reaching", "fusion", "$c_p$", (5.3, 4.75), (6.1, 3.85), False),
    ("obstacle_avoidance", "fusion", "$c_o$", (5.3, 3.4), (6.1, 3.4), False),
    ("homeostatic", "fusion", "$c_h$ (omitted, §2.5)", (5.3, 2.05), (6.1, 2.95), True),
    ("fusion", "robot", "$c = (v_l, v_r)$", (7.75, 2.65), (7.75, 0.825), False),
    ("robot", "target_reaching", "$u_p = (\\alpha, d)$", (_BUS_X, 4.75), (1.1, 4.75), False),
    ("robot", "obstacle_avoidance", "IR $u_o$", (_BUS_X, 3.4), (1.1, 3.4), False),
    ("robot", "homeostatic", "motor state", (_BUS_X, 2.05), (1.1, 2.05), False),
]


def make(cfg, out_dir: str | Path) -> dict:
    """Draw Fig. 1 from experiment config ``cfg``; returns the numbers written to fig1.json."""
    mods = modules(cfg)
    fig, ax = figure(figsize=(6.0, 4.6))
    ax.set_xlim(0, 10)
    ax.set_ylim(0, 7.6)
    ax.axis("off")
    fig.subplots_adjust(left=0.01, right=0.99, bottom=0.01, top=0.99)
    dash = {"fill": False, "linestyle": (0, (4, 3)), "linewidth": 0.6, "edgecolor": "0.45"}
    ax.add_patch(patches.Rectangle((0.25, 5.9), 9.5, 1.4, **dash))
    ax.text(9.65, 7.2, "deliberative block", fontsize=7, color="0.35", ha="right", va="top")
    ax.add_patch(patches.Rectangle((0.25, 1.35), 9.5, 4.2, **dash))
    ax.text(9.65, 5.45, "reactive block", fontsize=7, color="0.35", ha="right", va="top")
    for name, (x, y, w, h) in _LAYOUT.items():
        m = mods[name]
        face = "0.8" if name == "robot" else "0.93"
        ax.add_patch(patches.FancyBboxPatch((x - w / 2, y - h / 2), w, h, boxstyle="round,pad=0.02",
                                            facecolor=face, edgecolor="black", linewidth=0.8))
        if name == "robot":
            ax.text(x, y, m["label"].replace("\n", ": ") + "   (" + m["rate"] + ")",
                    ha="center", va="center", fontsize=7)
            continue
        ax.text(x, y + 0.12, m["label"], ha="center", va="center", fontsize=7, linespacing=1.15)
        ax.text(x, y - h / 2 + 0.06, m["rate"], ha="center", va="bottom", fontsize=6, color="0.2",
                style="italic")
    arrow = {"arrowstyle": "-|>", "linewidth": 0.8, "color": "black", "shrinkA": 0, "shrinkB": 0,
             "mutation_scale": 8}
    # the sensor feedback bus: robot -> up the left side -> each reactive module
    ax.plot([_BUS_X, _BUS_X], [0.5, 4.75], color="black", linewidth=0.8)
    ax.plot([_BUS_X, 0.5], [0.5, 0.5], color="black", linewidth=0.8)
    for _src, _dst, label, a, b, dashed in _ARROWS:
        ax.annotate("", xy=b, xytext=a, arrowprops=arrow | ({"linestyle": (0, (3, 2))} if dashed else {}))
        if a[0] == b[0]:
            ax.text(a[0] + 0.08, (a[1] + b[1]) / 2, label, fontsize=6.5, ha="left", va="center")
        elif a[0] == _BUS_X:
            ax.text(a[0] + 0.05, a[1] - 0.06, label, fontsize=5.5, ha="left", va="top")
        elif dashed:
            ax.text((a[0] + b[0]) / 2 + 0.1, min(a[1], b[1]) - 0.05, label, fontsize=6, ha="left",
                    va="top")
        else:
            ax.text((a[0] + b[0]) / 2, max(a[1], b[1]) + 0.06, label, fontsize=6.5, ha="center",
                    va="bottom")
    # world-model changes (a closed door, Fig. 9) reach the planner
    ax.annotate("", xy=(5.3, 6.55), xytext=(7.0, 6.55), arrowprops=arrow)
    ax.text(7.05, 6.55, "world-model changes\n(replan)", fontsize=6.5, ha="left", va="center")
    numbers = {
        "modules": mods,
        "arrows": [{"from": s, "to": d, "label": lab, "dashed": dsh} for s, d, lab, _, _, dsh in _ARROWS],
    }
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
