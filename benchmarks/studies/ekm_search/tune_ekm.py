"""Hyper-parameter search for the EKM, on the VALIDATION targets (never the test set).

Each trial trains both methods for one or more seeds with the given overrides of
configs/paper.yaml ("group.key", e.g. ekm.* and training.*, or a top-level key such as
"robot"), evaluates the final map on the validation
targets (config `validation`, seed 777, drawn apart from the test seed) and appends one
row per method and seed to the results CSV. The same values always serve both methods.

    python benchmarks/studies/ekm_search/tune_ekm.py --phase F --steps 30000 --seeds 0 \
        --trial '{"ekm.sigma_start": 1.0}' --trial '{"ekm.sigma_start": 0.5}' \
        --out benchmarks/studies/ekm_search/tune_ekm_results.csv

Rerunning the recorded search: tune_ekm_results.csv (beside this script) holds every trial's
overrides (JSON), steps, seed, method and validation metrics.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from tempfile import TemporaryDirectory

from hybridnav.analysis import metrics
from hybridnav.control.ekm import EKM
from hybridnav.core.config import read_yaml
from hybridnav.core.errors import ConfigError
from hybridnav.experiments import protocols
from hybridnav.experiments.config import load_experiment

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # benchmarks/: studylib
from studylib import append_rows, show  # noqa: E402


def load_with(config: str, overrides: dict):
    """``config`` with overrides {"group.key": value} (e.g. "ekm.eta_end") or {"key": value}
    for a top-level key (e.g. "robot": another robot file, relative to the config's
    directory), validated like the file itself: a bad key or value is a one-line
    ConfigError naming it."""
    data = read_yaml(config)
    merged: dict = {}
    for key, val in overrides.items():
        if "." not in key:
            merged[key] = val
            continue
        g, k = key.split(".", 1)
        group = merged.setdefault(g, data.get(g) if isinstance(data.get(g), dict) else {})
        merged[g] = {**group, k: val}
    return load_experiment(config, merged)


def one(args):
    config, overrides, steps, seed, method, target_set, keep = args
    cfg = load_with(config, {"training.steps": steps, "training.snapshot_every": steps,
                             "ekm.schedule_steps": steps, **overrides})
    t0 = time.perf_counter()
    with TemporaryDirectory() as tmp:
        paths = protocols.train(cfg, method, seed, tmp, show_progress=False)
        ekm, _ = EKM.load(paths[-1])
        if keep is not None:  # the map and its evaluation, for failure_modes.py
            tag = hashlib.sha256(json.dumps(overrides, sort_keys=True).encode()).hexdigest()[:8]
            dest = Path(keep) / f"{tag}_{method}_s{seed}"
            dest.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(paths[-1], dest / "snap.npz")
            (dest / "overrides.json").write_text(json.dumps(overrides, sort_keys=True) + "\n")
    if keep is not None:
        from hybridnav.experiments.logging import evaluation_logger_factory

        _, header = EKM.load(dest / "snap.npz")
        log = evaluation_logger_factory(dest / f"{target_set}.mcap", cfg, header, dest / "snap.npz")
        df = protocols.evaluate(cfg, ekm, getattr(cfg, target_set), seed=seed, logger_factory=log)
        protocols.write_parquet(df, dest / f"{target_set}.parquet")
    else:
        df = protocols.evaluate(cfg, ekm, getattr(cfg, target_set), seed=seed)
    s = metrics.summary(df, [0.005, 0.01, 0.025])
    return {"config": config, "set": target_set,
            "overrides": json.dumps(overrides, sort_keys=True), "steps": steps, "seed": seed,
            "method": method, "E_mm": round(s["E_m"] * 1e3, 3),
            "E_stopped_mm": round(s["E_stopped_m"] * 1e3, 3),
            "stopped": round(s["stopped_frac"], 3), "P10": round(s["P_10mm"], 3),
            "T10": round(s["T_10mm"], 2), "P25": round(s["P_25mm"], 3), "T25": round(s["T_25mm"], 2),
            "d_max_m": round(float(ekm.w[:, 1].max()), 4),
            "wall_s": round(time.perf_counter() - t0, 1)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="configs/paper.yaml")
    ap.add_argument("--steps", type=int, default=30000)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--methods", nargs="+", default=["indirect", "direct"])
    ap.add_argument("--trial", action="append", default=[], help="JSON overrides")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--set", default="validation", choices=["validation", "test"],
                    help="target set; the search uses validation only. 'test' is for studies "
                         "that choose nothing (e.g. benchmarks/studies/motor_sensitivity/"
                         "sensitivity_motor.sh)")
    ap.add_argument("--out", default="benchmarks/studies/ekm_search/tune_ekm_results.csv")
    ap.add_argument("--keep", default=None, metavar="DIR",
                    help="keep each final map, its evaluation table and MCAP log in DIR/<hash>_<method>_s<seed>/")
    ap.add_argument("--phase", default=None,
                    help="search phase label, the first column of tune_ekm_results.csv")
    a = ap.parse_args()
    try:
        trials = [json.loads(t) for t in a.trial] or [{}]
    except json.JSONDecodeError as e:
        ap.error(f"--trial: not JSON ({e})")
    for t in trials:  # a bad override fails here, in one line, before any training
        if not isinstance(t, dict):
            ap.error(f"--trial: expected a JSON object of overrides, got {t!r}")
        try:
            load_with(a.config, t)
        except ConfigError as e:
            ap.error(f"--trial {json.dumps(t)}: {e}")
    out = Path(a.out)
    if out.exists():  # the phase column must be given exactly when the CSV has one
        with out.open() as f:
            has_phase = f.readline().startswith("phase,")
        if has_phase and a.phase is None:
            ap.error(f"{out} has a phase column: give --phase (see its .md)")
        if not has_phase and a.phase is not None:
            ap.error(f"{out} has no phase column: leave out --phase")
    jobs = [(a.config, t, a.steps, s, m, a.set, a.keep) for t in trials for s in a.seeds for m in a.methods]
    with ProcessPoolExecutor(a.jobs) as ex:
        rows = ex.map(one, jobs)
        if a.phase is not None:
            rows = ({"phase": a.phase, **row} for row in rows)
        for row in append_rows(rows, out):
            show(row)


if __name__ == "__main__":
    main()
