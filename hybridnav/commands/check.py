"""hybridnav check: paper bands, regression tolerances and claims (hybridnav/analysis/check.py)."""

from __future__ import annotations

HELP = "compare metrics.json with the paper's bands, the reference run and the paper's claims"


def configure(p) -> None:
    p.add_argument("--metrics", default="results/aggregate/metrics.json", help="metrics.json of the run")
    p.add_argument("--targets", default="configs/paper_targets.yaml", help="the paper's bands")
    p.add_argument("--reference", default="results/reference",
                   help="reference run directory (its metrics.json; skipped if absent)")
    p.add_argument("--json", action="store_true", help="print one JSON list, an object per check")
    p.add_argument("--write", default=None, help="also write the JSON list to this file")
    p.add_argument("--exit-zero", action="store_true", help="exit 0 even when a strict check fails")
    g = p.add_argument_group("refresh the reference (instead of checking)")
    g.add_argument("--update-reference", metavar="DIR", default=None,
                   help="copy metrics.json, CSVs, figure PNGs and REPORT.md of a run into DIR")
    g.add_argument("--aggregate", default="results/aggregate")
    g.add_argument("--figures", default="results/figures")
    g.add_argument("--report", default="results/REPORT.md")
    g.add_argument("--baselines", default=None, help="also copy hybridnav compare's tables (DIR/baselines/)")
    g.add_argument("--baselines-figures", default=None, help="... and its figure")
    g.add_argument("--sweeps", default=None, help="also copy the sweeps' tables and figures (DIR/sweeps/)")


def run(args) -> int:
    import json
    import sys
    from pathlib import Path

    from hybridnav.analysis import check

    if args.update_reference:
        written = check.update_reference(args.update_reference, args.aggregate, args.figures, args.report)
        written += check.update_reference_extras(args.update_reference, args.baselines,
                                                 args.baselines_figures, args.sweeps)
        print(f"wrote {len(written)} files to {args.update_reference}")
        return 0
    metrics = check.load_json(args.metrics, "metrics")
    bands = check.load_targets(args.targets)
    ref_path = Path(args.reference) / "metrics.json"
    reference = check.load_json(ref_path, "reference metrics") if ref_path.is_file() else None
    checks = check.run_checks(metrics, bands, reference, check.load_claims(args.targets))
    if args.write:
        check.write_json(args.write, checks)
    if args.json:
        print(json.dumps(checks, indent=2))
    else:
        if reference is None:
            print(f"(no {ref_path}: regression checks skipped)")
        print(check.format_table(checks))
    bad = check.failed_strict(checks)
    if bad and not args.exit_zero:
        print(f"hybridnav check: {len(bad)} strict check(s) failed: "
              + ", ".join(c["name"] for c in bad), file=sys.stderr)
        return 1
    return 0
