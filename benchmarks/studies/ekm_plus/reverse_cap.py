"""EKM+ phase 7: a limit on backward speed (``architecture.reverse_speed_cap_units``) for the
contacts EKM+ makes driving backward, chosen on validation maps, validation targets and
validation scenario variants by the rule of README.md ("Phase 7").

    python benchmarks/studies/ekm_plus/reverse_cap.py [--work DIR] [--jobs 2]
    python benchmarks/studies/ekm_plus/reverse_cap.py --alone --caps 0 4 --work DIR   # the table only

The same five EKM+ maps as phase 6 (configs/extended.yaml, indirect, validation seeds 10-14,
``hybridnav train``; the cap does not act while training). For every cap: the validation
targets of every map (``hybridnav evaluate --set validation``: E, stopped, P(10 mm), T(10 mm),
the farthest end) into ``reverse_cap_targets.csv``, and the three scenarios' validation
variants (20 each, noise seed 1000, the at-fault success rule) into ``reverse_cap.csv``; then
the rule. ``--alone``: the faithful maps of configs/paper.yaml at the caps given, for the table
only (it chooses nothing; ``reverse_cap_alone.csv``). Runs that exist in ``--work`` are read,
not run again. Nothing here uses the test targets, the DAG's seeds (0-4) or its variant seed.
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import avoidance_gain as G
import pandas as pd

HERE = G.HERE
KEY, LABEL = "architecture.reverse_speed_cap_units", "cap"
CAPS = (0.0, 12.0, 8.0, 4.0, 2.0)  # 0: the paper's (no limit)
TIE, NEEDED = G.TIE, 0.05  # as phase 6: a cap within TIE of the best score ties; taken with NEEDED over 0's
BARS = {"E_mm": 2.0, "stopped": 0.95, "T10": 10.0}  # the bars, read on validation


def _targets(work: Path, cap: float, seed: int) -> dict:
    """One map on the validation targets at one cap: the summary the EKM+ search writes."""
    from hybridnav.analysis import metrics

    out = work / "targets" / f"{LABEL}{cap:g}" / f"seed{seed}.parquet"
    if not out.exists():
        out.parent.mkdir(parents=True, exist_ok=True)
        G._run(["hybridnav", "evaluate", "--config", str(G._config(work, cap, KEY, LABEL)), "--snapshot",
                str(G._map(work, seed)), "--set", "validation", "--no-mcap", "--out", str(out)])
    df = pd.read_parquet(out)
    s = metrics.summary(df, [0.01])
    return {LABEL: cap, "seed": seed, "E_mm": s["E_m"] * 1e3, "stopped": s["stopped_frac"],
            "P10": s["P_10mm"], "T10": s["T_10mm"], "far_end_mm": float(df.final_error_m.max()) * 1e3}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--work", type=Path, default=Path("/tmp/ekm_plus_reverse_cap"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--alone", action="store_true", help="the faithful maps (the table only)")
    ap.add_argument("--caps", type=float, nargs="+", default=None, help="with --alone: the caps to run")
    a = ap.parse_args(argv)
    caps = tuple(a.caps) if a.caps else CAPS
    if a.caps and not a.alone:
        ap.error("--caps is for --alone: the rule's caps are fixed (README.md, phase 7)")
    if a.alone:
        G.CONFIG = G.ROOT / "configs" / "paper.yaml"
    work = a.work.resolve() / ("alone" if a.alone else "")
    work.mkdir(parents=True, exist_ok=True)
    with ThreadPoolExecutor(a.jobs) as pool:
        df = pd.DataFrame(G.variant_rows(work, caps, pool, KEY, LABEL))
        tgt = [] if a.alone else list(pool.map(lambda j: _targets(work, *j), [(c, s) for c in caps for s in G.SEEDS]))
    df.to_csv(HERE / ("reverse_cap_alone.csv" if a.alone else "reverse_cap.csv"), index=False)
    rate, score = G.scores(df, LABEL)
    if a.alone:
        print(rate.round(3).assign(score=score.round(3)).to_string())
        return 0
    t = pd.DataFrame(tgt)
    t.round(4).to_csv(HERE / "reverse_cap_targets.csv", index=False)
    means = t.groupby(LABEL).agg(E_mm=("E_mm", "mean"), stopped=("stopped", "mean"), P10=("P10", "mean"),
                                 T10=("T10", "mean"), far_end_mm=("far_end_mm", "max"))
    table = rate.join(means).assign(score=score)
    table["admissible"] = ((table.E_mm <= BARS["E_mm"]) & (table.stopped >= BARS["stopped"])
                           & (table.T10 <= BARS["T10"])) | (table.index == 0.0)
    print(table.round(3).to_string())
    ok = table[table.admissible]
    # ties go to the largest cap, 0 (no limit) counted as the largest; 0 is always admissible
    best, tied, chosen, take = G.pick(ok.score, 0.0, prefer=lambda c: (c != 0.0, -c), needed=NEEDED)
    print(f"admissible: {list(ok.index)}; best score {best:.3f}; tied within {TIE}: {tied}; the pick {chosen:g} "
          f"({ok.score[chosen]:.3f} against the paper's {table.score[0.0]:.3f}, needs +{NEEDED}) -> "
          + (f"reverse_speed_cap_units {chosen:g} for configs/extended.yaml" if take else "nothing changes (0)"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
