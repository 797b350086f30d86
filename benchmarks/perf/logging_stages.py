"""Where the training log's cost goes, stage by stage, and what is left without the SDK.

Issue 30's bar is a training log that adds <= 15 % to a training step, as ``hybridnav bench
train`` measures it (the median CPU-time ratio of interleaved pairs of 10,000-step runs).
This script measures the same ratio with parts of the logging path cut out, each in a fresh
process (``--stage``), so that the stages' costs can be read as differences:

- ``hooks``: the logger is attached, but its hooks return at once;
- ``capture``: ``RunLogger`` holds each logged step (``Recorder.step_holder``: one
  compiled call, ``_kernels.hold_step``), but a full batch is dropped (nothing encoded,
  nothing written); the ``/log`` events still go to the SDK;
- ``encode``: as ``capture``, and each batch is encoded (``_kernels.encode_steps``), then
  dropped;
- ``full``: the shipped path (what ``bench train`` measures);
- ``nosdk``: a what-if, not a writer: the shipped capture and encoding, and zstd level 1 on
  every MiB of the encoded steps, with no SDK call, no MCAP framing and no ``/log`` events.
  It bounds what a writer that keeps today's messages could reach without the SDK's
  per-message calls.

(Until the capture was compiled, a ``rows`` stage measured a leaner Python capture, one flat
tuple a step into an ``array('d')``: 25.4 against the shipped 27.0 %. The compiled capture
replaced both.)

    python benchmarks/perf/logging_stages.py [--pairs 12] [--steps 10000] [--stage S ...]

Prints one line a stage: the median unlogged and logged CPU time of a run and the median pair
ratio. The machine's noise between runs is several points; read differences of a few points
between stages with that in mind (run it twice).
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
STAGES = ("hooks", "capture", "encode", "full", "nosdk")


def _patch(stage: str) -> None:
    from hybridnav.experiments import logging as L
    from hybridnav.recording import _kernels as K
    from hybridnav.recording import writer as W

    if stage == "hooks":
        L.RunLogger.log_target_reaching = lambda *a: None
        L.RunLogger.target_ended = lambda *a: None
    elif stage in ("capture", "encode"):
        def write_steps(self):
            n = self._n
            if n and stage == "encode":
                K.encode_steps(self._rows[:n], self._vals[:n])
            for _, ch, msg, ns in self._typed:
                ch.log(msg.encode(), ns)
            self._n, self._typed = 0, []
        W.Recorder._write_steps = write_steps
    elif stage == "nosdk":  # encoded and compressed, never written; no /log
        import zstandard

        cctx, out = zstandard.ZstdCompressor(level=1), bytearray()

        def write_steps(self):
            n = self._n
            if n:
                out.extend(K.encode_steps(self._rows[:n], self._vals[:n])[0])
                if len(out) >= 1 << 20:
                    cctx.compress(bytes(out))
                    out.clear()
            self._n, self._typed = 0, []
        W.Recorder._write_steps = write_steps
        L.RunLogger.target_ended = lambda *a: None


def _measure(stage: str, pairs: int, steps: int, config: str) -> str:
    from hybridnav.experiments import protocols
    from hybridnav.experiments.config import load_experiment
    from hybridnav.experiments.logging import training_logger_factory

    if stage != "full":
        _patch(stage)
    cfg = load_experiment(config)
    cfg = dataclasses.replace(cfg, training=dataclasses.replace(cfg.training, steps=steps,
                                                                snapshot_every=steps))
    cpu = {False: [], True: []}
    ratios = []
    with tempfile.TemporaryDirectory(prefix="logging_stages_") as tmp:
        protocols.train(cfg, "indirect", 0, Path(tmp) / "warm", show_progress=False)
        for i in range(pairs):
            t = {}
            for logged in (False, True) if i % 2 == 0 else (True, False):
                f = training_logger_factory(Path(tmp) / f"p{i}.mcap", cfg, "indirect", 0) if logged else None
                c = time.process_time()
                protocols.train(cfg, "indirect", 0, Path(tmp) / f"r{i}{int(logged)}",
                                show_progress=False, logger_factory=f)
                t[logged] = time.process_time() - c
                cpu[logged].append(t[logged])
            ratios.append(t[True] / t[False] - 1.0)
    return (f"{stage:8s} unlogged {statistics.median(cpu[False]):.3f} s, logged "
            f"{statistics.median(cpu[True]):.3f} s: overhead {100 * statistics.median(ratios):.1f} % "
            f"(median of {pairs} pairs of {steps:,}-step runs)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--pairs", type=int, default=12)
    ap.add_argument("--steps", type=int, default=10_000)
    ap.add_argument("--config", default=str(ROOT / "configs" / "paper.yaml"))
    ap.add_argument("--stage", action="append", choices=STAGES)
    ap.add_argument("--one", choices=STAGES, help=argparse.SUPPRESS)  # a stage in this process
    a = ap.parse_args()
    if a.one:
        print(_measure(a.one, a.pairs, a.steps, a.config), flush=True)
        return
    stages = a.stage or STAGES
    for stage in stages:  # each in a fresh process: the patches do not mix
        subprocess.run([sys.executable, __file__, "--one", stage, "--pairs", str(a.pairs),
                        "--steps", str(a.steps), "--config", a.config], check=True)


if __name__ == "__main__":
    main()
