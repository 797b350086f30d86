"""EKM+ phase 6: the avoidance gain (``architecture.avoidance_gain``) for EKM+'s speeds, chosen
on validation maps and validation scenario variants by the rule of README.md ("Phase 6").

    python benchmarks/studies/ekm_plus/avoidance_gain.py [--work DIR] [--jobs 2]
    python benchmarks/studies/ekm_plus/avoidance_gain.py --alone --work DIR   # the table only

``--alone``: the gain measured alone, for the table (it chooses nothing): the faithful maps
(configs/paper.yaml, the same validation seeds and variants) at gains 1 and 1.5, into
``avoidance_gain_alone.csv``.

Trains EKM+'s indirect map (configs/extended.yaml) for the validation seeds 10-14 (``hybridnav
train``, no log), writes one config per candidate gain (``hybridnav sweep config``), runs the
three scenarios' validation variants (20 each, noise seed 1000, the at-fault success rule of
``hybridnav scenario``) of every map at every gain, writes ``avoidance_gain.csv`` here (one
row per gain, map and scenario) and applies the rule. Runs that exist in ``--work`` are read,
not run again. Nothing here uses the test targets, the DAG's seeds (0-4) or its variant seed (0).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
SEEDS = (10, 11, 12, 13, 14)  # the validation seeds of the EKM+ search
GAINS = (1.0, 1.5, 2.0)  # 1: the paper's
SCENARIOS = ("static_obstacle", "moving_obstacle", "changed_environment")
VARIANTS, VARIANT_SEED = 20, 1000
TIE = 0.03  # a gain whose score is within this of the best ties with it ...
GAIN_NEEDED = 0.05  # ... and a gain other than 1 is taken only with this much over 1's score
EPS = 1e-9  # the boundaries of TIE and the margins are inclusive (rates are k / 100)
CONFIG = ROOT / "configs" / "extended.yaml"


def _run(cmd: list[str]) -> None:
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if r.returncode != 0:
        tail = (r.stderr.strip().splitlines() or ["?"])[-1]
        raise SystemExit(f"{Path(sys.argv[0]).stem}: {' '.join(cmd[:3])} failed: {tail}")


def _map(work: Path, seed: int) -> Path:
    out = work / "maps" / f"seed{seed}"
    snap = out / "snap_100000.npz"
    if not snap.exists():
        _run(["hybridnav", "train", "--config", str(CONFIG), "--method", "indirect", "--seed", str(seed),
              "--out", str(out), "--no-mcap"])
    return snap


def _config(work: Path, value: float, key: str = "architecture.avoidance_gain", label: str = "gain") -> Path:
    """configs/extended.yaml (CONFIG) with ``key`` set to ``value``, once per value."""
    cfg = work / f"{label}{value:g}.yaml"
    if not cfg.exists():
        _run(["hybridnav", "sweep", "config", "--base", str(CONFIG), "--set",
              f"{key}={value}", "--out", str(cfg)])
    return cfg


def _variants(work: Path, value: float, seed: int, scenario: str, key: str = "architecture.avoidance_gain",
              label: str = "gain") -> dict:
    """One map's validation variants of one scenario at one value of ``key``; its row
    (``label``: the value's column, and the name of its run and config files)."""
    out = work / "runs" / f"{label}{value:g}" / f"seed{seed}" / scenario
    if not (out / "variants.json").exists():
        _run(["hybridnav", "scenario", scenario, "--config", str(_config(work, value, key, label)), "--model",
              str(_map(work, seed)), "--variants", str(VARIANTS), "--seed", str(VARIANT_SEED),
              "--out", str(out)])
    res = json.loads((out / "variants.json").read_text())
    ok = [bool(v["success"]) for v in res["variants"]]
    return {label: value, "seed": seed, "scenario": scenario, "variants": len(ok), "success": sum(ok)}


def variant_rows(work: Path, values, pool, key: str = "architecture.avoidance_gain", label: str = "gain") -> list[dict]:
    """Phase 6's maps (trained once), one config per value of ``key``, and every map's
    validation variants of every scenario at every value: the rows ``scores`` reads."""
    list(pool.map(lambda s: _map(work, s), SEEDS))
    for v in values:
        _config(work, v, key, label)
    return list(pool.map(lambda j: _variants(work, *j, key=key, label=label),
                         [(v, s, sc) for v in values for s in SEEDS for sc in SCENARIOS]))


def backward_at_fault(variants: list[dict]) -> int:
    """Of a scenario's variant summaries (``variants.json``), the failed runs with an
    at-fault contact made driving backward among their causes."""
    return sum(any(c.get("travel") == "backward" and c.get("at_fault") for c in r["failure_causes"])
               for r in variants if not r["success"])


def scores(df: pd.DataFrame, label: str = "gain") -> tuple[pd.DataFrame, pd.Series]:
    """Each value's success rate in each scenario over the five maps, and its score: the
    lowest of its scenarios' rates."""
    rate = df.groupby([label, "scenario"])[["success", "variants"]].sum()
    rate = (rate.success / rate.variants).unstack("scenario")[list(SCENARIOS)]
    return rate, rate.min(axis=1)


def pick(score: pd.Series, paper: float, prefer, needed: float = GAIN_NEEDED) -> tuple[float, list, float, bool]:
    """The rule's pick among ``score``'s values: the best score, the values within TIE of it,
    the tied value ``prefer`` ranks first (``min(tied, key=prefer)``), and whether it is taken
    (not the paper's value, and at least ``needed`` above the paper's score). The rates are
    counts over 100 runs, so "within" and "at least" hold at the boundary too: a difference
    of exactly 0.03 or 0.05 is not lost to floating point (EPS)."""
    best = score.max()
    tied = [v for v in score.index if score[v] >= best - TIE - EPS]
    chosen = min(tied, key=prefer)
    return best, tied, chosen, chosen != paper and score[chosen] >= score[paper] + needed - EPS


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--work", type=Path, default=Path("/tmp/ekm_plus_avoidance_gain"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--alone", action="store_true", help="the faithful maps at gains 1 and 1.5 (the table only)")
    a = ap.parse_args(argv)
    global CONFIG
    gains = GAINS
    if a.alone:
        CONFIG, gains = ROOT / "configs" / "paper.yaml", (1.0, 1.5)
    work = a.work.resolve() / ("alone" if a.alone else "")
    work.mkdir(parents=True, exist_ok=True)
    with ThreadPoolExecutor(a.jobs) as pool:
        df = pd.DataFrame(variant_rows(work, gains, pool))
    df.to_csv(HERE / ("avoidance_gain_alone.csv" if a.alone else "avoidance_gain.csv"), index=False)
    rate, score = scores(df)
    print(rate.round(3).assign(score=score.round(3)).to_string())
    if a.alone:
        return 0
    best, tied, chosen, take = pick(score, 1.0, prefer=lambda g: g)  # ties: the smaller gain (1 the smallest)
    print(f"best score {best:.3f}; tied within {TIE}: {tied}; the smallest tied gain {chosen:g} "
          f"({score[chosen]:.3f} against the paper's {score[1.0]:.3f}, needs +{GAIN_NEEDED}) -> "
          + (f"avoidance_gain {chosen:g} for configs/extended.yaml" if take else "nothing changes (1)"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
