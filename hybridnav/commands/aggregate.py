"""hybridnav aggregate: tidy CSV tables and metrics.json from a run (hybridnav/analysis/aggregate.py)."""

from __future__ import annotations

from hybridnav.commands.common import add_config, load_config

HELP = "aggregate evaluations, final maps and scenarios into tidy CSVs and metrics.json"


def configure(p) -> None:
    add_config(p)
    p.add_argument("--evals", default="results/eval", help="evaluation parquet tree")
    p.add_argument("--train", default="results/train", help="training snapshot tree")
    p.add_argument("--scenarios", default="results/scenarios", help="scenario output tree")
    p.add_argument("--out", default="results/aggregate", help="output directory")


def run(args) -> int:
    from hybridnav.analysis.aggregate import aggregate

    cfg = load_config(args)
    written = aggregate(cfg, args.evals, args.train, args.scenarios, args.out)
    print(f"wrote {len(written)} files to {args.out}")
    return 0
