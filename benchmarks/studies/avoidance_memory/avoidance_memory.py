"""Would a memory in the avoidance module help the exact controllers? (issue 21, the
maintainers' question). Measured on VALIDATION scenario variants; chooses nothing.

The paper's avoidance is memoryless (Eq. 9, c_o = Z u_o, one set of weights, §2.4). The
kinematic oracle's remaining contacts come after an obstacle has left every sensor's
cone: it reverses in an arc, a rear sensor sees the box, the rear swings away, the box
passes into the blind rear quarter (120-150 degrees off the heading) and c_o falls
silent while the held arc swings the rear back into it. A memory would keep the last
strong avoidance command for a while after the readings fall silent:

    c_o(t) = Z u_o(t)                         if |Z u_o(t)| >= strong, or nothing is held
           = the last c_o with |c_o| >= strong   for ``hold`` ticks after it (0.128 s each)

(|.| the larger wheel's magnitude, in speed units). ``hold`` 0 is the shipped module.
This is a switch the paper rejects (a state that recognises "an obstacle was just
there"); it is measured only to answer whether allowing one would meet issue 21's bar.

Each candidate runs the seeded variants (``--variant-seed``, default 777, never the DAG's
0) of the three scenarios for the proportional controller and the oracle, and the noise
variants of the hand-written worlds of tests/worlds/ for the proportional one, and prints
one row per controller and scenario, appended to ``--out``.

    python benchmarks/studies/avoidance_memory/avoidance_memory.py --hold 0 2 4 8
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # benchmarks/: studylib
from studylib import run_rows, variant_counts  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]
SCENARIOS = ("static_obstacle", "moving_obstacle", "changed_environment")
WORLDS = sorted((ROOT / "tests" / "worlds").glob("*.yaml"))


def memory_avoidance(robot, hold: int, strong: float):
    """The robot's Avoidance (Eq. 9) with a memory of ``hold`` ticks for a c_o whose larger
    wheel is at least ``strong`` units (see the module docstring); ``hold`` 0: the module
    itself, unchanged."""
    from hybridnav.control.avoidance import Avoidance

    base = Avoidance.from_robot(robot)
    if hold <= 0:
        return base

    class Held(Avoidance):
        def __init__(self):
            super().__init__(base.Z, base.max_reading, base.threshold)
            self.reset()

        def reset(self):  # every run starts with nothing held (scenarios.simulate calls it)
            self.held = np.zeros(2)
            self.left = 0

        def __call__(self, readings):
            c = super().__call__(readings)
            if np.max(np.abs(c)) >= strong:
                self.held, self.left = c, hold
                return c
            if self.left > 0:
                self.left -= 1
                return self.held
            return c

    return Held()


def one(job) -> dict:
    config, controller, name, hold, strong, n, variant_seed, tmp = job
    from hybridnav.core.world import load_world
    from hybridnav.experiments import scenarios as S
    from hybridnav.experiments.baselines import make_baseline
    from hybridnav.experiments.config import load_experiment

    t0 = time.process_time()
    cfg = load_experiment(config)
    module, own = make_baseline(cfg, controller)
    if own is not None:
        raise SystemExit(f"{controller} has its own avoidance")
    world = load_world(name) if name.endswith(".yaml") else None
    res = S.run_variants(cfg, "custom" if world is not None else name, module, n, seed=variant_seed,
                         avoidance=memory_avoidance(cfg.load_robot(), hold, strong),
                         world=world, mcap=False,
                         out_dir=Path(tmp) / f"{controller}_h{hold}_{Path(name).stem}")
    return {"hold_ticks": hold, "strong_units": strong, "controller": controller,
            "scenario": Path(name).stem, "variant_seed": variant_seed, "variants": n,
            **variant_counts(res), "cpu_s": round(time.process_time() - t0, 1)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "paper.yaml"))
    ap.add_argument("--hold", type=int, nargs="+", default=[0, 2, 4, 8], help="ticks of 0.128 s")
    ap.add_argument("--strong", type=float, default=10.0, help="[speed units] a c_o worth remembering")
    ap.add_argument("--variants", type=int, default=20)
    ap.add_argument("--variant-seed", type=int, default=777)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=str(Path(__file__).with_name("avoidance_memory_results.csv")))
    a = ap.parse_args(argv)
    if a.variant_seed == 0:
        ap.error("--variant-seed 0 gives the DAG's reported variants: measure on others")
    if min(a.hold) < 0 or a.strong <= 0 or a.variants < 1:
        ap.error("--hold >= 0, --strong > 0 and --variants >= 1")
    jobs = [(a.config, c, s, h, a.strong, a.variants, a.variant_seed)
            for h in a.hold for c, s in [(c, s) for c in ("proportional", "oracle") for s in SCENARIOS]
            + [("proportional", str(w)) for w in WORLDS]]
    run_rows(one, jobs, a.out, a.jobs)
    return 0


if __name__ == "__main__":
    sys.exit(main())
