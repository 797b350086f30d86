"""Benchmark a training trial: N target-reaching steps plus the test of every snapshot.

Times ``protocols.train`` (default: the config's ``training.steps``, 100,000 in the
paper's config) and then ``protocols.evaluate`` on each of its snapshots (11 for 100k
steps every 10k). Bar: under 60 s for 100k steps and 11 evaluations.

    python benchmarks/bench_train.py [--config configs/paper.yaml] [--steps N] [--method M] [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

DEFAULT_CONFIG = ROOT / "configs" / "paper.yaml"


def measure(config=DEFAULT_CONFIG, steps: int | None = None, method: str = "indirect",
            seed: int = 0) -> dict:
    from hybridnav.control.ekm import EKM
    from hybridnav.errors import UserError
    from hybridnav.experiments import protocols
    from hybridnav.experiments.config import load_experiment

    cfg = load_experiment(config)
    if steps is not None:
        if steps < 1:
            raise UserError(f"--steps: {steps} (allowed: >= 1)")
        t = dataclasses.replace(cfg.training, steps=steps,
                                snapshot_every=min(cfg.training.snapshot_every, steps))
        cfg = dataclasses.replace(cfg, training=t)
    n = cfg.training.steps
    with tempfile.TemporaryDirectory(prefix="bench_train_") as tmp:
        c0, t0 = time.process_time(), time.perf_counter()
        paths = protocols.train(cfg, method, seed, tmp, show_progress=False)
        t1 = time.perf_counter()
        targets = 0
        for p in paths:
            ekm, _ = EKM.load(p)
            targets += len(protocols.evaluate(cfg, ekm))
        t2, c2 = time.perf_counter(), time.process_time()
        # the same trial again, logged to MCAP (training.log_every), for the logging cost
        from hybridnav.experiments.logging import training_logger_factory

        log_path = Path(tmp) / "train.mcap"
        t3 = time.perf_counter()
        protocols.train(cfg, method, seed, Path(tmp) / "logged", show_progress=False,
                        logger_factory=training_logger_factory(log_path, cfg, method, seed))
        logged_s = time.perf_counter() - t3
        log_mb = log_path.stat().st_size / 1e6 if log_path.exists() else float("nan")
    train_s, eval_s = t1 - t0, t2 - t1
    return {
        "train_logged_s": logged_s,
        "logging_overhead": logged_s / train_s - 1.0,
        "log_mb": log_mb,
        "steps": n,
        "method": method,
        "train_s": train_s,
        "steps_per_s": n / train_s,
        "evaluations": len(paths),
        "eval_s": eval_s,
        "eval_s_each": eval_s / len(paths),
        "eval_targets": targets,
        "total_s": train_s + eval_s,
        "cpu_s": c2 - c0,  # total_s >> cpu_s: the machine is busy with other work
        "config": str(config),
        "bar": {"total_s_max_for_100k_and_11_evaluations": 60.0},
    }


def report(r: dict) -> str:
    return "\n".join([
        f"train ({r['method']}): {r['steps']:,} steps in {r['train_s']:.1f} s "
        f"({r['steps_per_s']:,.0f} steps/s)",
        f"evaluate: {r['evaluations']} snapshots x {r['eval_targets'] // max(r['evaluations'], 1)} "
        f"targets in {r['eval_s']:.1f} s ({r['eval_s_each']:.2f} s each)",
        f"total: {r['total_s']:.1f} s wall, {r['cpu_s']:.1f} s CPU (bar: < 60 s for 100k steps + 11 evaluations)",
        f"logged to MCAP: {r['train_logged_s']:.1f} s, overhead {100 * r['logging_overhead']:.1f} % "
        f"(bar < 15 %), log {r['log_mb']:.1f} MB (bar < 50 MB for 100k steps)",
    ])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", default=str(DEFAULT_CONFIG))
    p.add_argument("--steps", type=int, default=None)
    p.add_argument("--method", default="indirect", choices=["indirect", "direct"])
    p.add_argument("--json", action="store_true")
    a = p.parse_args(argv)
    r = measure(a.config, a.steps, a.method)
    print(json.dumps(r) if a.json else report(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
