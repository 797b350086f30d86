"""Benchmark a training trial: N target-reaching steps plus the test of every snapshot.

Times ``protocols.train`` (default: the config's ``training.steps``, 100,000 in the
paper's config) and then ``protocols.evaluate`` on each of its snapshots (11 for 100k
steps every 10k). Bar: under 60 s for 100k steps and 11 evaluations. Then the same trial
logged to MCAP, for the log's size (bar <= 10 MB), and the logging overhead (issue 13's bar
<= 8 %, issue 30's <= 15 %) as the median over interleaved pairs of 10,000-step runs without
and with the log.

    hybridnav bench train [--config configs/paper.yaml] [--steps N] [--method M] [--pairs 8] [--json]
"""

from __future__ import annotations

import dataclasses
import statistics
import tempfile
import time
from pathlib import Path


def measure(config, steps: int | None = None, method: str = "indirect",
            seed: int = 0, pairs: int = 8, pair_steps: int = 10_000) -> dict:
    from hybridnav.control.ekm import EKM
    from hybridnav.core.errors import UserError
    from hybridnav.experiments import protocols
    from hybridnav.experiments.config import load_experiment

    if pairs < 1:
        raise UserError(f"--pairs: {pairs} (allowed: >= 1)")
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
        # the same trial again, logged to MCAP (training.log_every): the log's size
        from hybridnav.experiments.logging import training_logger_factory

        log_path = Path(tmp) / "train.mcap"
        t3 = time.perf_counter()
        protocols.train(cfg, method, seed, Path(tmp) / "logged", show_progress=False,
                        logger_factory=training_logger_factory(log_path, cfg, method, seed))
        logged_s = time.perf_counter() - t3
        log_mb = log_path.stat().st_size / 1e6 if log_path.exists() else float("nan")
        # The logging cost: one run against another differs by tens of per cent on a shared
        # (virtual) machine, so it is the median over interleaved pairs of shorter runs, in
        # CPU time; every other pair runs the logged run first, so that a load rising or
        # falling through the pairs weighs on both sides alike. The ratio of the fastest
        # logged to the fastest unlogged run is the other robust figure.
        pair_cfg = dataclasses.replace(cfg, training=dataclasses.replace(
            cfg.training, steps=min(n, pair_steps), snapshot_every=min(n, pair_steps)))
        ratios, cpu = [], {False: [], True: []}
        for i in range(pairs):
            times = {}
            for logged in (False, True) if i % 2 == 0 else (True, False):
                factory = training_logger_factory(Path(tmp) / f"p{i}.mcap", pair_cfg, method,
                                                  seed) if logged else None
                c = time.process_time()
                protocols.train(pair_cfg, method, seed, Path(tmp) / f"pair{i}", show_progress=False,
                                logger_factory=factory)
                times[logged] = time.process_time() - c
                cpu[logged].append(times[logged])
            ratios.append(times[True] / times[False] - 1.0)
    train_s, eval_s = t1 - t0, t2 - t1
    return {
        "train_logged_s": logged_s,
        "logging_overhead_single_run": logged_s / train_s - 1.0,
        "logging_overhead": statistics.median(ratios) if ratios else float("nan"),
        "logging_overhead_pairs": ratios,
        "logging_overhead_fastest": min(cpu[True]) / min(cpu[False]) - 1.0 if ratios else float("nan"),
        "log_every": cfg.training.log_every,
        "pair_steps": min(n, pair_steps),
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
        f"logged to MCAP: {r['train_logged_s']:.1f} s ({100 * r['logging_overhead_single_run']:+.1f} % "
        f"in this one run), log {r['log_mb']:.1f} MB (bar <= 10 MB for 100k steps)",
        f"logging overhead: {100 * r['logging_overhead']:.1f} % (bars: issue 13 <= 8 %, "
        f"issue 30 <= 15 %), median CPU-time "
        f"ratio of {len(r['logging_overhead_pairs'])} interleaved pairs of {r['pair_steps']:,}-step "
        f"runs: " + ", ".join(f"{100 * x:.1f}" for x in r["logging_overhead_pairs"])
        + f"; fastest logged over fastest unlogged run: {100 * r['logging_overhead_fastest']:.1f} %"
        + f" (training.log_every {r['log_every']})",
    ])

