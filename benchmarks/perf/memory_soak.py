"""Memory over long runs (issue 7, item 4): one long training trial and many scenario runs
in one process. Prints resident set sizes; asserts nothing (see docs/reliability.md).

    nice python benchmarks/perf/memory_soak.py                    # 100,000 steps, 1,000 scenarios
    python benchmarks/perf/memory_soak.py --steps 20000 --scenarios 100 --json

Training: ``protocols.train`` on the config (default configs/paper.yaml) with its
``training.steps`` replaced by ``--steps`` and snapshots every ``--every`` steps; the RSS
(VmRSS) and the peak (VmHWM) are read from /proc/self/status after each chunk (through the
progress-bar hook protocols.train calls after each chunk), so the numbers are of the real
trial loop, snapshots included. ``--mcap`` also logs the trial to MCAP.

Scenarios: ``run_scenario`` of ``--scenario`` (default static_obstacle) ``--scenarios``
times with one map (trained ``--map-steps`` steps), each writing its summary, trajectory,
events and MCAP log into the same directory; RSS every ``--report-every`` runs, and the
number of PyBullet clients still connected at the end (each run opens one, and must
disconnect it).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import resource
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def status_kb(key: str) -> int:
    """A field of /proc/self/status in kB (VmRSS: now, VmHWM: peak); getrusage elsewhere."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith(key + ":"):
                return int(line.split()[1])
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # kB on Linux: the peak


def mb(kb: int) -> float:
    return round(kb / 1024, 1)


class RSSBar:
    """Stands in for protocols.progress(): records the RSS after each training chunk."""

    def __init__(self, rows: list, t0: float):
        self.rows, self.done, self.t0 = rows, 0, t0

    def update(self, n: int) -> None:
        self.done += n
        self.rows.append({"step": self.done, "rss_mb": mb(status_kb("VmRSS")),
                          "peak_mb": mb(status_kb("VmHWM")), "wall_s": round(time.perf_counter() - self.t0, 1)})

    def close(self) -> None:
        pass


def soak_training(cfg, steps: int, every: int, method: str, seed: int, mcap: bool, work: Path) -> list[dict]:
    from hybridnav.experiments import protocols

    t = dataclasses.replace(cfg.training, steps=steps, snapshot_every=every)
    cfg = dataclasses.replace(cfg, training=t)
    rows = [{"step": 0, "rss_mb": mb(status_kb("VmRSS")), "peak_mb": mb(status_kb("VmHWM")), "wall_s": 0.0}]
    t0 = time.perf_counter()
    factory = None
    if mcap:
        from hybridnav.experiments.logging import training_logger_factory

        factory = training_logger_factory(work / "train.mcap", cfg, method, seed)
    original = protocols.progress
    protocols.progress = lambda total, desc, unit="step": RSSBar(rows, t0)
    try:
        protocols.train(cfg, method, seed, work / "train", logger_factory=factory, show_progress=True)
    finally:
        protocols.progress = original
    return rows


def connected_clients(upto: int) -> int:
    import pybullet as pb

    return sum(1 for i in range(upto) if pb.getConnectionInfo(physicsClientId=i)["isConnected"])


def soak_scenarios(cfg, name: str, n: int, map_steps: int, every: int, work: Path) -> dict:
    from hybridnav.control.ekm import EKM
    from hybridnav.experiments import protocols
    from hybridnav.experiments.scenarios import run_scenario, scenario_world

    t = dataclasses.replace(cfg.training, steps=map_steps, snapshot_every=map_steps)
    mcfg = dataclasses.replace(cfg, training=t)
    protocols.train(mcfg, "indirect", 0, work / "map", show_progress=False)
    ekm, _ = EKM.load(work / "map" / f"snap_{map_steps:06d}.npz")
    world = scenario_world(cfg, name)
    rows = []
    t0 = time.perf_counter()
    reasons: dict[str, int] = {}
    for i in range(1, n + 1):
        s = run_scenario(cfg, world, ekm, seed=i, out_dir=work / "scenario", name=name)
        reasons[s["end_reason"]] = reasons.get(s["end_reason"], 0) + 1
        if i == 1 or i % every == 0 or i == n:
            rows.append({"runs": i, "rss_mb": mb(status_kb("VmRSS")), "peak_mb": mb(status_kb("VmHWM")),
                         "wall_s": round(time.perf_counter() - t0, 1)})
    return {"rows": rows, "end_reasons": reasons, "pybullet_clients_connected": connected_clients(n + 16)}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--config", default=str(ROOT / "configs" / "paper.yaml"))
    p.add_argument("--steps", type=int, default=100_000, help="training steps (default 100000)")
    p.add_argument("--every", type=int, default=10_000, help="snapshot and RSS every N steps")
    p.add_argument("--method", default="indirect", choices=["indirect", "direct"])
    p.add_argument("--mcap", action="store_true", help="also log the training trial to MCAP")
    p.add_argument("--scenarios", type=int, default=1000, help="scenario runs (default 1000; 0: skip)")
    p.add_argument("--scenario", default="static_obstacle")
    p.add_argument("--map-steps", type=int, default=2000, help="training steps of the scenario map")
    p.add_argument("--report-every", type=int, default=100)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    args = p.parse_args(argv)

    from hybridnav.experiments.config import load_experiment

    cfg = load_experiment(args.config)
    out: dict = {"config": args.config, "python": sys.version.split()[0]}
    with tempfile.TemporaryDirectory(prefix="hybridnav-soak-") as tmp:
        work = Path(tmp)
        if args.steps:
            out["training"] = soak_training(cfg, args.steps, args.every, args.method, 0, args.mcap, work)
        if args.scenarios:
            out["scenarios"] = soak_scenarios(cfg, args.scenario, args.scenarios, args.map_steps,
                                              args.report_every, work)
    if args.json:
        print(json.dumps(out))
        return 0
    if "training" in out:
        rows = out["training"]
        print(f"training trial ({args.method}, {args.steps} steps{', MCAP log' if args.mcap else ''}):")
        print("   step   RSS MB  peak MB   wall s")
        for r in rows:
            print(f"{r['step']:>7} {r['rss_mb']:>8} {r['peak_mb']:>8} {r['wall_s']:>8}")
        first = next((r for r in rows if r["step"] >= args.every), rows[0])
        print(f"RSS growth from step {first['step']} to {rows[-1]['step']}: "
              f"{rows[-1]['rss_mb'] - first['rss_mb']:+.1f} MB (peak {first['peak_mb']} -> {rows[-1]['peak_mb']} MB)")
    if "scenarios" in out:
        sc = out["scenarios"]
        rows = sc["rows"]
        print(f"\n{args.scenarios} runs of {args.scenario} in one process (end reasons {sc['end_reasons']}):")
        print("   runs   RSS MB  peak MB   wall s")
        for r in rows:
            print(f"{r['runs']:>7} {r['rss_mb']:>8} {r['peak_mb']:>8} {r['wall_s']:>8}")
        base = rows[min(1, len(rows) - 1)]
        print(f"RSS growth from run {base['runs']} to {rows[-1]['runs']}: "
              f"{rows[-1]['rss_mb'] - base['rss_mb']:+.1f} MB; PyBullet clients still connected: "
              f"{sc['pybullet_clients_connected']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
