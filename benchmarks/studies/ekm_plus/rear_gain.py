"""EKM+ phase 9: the rear sensors' weights (``architecture.avoidance_rear_gain``) for EKM+'s
reverse speeds, chosen on validation maps and validation scenario variants by the rule of
README.md ("Phase 9").

    python benchmarks/studies/ekm_plus/rear_gain.py [--work DIR] [--jobs 2]
    python benchmarks/studies/ekm_plus/rear_gain.py --alone --gains 1 PICK --work DIR   # the table only

The same five EKM+ maps as phases 6 and 7 (configs/extended.yaml, indirect, validation seeds
10-14, ``hybridnav train``). For every gain: the three scenarios' validation variants (20
each, noise seed 1000, the at-fault success rule) into ``rear_gain.csv``, with the failed runs
that have an at-fault contact made driving backward (``backward_at_fault``); then the rule. The
target tests have no obstacle (c_o = 0), so they are not run. ``--alone``: the faithful maps
of configs/paper.yaml at the gains given, for the table only (``rear_gain_alone.csv``). Runs
that exist in ``--work`` are read, not run again. Nothing here uses the test targets, the
DAG's seeds (0-4) or its variant seed.
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import avoidance_gain as G
import pandas as pd

HERE = G.HERE
KEY, LABEL = "architecture.avoidance_rear_gain", "rear_gain"
GAINS = (1.0, 1.5, 2.0, 3.0)  # 1: the paper's (the robot file's Z)
NEEDED = 0.05  # as phases 6-8


def _backward_at_fault(work: Path, g: float, seed: int, scenario: str) -> int:
    """Failed runs with an at-fault contact made driving backward among their causes."""
    res = json.loads((work / "runs" / f"{LABEL}{g:g}" / f"seed{seed}" / scenario / "variants.json").read_text())
    return G.backward_at_fault(res["variants"])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--work", type=Path, default=Path("/tmp/ekm_plus_rear_gain"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--alone", action="store_true", help="the faithful maps (the table only)")
    ap.add_argument("--gains", type=float, nargs="+", default=None, help="with --alone: the gains to run")
    a = ap.parse_args(argv)
    if a.gains and not a.alone:
        ap.error("--gains is for --alone: the rule's gains are fixed (README.md, phase 9)")
    gains = tuple(a.gains) if a.gains else GAINS
    if a.alone:
        G.CONFIG = G.ROOT / "configs" / "paper.yaml"
    work = a.work.resolve() / ("alone" if a.alone else "")
    work.mkdir(parents=True, exist_ok=True)
    with ThreadPoolExecutor(a.jobs) as pool:
        df = pd.DataFrame(G.variant_rows(work, gains, pool, KEY, LABEL))
    df["backward_at_fault"] = [_backward_at_fault(work, r[LABEL], r["seed"], r["scenario"]) for _, r in df.iterrows()]
    df.to_csv(HERE / ("rear_gain_alone.csv" if a.alone else "rear_gain.csv"), index=False)
    rate, score = G.scores(df, LABEL)
    print(rate.round(3).assign(score=score.round(3)).to_string())
    if a.alone:
        return 0
    # ties go to the smallest gain (1, the paper's Z, the smallest)
    best, tied, chosen, take = G.pick(score, 1.0, prefer=lambda g: g, needed=NEEDED)
    print(f"best score {best:.3f}; tied within {G.TIE}: {tied}; the smallest tied gain {chosen:g} "
          f"({score[chosen]:.3f} against the paper's {score[1.0]:.3f}, needs +{NEEDED}) -> "
          + (f"avoidance_rear_gain {chosen:g} for configs/extended.yaml" if take else "nothing changes (1)"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
