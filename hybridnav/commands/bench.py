"""hybridnav bench: performance figures of the simulator, a training trial and the EKM.

The measuring code lives in ``benchmarks/bench_{sim,train,ekm}.py`` of the source
checkout (outside the package: the bare PyBullet loop must not live in the package,
where only ``hybridnav/sim`` imports PyBullet). Benchmarks print figures; no test asserts
a timing.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

from hybridnav.commands.common import DEFAULT_CONFIG
from hybridnav.errors import UserError

HELP = "benchmarks: 'sim' (real-time factor vs a bare PyBullet loop), 'train', 'ekm'"

BENCH_DIR = Path(__file__).resolve().parents[2] / "benchmarks"
DEFAULT_WORLD = "configs/worlds/free.yaml"  # of the checkout, wherever bench runs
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
    t.add_argument("--json", action="store_true", help="print one JSON object")
    e = sub.add_parser("ekm", help="EKM winner search + training update: microseconds per step")
    e.add_argument("--config", default=None, help=f"experiment config (default {DEFAULT_CONFIG})")
    e.add_argument("--steps", type=int, default=20000, help="steps per method (default 20000)")
    e.add_argument("--json", action="store_true", help="print one JSON object")


def load_bench(name: str):
    """The module benchmarks/bench_<name>.py of the source checkout."""
    path = BENCH_DIR / f"bench_{name}.py"
    if not path.is_file():
        raise UserError(f"{path}: benchmark not found (bench needs the source checkout)")
    spec = importlib.util.spec_from_file_location(f"hybridnav_bench_{name}", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def run(args) -> int:
    mod = load_bench(args.bench)
    root = BENCH_DIR.parent
    if args.bench == "sim":
        r = mod.measure(args.world or root / DEFAULT_WORLD, args.robot or root / DEFAULT_ROBOT,
                        args.seconds)
    elif args.bench == "train":
        r = mod.measure(args.config or root / DEFAULT_CONFIG, args.steps, args.method)
    else:
        r = mod.measure(args.config or root / DEFAULT_CONFIG, args.steps)
    print(json.dumps(r) if args.json else mod.report(r))
    return 0
