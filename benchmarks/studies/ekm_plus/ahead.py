"""EKM+ phase 8: training checkpoints ahead of the robot (``training.around_bearing_max_rad``),
so that the map learns forward arcs, chosen on validation maps, validation targets and
validation scenario variants by the rule of README.md ("Phase 8").

    python benchmarks/studies/ekm_plus/ahead.py [--work DIR] [--jobs 2]

For every value: configs/extended.yaml with the key set (``hybridnav sweep config``), its
indirect map trained for the validation seeds 10-14 (``hybridnav train``, no log), the
validation targets of every map (``hybridnav evaluate --set validation``) into
``ahead_targets.csv``, and the three scenarios' validation variants (20 each, noise seed
1000, the at-fault success rule) into ``ahead.csv``; then the rule (phase 7's). For the
mechanism, chosen nothing by: ``ahead_reverse.csv``, each map's command on a grid of
targets (73 bearings in [-pi, pi] at 0.03, 0.1, 0.2 and 0.4 m), the share with a backward
mean speed (below -0.5 units) behind (|alpha| > 2.3 rad), at the side (1.2-1.9) and ahead
(< 0.8), and the shares of the executed training commands with a backward mean speed, and
with one of 5 units or more, over the 100,000 steps of seed 10's training at each value (trained again in this process, the
same map). Runs that exist in ``--work`` are read, not run again. Nothing here uses the test
targets, the DAG's seeds (0-4) or its variant seed.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import avoidance_gain as G
import pandas as pd
import reverse_cap as R

HERE = G.HERE
KEY, LABEL = "training.around_bearing_max_rad", "bearing"
VALUES = (math.pi, 0.75 * math.pi, 0.5 * math.pi)  # pi: the paper's reading (uniform all round)
NEEDED = 0.05  # as phases 6 and 7


def _name(v: float) -> str:
    return f"{LABEL}{v / math.pi:g}pi"


def _map(work: Path, v: float, seed: int) -> Path:
    out = work / "maps" / _name(v) / f"seed{seed}"
    snap = out / "snap_100000.npz"
    if not snap.exists():
        G._run(["hybridnav", "train", "--config", str(_config(work, v)), "--method", "indirect", "--seed",
                str(seed), "--out", str(out), "--no-mcap"])
    return snap


def _config(work: Path, v: float) -> Path:
    cfg = work / f"{_name(v)}.yaml"
    if not cfg.exists():
        G._run(["hybridnav", "sweep", "config", "--base", str(G.CONFIG), "--set", f"{KEY}={v!r}", "--out", str(cfg)])
    return cfg


def _targets(work: Path, v: float, seed: int) -> dict:
    from hybridnav.analysis import metrics

    out = work / "targets" / _name(v) / f"seed{seed}.parquet"
    if not out.exists():
        out.parent.mkdir(parents=True, exist_ok=True)
        G._run(["hybridnav", "evaluate", "--config", str(_config(work, v)), "--snapshot", str(_map(work, v, seed)),
                "--set", "validation", "--no-mcap", "--out", str(out)])
    df = pd.read_parquet(out)
    s = metrics.summary(df, [0.01])
    return {LABEL: v, "seed": seed, "E_mm": s["E_m"] * 1e3, "stopped": s["stopped_frac"], "P10": s["P_10mm"],
            "T10": s["T_10mm"], "far_end_mm": float(df.final_error_m.max()) * 1e3}


def _variants(work: Path, v: float, seed: int, scenario: str) -> dict:
    out = work / "runs" / _name(v) / f"seed{seed}" / scenario
    if not (out / "variants.json").exists():
        G._run(["hybridnav", "scenario", scenario, "--config", str(_config(work, v)), "--model",
                str(_map(work, v, seed)), "--variants", str(G.VARIANTS), "--seed", str(G.VARIANT_SEED),
                "--out", str(out)])
    res = json.loads((out / "variants.json").read_text())
    ok = [bool(r["success"]) for r in res["variants"]]
    back = G.backward_at_fault(res["variants"])
    first = [r["failure_causes"][0]["kind"] if r["failure_causes"] else "none" for r in res["variants"]
             if not r["success"]]
    return {LABEL: v, "seed": seed, "scenario": scenario, "variants": len(ok), "success": sum(ok),
            "backward_at_fault": back, "first_contact": first.count("contact"),
            "first_gave_up": first.count("gave_up_checkpoint"), "first_other": len(first) - first.count("contact")
            - first.count("gave_up_checkpoint")}


def _reverse_shares(work: Path, v: float, seed: int) -> dict:
    """The share of a map's commands that go backward, by where the target is (the grid)."""
    import numpy as np

    from hybridnav.control.ekm import EKM

    m, _ = EKM.load(_map(work, v, seed))
    rows = np.array([(abs(a), sum(m.control(a, d)[0]) / 2) for a in np.linspace(-math.pi, math.pi, 73)
                     for d in (0.03, 0.1, 0.2, 0.4)])
    back = rows[:, 1] < -0.5
    share = {name: float(back[sel].mean()) for name, sel in (
        ("behind", rows[:, 0] > 2.3), ("side", (rows[:, 0] > 1.2) & (rows[:, 0] < 1.9)), ("ahead", rows[:, 0] < 0.8))}
    return {LABEL: v, "seed": seed, **{f"backward_{k}": x for k, x in share.items()},
            "neuron_alpha_max": float(np.abs(m.w[:, 0]).max())}


