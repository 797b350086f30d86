"""hybridnav check: the paper's bands and claims (reported), the regression against the
reference and the metrics' presence (these set the exit code); hybridnav/analysis/check.py.

Which run is "the paper run": one whose ``meta.config_fingerprint`` (metrics.json) equals
the fingerprint of ``--paper-config`` (default ``configs/paper.yaml`` of the checkout,
loaded with its robot and world files). Such a run must have a reference of the same
fingerprint; any other run is compared only with a reference of its own config.
"""

from __future__ import annotations

HELP = ("report the paper's bands and claims; fail only on a regression against the reference "
        "or a missing metric")
PAPER_CONFIG = "configs/paper.yaml"


def configure(p) -> None:
    p.add_argument("--metrics", default="results/aggregate/metrics.json", help="metrics.json of the run")
    p.add_argument("--targets", default="configs/paper_targets.yaml", help="the paper's bands")
    p.add_argument("--reference", default="results/reference",
                   help="reference run directory (its metrics.json; none: nothing to regress against)")
    p.add_argument("--paper-config", default=None, metavar="FILE",
                   help=f"the shipped paper config: a run with its fingerprint needs a reference of it "
                        f"(default: {PAPER_CONFIG} if it exists)")
    p.add_argument("--json", action="store_true", help="print one JSON list, an object per check")
    p.add_argument("--write", default=None, help="also write the JSON list to this file")
    p.add_argument("--exit-zero", action="store_true", help="exit 0 even when a regression or metric check fails")
    g = p.add_argument_group("refresh the reference (instead of checking)")
    g.add_argument("--update-reference", metavar="DIR", default=None,
                   help="copy metrics.json, CSVs, figure PNGs and REPORT.md of a run into DIR")
    g.add_argument("--aggregate", default="results/aggregate")
    g.add_argument("--figures", default="results/figures")
    g.add_argument("--report", default="results/REPORT.md")
    g.add_argument("--baselines", default=None, help="also copy hybridnav compare's tables (DIR/baselines/)")
    g.add_argument("--baselines-figures", default=None, help="... and its figure")
    g.add_argument("--sweeps", default=None, help="also copy the sweeps' tables and figures (DIR/sweeps/)")
    g.add_argument("--rl", default=None, metavar="DIR",
                   help="also copy the PPO runs' report and training records (results/rl -> DIR/rl/)")


def paper_fingerprint(path: str | None) -> tuple[str | None, str]:
    """(fingerprint, name) of the paper config; (None, note) when the default file is absent."""
    from pathlib import Path

    from hybridnav.core.errors import ConfigError
    from hybridnav.experiments.config import load_experiment

    name = path or PAPER_CONFIG
    if not Path(name).is_file():
        if path is not None:
            raise ConfigError(f"{name}: --paper-config: file not found")
        return None, name
    return load_experiment(name).fingerprint(), name


def run(args) -> int:
    import json
    import sys
    from pathlib import Path

    from hybridnav.analysis import check

    if args.update_reference:
        written = check.update_reference(args.update_reference, args.aggregate, args.figures, args.report)
        written += check.update_reference_extras(args.update_reference, args.baselines,
                                                 args.baselines_figures, args.sweeps, args.rl)
        print(f"wrote {len(written)} files to {args.update_reference}")
        return 0
    metrics = check.load_json(args.metrics, "metrics")
    bands = check.load_targets(args.targets)
    fingerprint, paper_name = paper_fingerprint(args.paper_config)
    ref_path = Path(args.reference) / "metrics.json"
    reference = check.load_json(ref_path, "reference metrics") if ref_path.is_file() else None
    checks = check.run_checks(metrics, bands, reference, fingerprint, paper_name)
    if args.write:
        check.write_json(args.write, checks)
    if args.json:
        print(json.dumps(checks, indent=2))
    else:
        if fingerprint is None:
            print(f"({paper_name} not found: no run is taken for the paper run)")
        print(f"reference: {ref_path if reference is not None else f'none ({ref_path} not found)'}")
        print(check.format_table(checks))
    bad = check.failed_gates(checks)
    if bad and not args.exit_zero:
        print(f"hybridnav check: {len(bad)} regression or metric check(s) failed: "
              + ", ".join(c["name"] for c in bad), file=sys.stderr)
        return 1
    return 0
