"""The forward-only proportional controller against the shipped one, world by world.

    python benchmarks/studies/forward_only/forward_only.py --runs RUNS.csv \
        [--reference results/reference/benchmark/runs.csv] [--out forward_only_results.csv]

``--runs``: the runs table of ``hybridnav worlds leaderboard`` for ``proportional_forward``;
``--reference``: a runs table holding ``proportional``'s rows (the committed benchmark
reference). Prints the worlds won and lost, each failure's first cause and contact classes,
and how many failures came driving backward; writes one row per world (both controllers).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
SHIPPED, VARIANT = "proportional", "proportional_forward"


def compare(runs: pd.DataFrame, reference: pd.DataFrame) -> pd.DataFrame:
    a = reference[reference.controller == SHIPPED].set_index("world")
    b = runs[runs.controller == VARIANT].set_index("world")
    if a.empty or b.empty:
        raise SystemExit(f"forward_only: need {SHIPPED!r} rows in --reference and {VARIANT!r} rows in --runs")
    if set(a.index) != set(b.index):
        raise SystemExit("forward_only: the two tables hold different worlds")
    out = pd.DataFrame({"difficulty_rank": a.difficulty_rank})
    for tag, df in (("shipped", a), ("forward", b)):
        out[f"{tag}_success"] = df.success.astype(bool)
        out[f"{tag}_failure"] = df.failure.fillna("")
        out[f"{tag}_at_fault"] = df.contacts_at_fault
        out[f"{tag}_backward"] = df.outcome.str.contains("driving backward")
        out[f"{tag}_outcome"] = df.outcome
    return out.reset_index().sort_values("world")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", required=True, type=Path)
    ap.add_argument("--reference", type=Path, default=ROOT / "results/reference/benchmark/runs.csv")
    ap.add_argument("--out", type=Path, default=HERE / "forward_only_results.csv")
    args = ap.parse_args(argv)
    t = compare(pd.read_csv(args.runs), pd.read_csv(args.reference))
    n = len(t)
    for tag in ("shipped", "forward"):
        s = t[f"{tag}_success"]
        fails = t[~s]
        print(f"{tag}: {s.sum()} of {n} worlds; failures {fails[f'{tag}_failure'].value_counts().to_dict()}; "
              f"at-fault contacts {int(t[f'{tag}_at_fault'].sum())}; failed runs whose first contact "
              f"came driving backward {int((fails[f'{tag}_failure'] == 'contact').mul(fails[f'{tag}_backward']).sum())}")
    won = t.world[t.forward_success & ~t.shipped_success].tolist()
    lost = t.world[~t.forward_success & t.shipped_success].tolist()
    print(f"won by the forward-only controller: {len(won)} {won}\nlost: {len(lost)} {lost}")
    for _, r in t[~t.forward_success].iterrows():
        print(f"  {r.world} (rank {r.difficulty_rank}): {r.forward_outcome[:160]}")
    t.to_csv(args.out, index=False)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
