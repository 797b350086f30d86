"""What the training log's capture of a step costs inside a training run, piece by piece.

A what-if, not a writer: ``RunLogger.log_target_reaching`` is replaced in turn by hooks that
do part of the capture's work and hold nothing, and each variant's 10,000-step training run
is timed against an unlogged one, the variants alternating in one process (``/log`` events
off in every variant, so that only the step's capture differs):

- ``base``: the decimation counter only (the recorder still opens and closes its file);
- ``pyno``: the 14 values read from the architecture, the simulator and the EKM and handed
  to a Python function that does nothing;
- ``nb14``: the same values handed to the shipped compiled holder, ``_kernels.hold_step_m``,
  into scratch rows;
- ``nb3``: a compiled call with 3 arguments (the rows, an index, the winner).

    python benchmarks/perf/capture_whatif.py [--rounds 10] [--config configs/paper.yaml]

Prints each variant's median CPU time and its overhead over the unlogged run. (README.md,
under the cost table: the reads and the compiled call's arguments cost about 2.5 points each.)
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=10)
    ap.add_argument("--config", default=str(ROOT / "configs" / "paper.yaml"))
    a = ap.parse_args()

    import numpy as np
    from numba import njit

    from hybridnav.experiments import logging as L
    from hybridnav.experiments import protocols
    from hybridnav.experiments.config import load_experiment
    from hybridnav.recording import _kernels as K

    cfg = load_experiment(a.config)
    cfg = dataclasses.replace(cfg, training=dataclasses.replace(cfg.training, steps=10_000,
                                                                snapshot_every=10_000))

    @njit
    def three(vals, i, k):
        vals[i, 0] = k
        return False

    rows, vals = np.zeros((128, 4), np.int64), np.zeros((128, 19))

    def nothing(*args):
        return False

    def base(self, t, arch, target, applied):
        n = self._n_tr
        self._n_tr = n + 1

    def reads(callee):
        """A hook that reads the step's 14 values and hands them to ``callee``."""
        def hook(self, t, arch, target, applied):
            n = self._n_tr
            self._n_tr = n + 1
            if n % self.every:
                return
            sim, ekm = self.sim, arch.ekm
            callee(rows, vals, n & 127, t, sim.pose, arch.winner, 3, arch.u_p, arch.c_p, arch.c_o,
                   arch.c, sim.wheel_speeds, ekm.w, ekm.M)
        return hook

    def nb3(self, t, arch, target, applied):
        n = self._n_tr
        self._n_tr = n + 1
        if n % self.every:
            return
        three(vals, n & 127, arch.winner)

    variants = {"none": None, "base": base, "pyno": reads(nothing), "nb14": reads(K.hold_step_m), "nb3": nb3}
    L.RunLogger.target_ended = lambda *args: None
    cpu: dict[str, list[float]] = {v: [] for v in variants}
    with tempfile.TemporaryDirectory(prefix="capture_whatif_") as tmp:
        for r in range(a.rounds + 1):  # round 0 warms up (kernels loaded, files cached)
            for v in list(variants) if r % 2 == 0 else list(variants)[::-1]:
                hook = variants[v]
                if hook is not None:
                    L.RunLogger.log_target_reaching = hook
                factory = (L.training_logger_factory(Path(tmp) / "log.mcap", cfg, "indirect", 0)
                           if hook is not None else None)
                c = time.process_time()
                protocols.train(cfg, "indirect", 0, Path(tmp) / "run", show_progress=False,
                                logger_factory=factory)
                if r:
                    cpu[v].append(time.process_time() - c)
    none = statistics.median(cpu["none"])
    for v, times in cpu.items():
        med = statistics.median(times)
        print(f"{v:5s} {1e3 * med:7.1f} ms CPU  {100 * (med / none - 1):+5.1f} % "
              f"(median of {len(times)} runs of 10,000 steps)")


if __name__ == "__main__":
    main()
