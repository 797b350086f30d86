"""The moving-obstacle scenario with a circler that yields (issue 21, the maintainers'
question). A study on the DAG's own variants; it chooses nothing.

The paper claims Eq. 10 for "non-adversarial moving obstacles" (§2.5); the shipped Fig. 8
circler (configs/worlds/three_rooms.yaml) follows its circle whatever is in its way, and
most contacts of the exact controllers with it are ones it closed. Here the same 20
variants (the DAG's variant seed 0, so the rows at ``yield_m`` 0 are the DAG's own
numbers) run with the circler's ``yield_m`` set (:class:`hybridnav.core.world.MovingObstacle`:
it waits while the robot's body is nearer than that and ahead of it). The values:

- 0: as shipped (it never yields; must equal ``results/reference/baselines``);
- the silent range of the Khepera's IR (:func:`hybridnav.control.avoidance.silent_range_m`,
  46.3 mm): a second Khepera that stops as soon as its own sensors could see the robot;
- 0.01 m: one that stops only just short of touching.

Controllers: the proportional controller and the oracle (issue 21's bars), and the DAG's
seed-0 maps when their snapshots exist (``--models``). One row per controller and value,
appended to ``--out``.

    python benchmarks/studies/yielding_circler/yielding_circler.py
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # benchmarks/: studylib
from studylib import run_rows, variant_counts  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]
MODELS = [ROOT / "results" / "train" / m / "seed0" / "snap_100000.npz" for m in ("indirect", "direct")]


def yielding_world(cfg, yield_m: float):
    """The moving-obstacle scenario's world with every mover's ``yield_m`` set."""
    from hybridnav.experiments.scenarios import scenario_world

    w = scenario_world(cfg, "moving_obstacle")
    return dataclasses.replace(w, moving_obstacles=[dataclasses.replace(m, yield_m=yield_m)
                                                    for m in w.moving_obstacles])


def one(job) -> dict:
    config, controller, yield_m, n, variant_seed, tmp = job
    from hybridnav.experiments import scenarios as S
    from hybridnav.experiments.config import load_experiment

    t0 = time.process_time()
    cfg = load_experiment(config)
    if controller.endswith(".npz"):
        from hybridnav.control.ekm import EKM

        module, _ = EKM.load(controller)
        label = module.method
    else:
        from hybridnav.experiments.baselines import make_baseline

        module, _ = make_baseline(cfg, controller)
        label = controller
    res = S.run_variants(cfg, "moving_obstacle", module, n, seed=variant_seed,
                         world=yielding_world(cfg, yield_m), mcap=False,
                         out_dir=Path(tmp) / f"{label}_{yield_m:g}")
    counts = variant_counts(res)
    bodies = Counter(b for r in res["variants"] for b, k in (r["contacts_by_body"] or {}).items()
                     for _ in range(k))
    return {"controller": label, "yield_m": round(yield_m, 4), "variant_seed": variant_seed,
            "variants": n, "success_rate": counts["success_rate"], "contact_free": counts["contact_free"],
            "contacts_by_body": ";".join(f"{k}:{v}" for k, v in sorted(bodies.items())),
            "failures": counts["failures"], "failed": counts["failed"],
            "cpu_s": round(time.process_time() - t0, 1)}


def main(argv: list[str] | None = None) -> int:
    from hybridnav.control.avoidance import silent_range_m
    from hybridnav.experiments.config import load_experiment

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "paper.yaml"))
    ap.add_argument("--yield-m", type=float, nargs="*", default=None,
                    help="values of yield_m [m] (default: 0, the IR's silent range, 0.01)")
    ap.add_argument("--baselines", nargs="*", default=["proportional", "oracle"])
    ap.add_argument("--models", nargs="*", default=[str(m) for m in MODELS if m.is_file()],
                    help="EKM snapshots (default: the DAG's seed-0 maps, if results/ has them)")
    ap.add_argument("--variants", type=int, default=20)
    ap.add_argument("--variant-seed", type=int, default=0, help="0: the DAG's reported variants")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=str(Path(__file__).with_name("yielding_circler_results.csv")))
    a = ap.parse_args(argv)
    cfg = load_experiment(a.config)
    ys = a.yield_m if a.yield_m is not None else [0.0, silent_range_m(cfg.load_robot().ir), 0.01]
    if min(ys) < 0 or a.variants < 1:
        ap.error("--yield-m >= 0 and --variants >= 1")
    for m in a.models:
        if not Path(m).is_file():
            ap.error(f"--models: {m}: not found")
    jobs = [(a.config, c, y, a.variants, a.variant_seed) for y in ys for c in [*a.baselines, *a.models]]
    run_rows(one, jobs, a.out, a.jobs)
    return 0


if __name__ == "__main__":
    sys.exit(main())
