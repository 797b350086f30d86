"""Benchmark the EKM: microseconds per step of winner search (Eqs. 2-4) + training update
(Eqs. 6-8, which runs its own winner search for v) on the paper's 15 x 15 map, for both
methods; control (Eq. 5) is timed on the side. Bar: < 30 µs per step.

    hybridnav bench ekm [--config configs/paper.yaml] [--steps N] [--json]
"""

from __future__ import annotations

import math
import time

import numpy as np


def time_method(ekm_cfg, method: str, c_star: float, steps: int, seed: int = 0) -> dict:
    from hybridnav.control.ekm import EKM

    ekm = EKM(ekm_cfg, method, c_star, np.random.default_rng(seed))
    rng = np.random.default_rng(seed + 1)
    u = rng.random((steps, 4))
    alpha = (2.0 * u[:, 0] - 1.0) * math.pi
    d = u[:, 1] * ekm_cfg.d_init_max_m
    v_alpha = (2.0 * u[:, 2] - 1.0) * math.pi
    v_d = u[:, 3] * ekm_cfg.d_init_max_m
    alpha, d, v_alpha, v_d = alpha.tolist(), d.tolist(), v_alpha.tolist(), v_d.tolist()
    c_p = (rng.normal(0.0, 5.0, size=(steps, 2))).tolist()
    for i in range(min(200, steps)):  # warm-up
        ekm.winner(alpha[i], d[i])
    t0 = time.perf_counter()
    for i in range(steps):
        ekm.winner(alpha[i], d[i])
    t1 = time.perf_counter()
    for i in range(steps):
        ekm.control(alpha[i], d[i])
    t2 = time.perf_counter()
    for i in range(steps):
        ekm.train(v_alpha[i], v_d[i], c_p[i])
    t3 = time.perf_counter()
    us = 1e6 / steps
    winner, control, train = (t1 - t0) * us, (t2 - t1) * us, (t3 - t2) * us
    # one step = the winner search for u_p and the training update (its own winner for v)
    return {"winner_us": winner, "control_us": control, "train_us": train,
            "step_us": winner + train}


def measure(config, steps: int = 20000) -> dict:
    from hybridnav.core.errors import UserError
    from hybridnav.experiments.config import load_experiment

    if steps < 1:
        raise UserError(f"--steps: {steps} (allowed: >= 1)")
    cfg = load_experiment(config)
    per = {m: time_method(cfg.ekm, m, cfg.c_star(), steps) for m in ("indirect", "direct")}
    return {
        "us_per_step": max(p["step_us"] for p in per.values()),
        "indirect_us": per["indirect"]["step_us"],
        "direct_us": per["direct"]["step_us"],
        "winner_us": per["indirect"]["winner_us"],
        "control_us": per["indirect"]["control_us"],
        "train_us": {m: p["train_us"] for m, p in per.items()},
        "map": [cfg.ekm.rows, cfg.ekm.cols],
        "steps": steps,
        "bar": {"us_per_step_max": 30.0},
    }


def report(r: dict) -> str:
    return "\n".join([
        f"EKM {r['map'][0]}x{r['map'][1]}, {r['steps']:,} steps per method",
        f"winner search {r['winner_us']:.1f} us, control (Eq. 5) {r['control_us']:.1f} us, "
        f"training update {r['train_us']['indirect']:.1f} / {r['train_us']['direct']:.1f} us",
        f"per step (winner + training update): indirect {r['indirect_us']:.1f} us, "
        f"direct {r['direct_us']:.1f} us (bar: < {r['bar']['us_per_step_max']:.0f} us)",
    ])

