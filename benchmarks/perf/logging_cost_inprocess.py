"""The training logger's own CPU time, measured inside a logged training run.

Every call the training loop makes into the logger (``RunLogger``'s methods, which write
through the Recorder) is timed with this thread's CPU clock; the figure is that time over
the rest of the run's CPU time. Unlike ``hybridnav bench train`` (logged against unlogged
runs) it does not see the loop running slower around the logger (caches), but it does not
move when other processes load the machine either. The timer is not free (a
``time.thread_time()`` call costs microseconds on some machines): the wrapper's own cost is
calibrated on an empty function and taken off both sides (``overhead``; ``overhead_raw`` is
the figure without that correction, as this script printed before issue 30). It runs against whatever ``hybridnav``
the interpreter imports, so the same file measures an old and a new checkout:

    OLD/venv/bin/python benchmarks/perf/logging_cost_inprocess.py [--steps 10000] [--runs 3] \
        [--log-every N]
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def measure(steps: int, seed: int = 0, log_every: int | None = None) -> dict:
    from hybridnav.experiments import logging as L
    from hybridnav.experiments import protocols
    from hybridnav.experiments.config import load_experiment

    cfg = load_experiment(ROOT / "configs" / "paper.yaml")
    cfg = dataclasses.replace(cfg, training=dataclasses.replace(
        cfg.training, steps=steps, snapshot_every=steps,
        log_every=cfg.training.log_every if log_every is None else log_every))
    spent = [0.0]
    calls = [0]
    originals = {}
    for name in ("__init__", "close", "log_event", "log_world", "log_avoidance", "target_ended",
                 "log_target_reaching"):
        if not hasattr(L.RunLogger, name):
            continue
        originals[name] = fn = getattr(L.RunLogger, name)

        @functools.wraps(fn)
        def timed(*a, _fn=fn, **k):
            calls[0] += 1
            c = time.thread_time()
            try:
                return _fn(*a, **k)
            finally:
                spent[0] += time.thread_time() - c

        setattr(L.RunLogger, name, timed)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            log = Path(tmp) / "train.mcap"
            c0 = time.thread_time()
            protocols.train(cfg, "indirect", seed, Path(tmp) / "run", show_progress=False,
                            logger_factory=L.training_logger_factory(log, cfg, "indirect", seed))
            total = time.thread_time() - c0
            size = log.stat().st_size
    finally:
        for name, fn in originals.items():
            setattr(L.RunLogger, name, fn)
    inside, outside = timer_cost()
    n = calls[0]
    logger = spent[0] - n * inside
    rest = total - spent[0] - n * outside
    return {"logger_s": logger, "rest_s": rest, "calls": n,
            "timer_inside_us": 1e6 * inside, "timer_outside_us": 1e6 * outside,
            "overhead": logger / rest, "overhead_raw": spent[0] / (total - spent[0]),
            "us_per_step": 1e6 * logger / steps, "log_mb": size / 1e6}


def timer_cost(reps: int = 20_000) -> tuple[float, float]:
    """[s] per call of the timing wrapper around an empty function: the part its clock
    counts as the logger's (inside) and the rest it adds to the run (outside)."""
    spent = [0.0]

    def empty():
        return None

    def timed():
        c = time.thread_time()
        try:
            return empty()
        finally:
            spent[0] += time.thread_time() - c

    t0 = time.thread_time()
    for _ in range(reps):
        empty()
    plain = time.thread_time() - t0
    t0 = time.thread_time()
    for _ in range(reps):
        timed()
    wrapped = time.thread_time() - t0
    inside = spent[0] / reps
    return inside, max(0.0, (wrapped - plain) / reps - inside)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=10_000)
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--log-every", type=int, default=None,
                   help="training.log_every (default: configs/paper.yaml's)")
    a = p.parse_args(argv)
    import hybridnav

    runs = [measure(a.steps, log_every=a.log_every) for _ in range(a.runs)]
    out = {"hybridnav": str(Path(hybridnav.__file__).parent), "steps": a.steps,
           "overhead_median": statistics.median(r["overhead"] for r in runs),
           "overhead_raw_median": statistics.median(r["overhead_raw"] for r in runs),
           "us_per_step_median": statistics.median(r["us_per_step"] for r in runs), "runs": runs}
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
