"""Where the training log's cost goes, stage by stage, and what is left without the SDK.

Issue 30's bar is a training log that adds <= 15 % to a training step, as ``hybridnav bench
train`` measures it (the median CPU-time ratio of interleaved pairs of 10,000-step runs).
This script measures the same ratio with parts of the logging path cut out, each in a fresh
process (``--stage``), so that the stages' costs can be read as differences:

- ``hooks``: the logger is attached, but its hooks return at once;
- ``capture``: ``RunLogger`` builds each logged step's numbers and ``Recorder.training_step``
  holds them, but a full batch is dropped (nothing encoded, nothing written); the ``/log``
  events still go to the SDK;
- ``encode``: as ``capture``, and each batch is checked and encoded (``_kernels.encode_steps``),
  then dropped;
- ``full``: the shipped path (what ``bench train`` measures);
- ``rows``: a what-if of the shipped path with another capture: each logged step's numbers
  as one flat tuple (time, winner, layout, pose, the numbers) extended onto an
  ``array('d')``, a batch read with ``np.frombuffer``, then the shipped checks-free encoding
  and the SDK's calls (the same file, byte for byte: the script compares it with ``full``'s
  when both run);
- ``floor``: a what-if, not a writer: the leanest capture found (one flat tuple a step into an
  ``array('d')``), the compiled encoding, and zstd level 1 on every MiB of it, with no SDK
  call, no MCAP framing and no ``/log`` events. It bounds what any writer that keeps today's
  messages and takes its numbers from Python could reach.

    python benchmarks/perf/logging_stages.py [--pairs 12] [--steps 10000] [--stage S ...]

Prints one line a stage: the median unlogged and logged CPU time of a run and the median pair
ratio. The machine's noise between runs is several points; read differences of a few points
between stages with that in mind (run it twice).
"""

from __future__ import annotations

import argparse
import array
import dataclasses
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
STAGES = ("hooks", "capture", "encode", "full", "rows", "floor")


def _patch(stage: str) -> None:
    import numpy as np

    from hybridnav.experiments import logging as L
    from hybridnav.recording import _kernels as K
    from hybridnav.recording import writer as W

    if stage == "hooks":
        L.RunLogger.log_target_reaching = lambda *a: None
        L.RunLogger.target_ended = lambda *a: None
    elif stage in ("capture", "encode"):
        def write_steps(self):
            if self._ints and stage == "encode":
                K.encode_steps(*W._checked_rows(self._ints, self._flat))
            for _, ch, msg, ns in self._typed:
                ch.log(msg, ns)
            self._ints, self._flat, self._typed = [], [], []
        W.Recorder._write_steps = write_steps
    elif stage in ("rows", "floor"):  # one flat row of raw doubles a logged step
        pad, width = W._PAD, 3 + 3 + W._WIDTH

        def ltr(self, t, arch, target, applied):
            n = self._n_tr
            if n == 0:
                self.log_world(t, arch)
            self._n_tr = n + 1
            sim = self.sim
            if sim.contacts > self._contacts:
                self._contacts_since()
            if n % self.every:
                return
            ekm, k, rec = arch.ekm, arch.winner, self.rec
            if k >= 0:
                rec.held.extend((t, k, 3, *sim.pose, *arch.u_p, *arch.c_p.tolist(),
                                 *arch.c_o.tolist(), *arch.c.tolist(), *sim.wheel_speeds,
                                 *ekm.w[k].tolist(), *ekm.M[k].ravel().tolist()))
            else:
                rec.held.extend((t, -1, 0, *sim.pose, *arch.u_p, *arch.c_p.tolist(),
                                 *arch.c_o.tolist(), *arch.c.tolist(), *sim.wheel_speeds, *pad[10]))
            if len(rec.held) // width + len(rec._typed) >= W.STEP_BATCH:
                flush(rec)

        def held_steps(rec):
            """The rows held, as _kernels.encode_steps' arrays; the recorder holds none after."""
            v = np.frombuffer(rec.held, np.float64).reshape(-1, width)
            rec.held = array.array("d")
            ints = np.empty((len(v), 4), np.int64)
            ints[:, 0] = (v[:, 0] * 1e9 + 0.5).astype(np.int64)
            ints[:, 1], ints[:, 2], ints[:, 3] = 1, v[:, 1], v[:, 2]
            return ints, np.ascontiguousarray(v[:, 3:])

        init, log, close = W.Recorder.__init__, W.Recorder._log, W.Recorder.close

        def recorder_init(self, *a, **k):
            init(self, *a, **k)
            self.held = array.array("d")
        W.Recorder.__init__ = recorder_init
        L.RunLogger.log_target_reaching = ltr

        if stage == "rows":  # the shipped SDK calls, /log events held among the rows
            def flush(rec):
                typed, rec._typed = rec._typed, []
                rec._log_steps(*held_steps(rec), typed)

            def recorder_log(self, topic, msg, ns):
                if len(self.held):
                    self._typed.append((len(self.held) // width, self._channel(topic), msg.encode(), ns))
                    if len(self.held) // width + len(self._typed) >= self._batch:
                        flush(self)
                else:
                    log(self, topic, msg, ns)

            def recorder_close(self, success=True):
                if len(self.held):
                    flush(self)
                close(self, success)
            W.Recorder._log, W.Recorder.close = recorder_log, recorder_close
        else:  # floor: encoded and compressed, never written; no /log
            import zstandard

            cctx, out = zstandard.ZstdCompressor(level=1), bytearray()

            def flush(rec):
                out.extend(K.encode_steps(*held_steps(rec))[0])
                if len(out) >= 1 << 20:
                    cctx.compress(bytes(out))
                    out.clear()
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
        if stage in ("full", "rows"):  # the first pair's log, for the comparison in main()
            import shutil

            shutil.copy(Path(tmp) / "p0.mcap", Path(tempfile.gettempdir()) / f"logging_stages_{stage}.mcap")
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
    if {"full", "rows"} <= set(stages):
        logs = [Path(tempfile.gettempdir()) / f"logging_stages_{s}.mcap" for s in ("full", "rows")]
        same = logs[0].read_bytes() == logs[1].read_bytes()
        print(f"rows' log is {'byte for byte' if same else 'NOT'} the shipped path's")
        for p in logs:
            p.unlink()


if __name__ == "__main__":
    main()
