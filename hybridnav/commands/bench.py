"""hybridnav bench: performance figures of the simulator, a training trial and the EKM.

The measuring code lives beside what it measures: :mod:`hybridnav.sim.bench` (the robot
loop against a bare PyBullet loop; in ``sim/``, the only package that imports PyBullet),
:mod:`hybridnav.experiments.bench_train` and :mod:`hybridnav.experiments.bench_ekm`, so
the command works from any installation. The studies and before/after comparisons that
rerun old revisions stay scripts in ``benchmarks/studies/`` and ``benchmarks/perf/``, which
import the package. Benchmarks print figures; no test asserts a timing.
"""

from __future__ import annotations

import json

from hybridnav.commands.common import DEFAULT_CONFIG

HELP = "benchmarks: 'sim' (real-time factor vs a bare PyBullet loop), 'train', 'ekm'"

DEFAULT_WORLD = "configs/worlds/free.yaml"  # relative to the working directory, as DEFAULT_CONFIG
DEFAULT_ROBOT = "configs/robots/khepera.yaml"


def configure(p) -> None:
    sub = p.add_subparsers(dest="bench", metavar="BENCH", required=True)
    s = sub.add_parser("sim", help="robot loop vs bare PyBullet loop: real-time factors and ratio")
    s.add_argument("--world", default=None, help=f"world file (default {DEFAULT_WORLD})")
    s.add_argument("--robot", default=None, help=f"robot file (default {DEFAULT_ROBOT})")
    s.add_argument("--seconds", type=float, default=1024.0,
                   help="simulated seconds per loop (default 1024)")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    t = sub.add_parser("train", help="a training trial plus the test of each snapshot: wall time")
    t.add_argument("--config", default=None, help=f"experiment config (default {DEFAULT_CONFIG})")
    t.add_argument("--steps", type=int, default=None, help="training steps (default the config's)")
    t.add_argument("--method", default="indirect", choices=["indirect", "direct"])
    t.add_argument("--pairs", type=int, default=8,
                   help="interleaved pairs of 10,000-step runs for the logging overhead (default 8, "
                        "the figure issue 30's bar reads; more pairs, a tighter median)")
    t.add_argument("--json", action="store_true", help="print one JSON object")
    e = sub.add_parser("ekm", help="EKM winner search + training update: microseconds per step")
    e.add_argument("--config", default=None, help=f"experiment config (default {DEFAULT_CONFIG})")
    e.add_argument("--steps", type=int, default=20000, help="steps per method (default 20000)")
    e.add_argument("--json", action="store_true", help="print one JSON object")


def run(args) -> int:
    if args.bench == "sim":
        from hybridnav.sim import bench as mod

        r = mod.measure(args.world or DEFAULT_WORLD, args.robot or DEFAULT_ROBOT, args.seconds)
    elif args.bench == "train":
        from hybridnav.experiments import bench_train as mod

        r = mod.measure(args.config or DEFAULT_CONFIG, args.steps, args.method, pairs=args.pairs)
    else:
        from hybridnav.experiments import bench_ekm as mod

        r = mod.measure(args.config or DEFAULT_CONFIG, args.steps)
    print(json.dumps(r) if args.json else mod.report(r))
    return 0
