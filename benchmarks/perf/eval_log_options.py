"""What an evaluation job's MCAP log costs, and what leaner logs would cost (issue 19).

An evaluation (the DAG's evaluate job: a trial's 11 snapshots, 50 targets each) logged at
every avoidance tick (0.128 s) ``/tf``, ``/robot/pose`` and ``/sensors/ir``, and at every
target-reaching tick ``/controller``: three messages a tick, 143,000 ticks for the indirect
map's trial, 227,000 for the direct one's. The SDK costs about a microsecond and a half a
message before anything is built, so the log dominated the job. In a world without
obstacles the shipped evaluation log now keeps the target-reaching ticks only
(``default``; docs/foxglove.md). This measures, in one process after a warm-up, the CPU
time of the 11 tests without a log and with

- ``default``: the log as shipped (in the free world: ``/tf`` and ``/controller`` at every
  target-reaching tick);
- ``full``: every avoidance tick (``hybridnav evaluate --full-log``);
- ``no_pose``: without ``/robot/pose``, which repeats ``/tf``'s pose (the training log
  already leaves it out);
- ``no_background_ir``: without the scans in which no sensor sees anything (in the free
  world of the test, every scan: the background noise of the seed);
- ``lean``: both (still at every avoidance tick).

It changes nothing in the package: the leaner logs are RunLogger subclasses here.

    python benchmarks/perf/eval_log_options.py --snapshots DIR [--config configs/paper.yaml]
        [--repeats 2]
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

from hybridnav.control.ekm import EKM
from hybridnav.experiments import protocols
from hybridnav.experiments.config import load_experiment
from hybridnav.experiments.logging import RunLogger, evaluation_logger_factory

ROOT = Path(__file__).resolve().parents[2]


class _Lean(RunLogger):
    pose, background = True, True

    def log_avoidance(self, t, arch, readings, pose=None) -> None:
        sim = self.sim
        self._contacts_since()
        x, y, yaw = sim.pose if pose is None else pose
        self.rec.frame_transform_and_pose(t, x, y, yaw, pose=self.pose)
        if self.background or max(readings) > sim.robot.ir.background_max:
            ir = sim.robot.ir  # (the test's free world has no moving obstacles to log)
            ranges = [ir.distance_m(r) if r > ir.background_max else math.inf for r in readings]
            self.rec.laser_scan(t, ranges, self.angles, readings)



def variant(pose: bool, background: bool):
    return type("Variant", (_Lean,), {"pose": pose, "background": background})


def factory(kind, path, cfg, header, snapshot):
    if kind in ("default", "full"):
        return evaluation_logger_factory(path, cfg, header, snapshot,
                                         full=True if kind == "full" else None)
    cls = {"no_pose": variant(False, True), "no_background_ir": variant(True, False),
           "lean": variant(False, False)}[kind]
    base = evaluation_logger_factory(path, cfg, header, snapshot, full=True)

    def make(sim):
        logger = base(sim)
        logger.__class__ = cls
        return logger

    return make


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--snapshots", required=True, help="a trial's directory of snap_*.npz")
    p.add_argument("--config", default=str(ROOT / "configs" / "paper.yaml"))
    p.add_argument("--repeats", type=int, default=2)
    a = p.parse_args(argv)
    cfg = load_experiment(a.config)
    snaps = sorted(Path(a.snapshots).glob("snap_*.npz"))
    maps = [EKM.load(s) for s in snaps]
    protocols.evaluate(cfg, maps[-1][0])  # warm-up: the kernels' one-off load
    kinds = ["none", "default", "full", "no_pose", "no_background_ir", "lean"]
    best = dict.fromkeys(kinds, float("inf"))
    sizes = {}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(a.repeats):
            for kind in kinds:
                c = time.process_time()
                size = 0
                for s, (ekm, header) in zip(snaps, maps, strict=True):
                    path = Path(tmp) / f"{kind}_{s.stem}.mcap"
                    f = None if kind == "none" else factory(kind, path, cfg, header, s)
                    protocols.evaluate(cfg, ekm, logger_factory=f)
                    size += path.stat().st_size if path.exists() else 0
                best[kind] = min(best[kind], time.process_time() - c)
                sizes[kind] = size
    print(f"{len(snaps)} snapshots of {a.snapshots}, CPU time in-process, best of {a.repeats}")
    print(f"{'log':18s} {'CPU s':>7s} {'log s':>7s} {'log share':>10s} {'MB':>7s}")
    for kind in kinds:
        log = best[kind] - best["none"]
        print(f"{kind:18s} {best[kind]:7.2f} {log:7.2f} {100 * log / best[kind]:9.0f}% "
              f"{sizes[kind] / 1e6:7.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
