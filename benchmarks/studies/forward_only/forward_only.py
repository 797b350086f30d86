"""The forward-only proportional controller against the reversing one, world by world.

    python benchmarks/studies/forward_only/forward_only.py [--runs results/benchmark/runs] \
        [--scenarios DIR ...] [--out forward_only_results.csv]

``--runs``: the benchmark's runs directory (``<runs>/<controller>/<world>/summary.json``, as
``snakemake -j2 benchmark`` writes it) with both ``proportional_reverse`` and ``proportional``.
(When this study ran, the reversing controller was the shipped ``proportional`` and the
forward-only one the baseline ``proportional_forward``; since benchmarks/studies/
benchmark_validation/ the forward-only one is shipped. The table's columns keep the names of
then: ``shipped_`` the reversing controller, ``forward_`` the forward-only one.)
Every contact at fault is counted with its direction of travel (each failure cause of a
run's summary.json carries one), not only a run's first cause. ``--scenarios``: directories
of ``hybridnav scenario NAME --baseline proportional --variants 20`` runs (each with
variants.json); their variants go to ``forward_only_scenarios.csv``. Prints the comparison;
writes one row per world (both controllers).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
SHIPPED, VARIANT = "proportional_reverse", "proportional"  # the shipped one then, and the variant


def world_rows(runs: Path, controller: str) -> pd.DataFrame:
    files = sorted((runs / controller).glob("world_*/summary.json"))
    if not files:
        raise SystemExit(f"forward_only: no {runs / controller}/world_*/summary.json")
    rows = []
    for f in files:
        s = json.loads(f.read_text())
        travel = Counter(c.get("travel") for c in s.get("failure_causes") or [] if c["kind"] == "contact")
        rows.append({"world": f.parent.name, "success": bool(s["success"]), "failure": s.get("failure") or "",
                     "contacts": int(s.get("contacts", 0)), "at_fault": int(s.get("contacts_at_fault", 0)),
                     "at_fault_backward": travel.get("backward", 0), "at_fault_forward": travel.get("forward", 0),
                     "at_fault_other": sum(n for k, n in travel.items() if k not in ("backward", "forward"))})
    return pd.DataFrame(rows).set_index("world")


def compare(runs: Path) -> pd.DataFrame:
    a, b = world_rows(runs, SHIPPED), world_rows(runs, VARIANT)
    if set(a.index) != set(b.index):
        raise SystemExit("forward_only: the two controllers ran different worlds")
    return a.add_prefix("shipped_").join(b.add_prefix("forward_")).reset_index()


def scenario_rows(dirs: list[Path]) -> pd.DataFrame:
    rows = []
    for d in dirs:
        v = json.loads((d / "variants.json").read_text())
        for r in v["variants"]:
            travel = Counter(c.get("travel") for c in r.get("failure_causes") or [] if c["kind"] == "contact")
            rows.append({"scenario": v["scenario"], "variant": r["variant"], "success": bool(r["success"]),
                         "failure": r.get("failure") or "", "contacts_at_fault": int(r.get("contacts_at_fault", 0)),
                         "at_fault_backward": travel.get("backward", 0)})
    return pd.DataFrame(rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=Path, default=ROOT / "results/benchmark/runs")
    ap.add_argument("--scenarios", type=Path, nargs="*", default=[])
    ap.add_argument("--out", type=Path, default=HERE / "forward_only_results.csv")
    args = ap.parse_args(argv)
    t = compare(args.runs)
    n = len(t)
    for tag in ("shipped", "forward"):
        s, f = t[f"{tag}_success"], t[~t[f"{tag}_success"]]
        print(f"{tag}: {s.sum()} of {n} worlds; failures {f[f'{tag}_failure'].value_counts().to_dict()}; "
              f"contacts at fault {t[f'{tag}_at_fault'].sum()} in {(t[f'{tag}_at_fault'] > 0).sum()} worlds, "
              f"driving backward {t[f'{tag}_at_fault_backward'].sum()}, forward {t[f'{tag}_at_fault_forward'].sum()}, "
              f"other {t[f'{tag}_at_fault_other'].sum()}; other contacts {(t[f'{tag}_contacts'] - t[f'{tag}_at_fault']).sum()}")
    won = t.world[t.forward_success & ~t.shipped_success].tolist()
    lost = t.world[~t.forward_success & t.shipped_success].tolist()
    print(f"won by the forward-only controller: {len(won)} {won}\nlost: {len(lost)} {lost}")
    t.to_csv(args.out, index=False)
    print(f"wrote {args.out}")
    if args.scenarios:
        sc = scenario_rows(args.scenarios)
        for name, g in sc.groupby("scenario", sort=False):
            print(f"{name}: {g.success.sum()} of {len(g)} variants; failures {g[~g.success].failure.value_counts().to_dict()}; "
                  f"contacts at fault driving backward {g.at_fault_backward.sum()}")
        out = args.out.with_name("forward_only_scenarios.csv")
        sc.to_csv(out, index=False)
        print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
