"""The pick's test and holdout numbers (run_test.sh's tables) against issue 27's bars.

    python benchmarks/studies/ekm_plus/summarise.py [results/ekm_plus]
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path

import pandas as pd

from hybridnav.analysis import metrics


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    root = Path(argv[0] if argv else "results/ekm_plus")
    if not root.is_dir():
        print(f"hybridnav: error: {root}: no such directory (run run_test.sh)", file=sys.stderr)
        return 2
    for method in ("indirect", "direct"):
        for target_set in ("test", "holdout"):
            paths = sorted(root.glob(f"{method}/seed*/{target_set}.parquet"))
            if not paths:
                continue
            rows = []
            for p in paths:
                df = pd.read_parquet(p)
                s = metrics.summary(df, [0.01, 0.05])
                rows.append({"E": s["E_m"] * 1e3, "stopped": s["stopped_frac"], "P10": s["P_10mm"],
                             "T10": s["T_10mm"], "T50": s["T_50mm"],
                             "far": float(df.final_error_m.max()) * 1e3})
            mean = {k: statistics.mean(r[k] for r in rows) for k in ("E", "stopped", "P10", "T10", "T50")}
            far = max(r["far"] for r in rows)
            print(f"{method} {target_set} ({len(rows)} seeds): E {mean['E']:.2f} mm, stopped "
                  f"{mean['stopped']:.3f}, P10 {mean['P10']:.3f}, T10 {mean['T10']:.2f}, T50 "
                  f"{mean['T50']:.2f}, farthest end {far:.0f} mm; E by seed "
                  + ", ".join(f"{r['E']:.2f}" for r in rows))
            if method == "indirect":
                bars = {"E <= 2 mm with >= 95 % stopped": mean["E"] <= 2.0 and mean["stopped"] >= 0.95,
                        "P(10 mm) >= 0.99": mean["P10"] >= 0.99, "T(10 mm) <= 10.0": mean["T10"] <= 10.0,
                        "no end farther than 25 mm": far <= 25.0}
                print("   bars: " + "; ".join(f"{k}: {'met' if v else 'NOT met'}" for k, v in bars.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