def _training_moves(work: Path, v: float, seed: int = 10) -> tuple[float, float]:
    """The shares of a training's executed commands with a backward mean speed, and with one
    of 5 units or more (a reverse arc, not a pivot): the map of ``_map`` trained again in
    this process, every command counted as it is sent."""
    import tempfile

    import numpy as np

    from hybridnav.architecture import Architecture
    from hybridnav.experiments.config import load_experiment
    from hybridnav.experiments.protocols import train

    cfg = load_experiment(_config(work, v))
    sent, send = [], Architecture.send

    def counting(self, c):
        applied = send(self, c)
        if self.train:
            sent.append((applied[0] + applied[1]) / 2)
        return applied

    Architecture.send = counting
    try:
        with tempfile.TemporaryDirectory() as tmp:
            paths = train(cfg, "indirect", seed, tmp)
            same = Path(paths[-1]).read_bytes() == _map(work, v, seed).read_bytes()
    finally:
        Architecture.send = send
    if not same:
        raise SystemExit(f"ahead.py: the counted training of {_name(v)} seed {seed} is not the study's map")
    mean = np.array(sent)
    return float((mean < 0).mean()), float((mean <= -5).mean())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--work", type=Path, default=Path("/tmp/ekm_plus_ahead"))
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args(argv)
    work = a.work.resolve()
    work.mkdir(parents=True, exist_ok=True)
    for v in VALUES:
        _config(work, v)
    with ThreadPoolExecutor(a.jobs) as pool:
        list(pool.map(lambda j: _map(work, *j), [(v, s) for v in VALUES for s in G.SEEDS]))
        tgt = list(pool.map(lambda j: _targets(work, *j), [(v, s) for v in VALUES for s in G.SEEDS]))
        runs = list(pool.map(lambda j: _variants(work, *j), [(v, s, sc) for v in VALUES for s in G.SEEDS
                                                            for sc in G.SCENARIOS]))
    df = pd.DataFrame(runs)
    df.to_csv(HERE / "ahead.csv", index=False)
    rev = pd.DataFrame([_reverse_shares(work, v, s) for v in VALUES for s in G.SEEDS])
    moves = {v: _training_moves(work, v) for v in VALUES}
    rev["training_moves_backward_seed10"] = rev[LABEL].map(lambda v: moves[v][0])
    rev["training_moves_reverse5_seed10"] = rev[LABEL].map(lambda v: moves[v][1])
    rev.round({c: 4 for c in rev.columns if c != LABEL}).to_csv(HERE / "ahead_reverse.csv", index=False)
    print(rev.groupby(LABEL).mean(numeric_only=True).drop(columns="seed").round(3).to_string())
    print(df.groupby(LABEL)[["backward_at_fault", "first_contact", "first_gave_up", "first_other"]].sum().to_string())
    t = pd.DataFrame(tgt)
    t.round({c: 4 for c in t.columns if c != LABEL}).to_csv(HERE / "ahead_targets.csv", index=False)  # the bearing exact, as in ahead.csv
    rate, score = G.scores(df, LABEL)
    means = t.groupby(LABEL).agg(E_mm=("E_mm", "mean"), stopped=("stopped", "mean"), P10=("P10", "mean"),
                                 T10=("T10", "mean"), far_end_mm=("far_end_mm", "max"))
    table = rate.join(means).assign(score=score)
    bars = R.BARS
    table["admissible"] = ((table.E_mm <= bars["E_mm"]) & (table.stopped >= bars["stopped"])
                           & (table.T10 <= bars["T10"])) | (table.index == math.pi)
    table.index = [_name(v) for v in table.index]
    print(table.round(3).to_string())
    ok = table[table.admissible]
    # ties go to the widest bearing, pi (all round, the paper's reading) the widest
    best, tied, chosen, take = G.pick(ok.score, _name(math.pi),
                                      prefer=lambda n: -float(n[len(LABEL):-2]), needed=NEEDED)
    print(f"admissible: {list(ok.index)}; best score {best:.3f}; tied within {G.TIE}: {tied}; the pick {chosen} "
          f"({ok.score[chosen]:.3f} against pi's {table.score[_name(math.pi)]:.3f}, needs +{NEEDED}) -> "
          + (f"{KEY} {chosen} for configs/extended.yaml" if take else "nothing changes (pi)"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
