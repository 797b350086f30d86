"""hybridnav report: the generated results/REPORT.md (hybridnav/analysis/report.py).

Until "report" is listed in hybridnav.cli.COMMANDS, run it as
``python -m hybridnav.commands.report ...`` (the Snakefile picks whichever exists).
"""

from __future__ import annotations

from hybridnav.commands.common import add_config

HELP = "write REPORT.md: the scorecard, the findings, the checks, figures, scenarios, provenance"


def configure(p) -> None:
    add_config(p)
    p.add_argument("--aggregate", default="results/aggregate", help="hybridnav aggregate output")
    p.add_argument("--figures", default="results/figures", help="directory of figN.png")
    p.add_argument("--check", default="results/check.json", help="hybridnav check --write output")
    p.add_argument("--targets", default="configs/paper_targets.yaml", help="the bands' wording")
    p.add_argument("--benchmarks", default="results/benchmarks", help="Snakemake benchmark TSVs")
    p.add_argument("--notes", default=None,
                   help="a Markdown file of findings (docs/findings.md in the DAG), included after the "
                        "scorecard with its marked reference numbers filled in")
    p.add_argument("--notes-reference", default="results/reference", metavar="DIR",
                   help="the reference run the findings' marked numbers are read from "
                        "(hybridnav/analysis/findings.py)")
    p.add_argument("--baselines", default=None,
                   help="hybridnav compare's tables: add the section of every controller")
    p.add_argument("--baselines-figures", default=None, help="hybridnav compare's figure directory")
    p.add_argument("--sweeps", default=None, help="the sweeps' directory (results/sweeps): add their section")
    p.add_argument("--sweeps-file", default=None, help="the sweeps file the sweeps ran")
    p.add_argument("--benchmark", default=None,
                   help="hybridnav worlds leaderboard's directory: add the benchmark's section")
    p.add_argument("--extended", default=None, metavar="DIR",
                   help="the EKM+ run's directory (results/extended, snakemake -j2 ekm_plus): add its "
                        "section after the scorecard")
    p.add_argument("--rl", default=None, metavar="DIR",
                   help="the PPO report's directory (results/rl/report, snakemake -j2 rl): add its section")
    p.add_argument("--out", default="results/REPORT.md")


def run(args) -> int:
    from hybridnav.analysis.report import write_report
    from hybridnav.commands.common import existing_file

    existing_file(args.config, "config")
    spec = None
    if args.sweeps is not None and args.sweeps_file is not None:
        from hybridnav.experiments.sweeps import load_sweeps

        spec = load_sweeps(args.sweeps_file)
    out = write_report(args.config, args.aggregate, args.figures, args.check, args.out,
                       targets=args.targets, benchmarks=args.benchmarks, notes=args.notes,
                       baselines=args.baselines, baselines_figures=args.baselines_figures,
                       sweeps=args.sweeps, sweeps_file=args.sweeps_file, sweeps_spec=spec,
                       notes_reference=args.notes_reference, benchmark=args.benchmark,
                       rl=args.rl, extended=args.extended)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    import argparse
    import sys

    from hybridnav.core.errors import UserError

    parser = argparse.ArgumentParser(prog="hybridnav report", description=HELP)
    configure(parser)
    try:
        sys.exit(run(parser.parse_args()))
    except UserError as e:
        print(f"hybridnav: error: {e}", file=sys.stderr)
        sys.exit(e.exit_code)
