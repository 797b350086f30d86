"""hybridnav figures: every figure of the paper (Figs. 1-9) as PNG, PDF and the numbers (JSON)."""

from __future__ import annotations

from pathlib import Path

from hybridnav.commands.common import add_config, load_config

HELP = "draw the paper's Figs. 1-9 (figN.png, figN.pdf, figN.json) from the aggregate and scenario results"
ALL = list(range(1, 10))


def configure(p) -> None:
    add_config(p)
    p.add_argument("--aggregate", default="results/aggregate", help="aggregate CSV directory (Figs. 4-6)")
    p.add_argument("--scenarios", default="results/scenarios",
                   help="scenario results, <dir>/<method>/<scenario>/ (Figs. 7-9)")
    p.add_argument("--snapshot", action="append", default=[],
                   help="trained EKM snapshot: the indirect one draws Fig. 2; Fig. 6 falls back to "
                        "snapshots when neurons.csv is missing (repeatable; default: "
                        "<aggregate>/../train/indirect/seed<first seed>/snap_<steps>.npz)")
    p.add_argument("--scenario-method", default="indirect", choices=["indirect", "direct"],
                   help="whose scenario runs Figs. 7-9 draw (default indirect)")
    p.add_argument("--overlay-method", default="direct",
                   help="method whose scenario path is overlaid lightly when present ('' for none)")
    p.add_argument("--out", default="results/figures", help="output directory (default results/figures)")
    p.add_argument("--only", type=int, nargs="+", metavar="N", help="draw only these figures (1-9)")


def _default_snapshot(cfg, aggregate: str) -> Path:
    """Where the workflow keeps the first seed's final indirect map."""
    return (Path(aggregate).parent / "train" / "indirect" / f"seed{cfg.seeds[0]}"
            / f"snap_{cfg.training.steps:06d}.npz")


def plan_inputs(numbers: list[int], cfg, args) -> dict[int, list[Path]]:
    """The files each selected figure reads (checked before anything is drawn)."""
    from hybridnav.figures import fig2, fig4, fig5, fig6, scenario_plot

    snaps = [Path(s) for s in args.snapshot]
    indirect = _indirect_snapshot(snaps) if snaps else _default_snapshot(cfg, args.aggregate)
    need: dict[int, list[Path]] = {1: [], 3: []}
    need[2] = fig2.inputs(indirect)
    need[4] = fig4.inputs(args.aggregate)
    need[5] = fig5.inputs(args.aggregate)
    need[6] = fig6.inputs(args.aggregate, snaps)
    for n, scen in scenario_plot.SCENARIO_OF_FIGURE.items():
        need[n] = scenario_plot.inputs(args.scenarios, args.scenario_method, scen)
    return {n: need[n] for n in numbers}


def _indirect_snapshot(snaps: list[Path]) -> Path:
    """The first given snapshot holding an indirect map (else the first one: Fig. 2 says why)."""
    from hybridnav.control.ekm import EKM
    from hybridnav.core.errors import DataError

    for s in snaps:
        try:
            if EKM.load(s)[0].method == "indirect":
                return s
        except DataError:
            continue
    return snaps[0]


def run(args) -> int:
    from hybridnav.core.errors import DataError, UserError
    from hybridnav.figures import fig1, fig2, fig3, fig4, fig5, fig6, scenario_plot

    numbers = sorted(set(args.only)) if args.only else ALL
    bad = [n for n in numbers if n not in ALL]
    if bad:
        raise UserError(f"--only: {bad[0]} is not a figure of the paper (allowed: 1-9)")
    cfg = load_config(args)
    needs = plan_inputs(numbers, cfg, args)
    for n in numbers:  # fail before drawing anything: never a half-made figure set
        for p in needs[n]:
            if not p.is_file():
                raise DataError(f"{p}: input of Fig. {n} not found")
    out = args.out
    overlay = args.overlay_method or None
    for n in numbers:
        if n == 1:
            fig1.make(cfg, out)
        elif n == 2:
            fig2.make(needs[2][0], out)
        elif n == 3:
            fig3.make(cfg, out)
        elif n == 4:
            fig4.make(args.aggregate, out)
        elif n == 5:
            fig5.make(args.aggregate, out)
        elif n == 6:
            fig6.make(args.aggregate, out, args.snapshot)
        else:
            scenario_plot.make(n, cfg, args.scenarios, out, args.scenario_method, overlay)
        print(f"wrote {Path(out) / f'fig{n}'}.{{png,pdf,json}}")
    return 0
