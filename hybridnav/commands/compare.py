"""hybridnav compare: every controller (EKMs and baselines) on the same test and scenarios."""

from __future__ import annotations

from hybridnav.commands.common import add_config, load_config

HELP = "tables and the P/T figure of every controller: the EKMs and the baselines side by side"


def configure(p) -> None:
    add_config(p)
    p.add_argument("--evals", default="results/eval", help="EKM evaluations, <dir>/<method>/seed<s>/step<n>.parquet")
    p.add_argument("--scenarios", default="results/scenarios", help="EKM scenario runs, <dir>/<method>/<scenario>/")
    p.add_argument("--baselines", default="results/baselines",
                   help="baseline runs: <dir>/eval/<name>/seed<s>/test.parquet, <dir>/scenarios/<name>/<scenario>/")
    p.add_argument("--out", default="results/baselines/aggregate", help="output directory of the tables")
    p.add_argument("--figures", default="results/baselines/figures", help="output directory of the figure")


def run(args) -> int:
    from hybridnav.analysis.compare import aggregate_controllers
    from hybridnav.figures import baselines as fig

    cfg = load_config(args)
    written = aggregate_controllers(cfg, args.evals, args.scenarios, args.baselines, args.out)
    fig.make(args.out, args.figures)
    print(f"wrote {len(written)} tables to {args.out} and {args.figures}/{fig.STEM}.{{png,pdf,json}}")
    return 0
