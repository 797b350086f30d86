"""Choose the avoidance matrix Z on VALIDATION scenario variants (issue 12 item 6; issue 21).

Z (Eq. 9, ``avoidance_Z`` in the robot file) is a controller parameter. Its shape is
reasoned in configs/robots/khepera.yaml: the paper's forward connections (front sensors
on one side to the opposite motor, large negative; the rest small positive) and their
mirror image for the two rear sensors (rear sensor on one side to the opposite motor,
large positive: a rear obstacle brakes backward travel and swings the rear away). What is
chosen here is the size of the large weights, among candidates written before the search:

- ``--z-scales``: the large negative (front, crossed) weights of the Z shipped before
  issue 21 (``BASE_Z``: -160, -120) times this;
- ``--rear``: the rear crossed weight, as a number or as a mirror rule (``axial`` and
  ``side`` scaled like the front weights): ``small`` (+4: the paper's "others small positive" read literally), ``axial``
  (+160: the mirror of the 10-degree sensor, the front sensor nearest the axis that the
  rear pair looks along) or ``side`` (+280: the mirror of both front sensors of that side,
  10 and 45 degrees, as the one rear sensor of a side stands in for both).

Each candidate runs the three scenarios' seeded variants with generator seed
``--variant-seed`` (default 777, not the DAG's seed 0, whose variants are reported) for
each controller of ``--baselines`` (registered baselines with the robot's Braitenberg
avoidance, default proportional and oracle: the accurate controllers of issue 21's bars)
and each map of ``--models`` (maps of validation seeds, never one the DAG reports), and
the noise variants (same seed) of each world of ``--worlds`` (default the hand-written
worlds of tests/worlds/: narrow doorways, wall ends, unknown obstacles, gates; their tests
count seed 0) for each of ``--world-baselines`` (default proportional, the controller
their bars are for), and appends one row per candidate, controller and run to ``--out``
(``choose_z_rear_results.csv`` beside this script; the first search, which scaled the
front weights for EKM maps with the planner of the time, is ``choose_z_results.csv``).
The rule (issue 21): the candidate with the highest *lowest* success rate over the
baselines and scenarios and worlds (the bars hold per scenario), ties by the mean over
them, then the smaller weights. EKM maps are reported beside and do not vote.

    python benchmarks/studies/avoidance_weights/choose_z.py --z-scales 1 2 \
        --rear small axial side --variants 20
    python benchmarks/studies/avoidance_weights/choose_z.py --models /tmp/m13/snap_100000.npz \
        --z-scales 1 --rear side
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections import Counter, defaultdict
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from tempfile import TemporaryDirectory

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # benchmarks/: studylib
from studylib import append_rows, show  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]
SCENARIOS = ("static_obstacle", "moving_obstacle", "changed_environment")
WORLDS = sorted((ROOT / "tests" / "worlds").glob("*.yaml"))  # narrow doorways, wall ends, ...
REAR = {"small": 4.0, "axial": 160.0, "side": 280.0}  # at z_scale 1
REAR_LEFT, REAR_RIGHT = 7, 6  # sensor indices (configs/robots/khepera.yaml: -158, 158 deg)


#: the Z shipped before issue 21 (4x the first hand-set crossed weights -40, -30), the base
#: the candidates scale: front crossed -160 (10 deg), -120 (45 deg), the rest +4
BASE_Z = ((4, 4, 4, -160, -120, 4, 4, 4), (4, -120, -160, 4, 4, 4, 4, 4))


def candidate_z(z_scale: float, rear: str):
    """BASE_Z with its large negative weights x z_scale and the rear crossed weights set
    by ``rear`` (a REAR rule scaled by z_scale, or a number as given)."""
    import numpy as np

    Z = np.array(BASE_Z, dtype=float)
    Z = np.where(Z < 0, Z * z_scale, Z)
    if rear == "small":
        w = REAR["small"]  # the small positive weights are not scaled
    else:
        w = REAR[rear] * z_scale if rear in REAR else float(rear)
    Z[0, REAR_RIGHT] = w  # rear-right sensor -> left motor
    Z[1, REAR_LEFT] = w  # rear-left sensor -> right motor
    return Z


def one(args) -> dict:
    phase, config, controller, z_scale, rear, name, n, variant_seed, tmp = args
    from hybridnav.control.avoidance import Avoidance
    from hybridnav.core.world import load_world
    from hybridnav.experiments import scenarios as S
    from hybridnav.experiments.config import load_experiment

    t0 = time.process_time()
    cfg = load_experiment(config)
    robot = cfg.load_robot()
    if controller.endswith(".npz"):
        from hybridnav.control.ekm import EKM

        module, header = EKM.load(controller)
        label, seed = module.method, header.get("meta", {}).get("seed")
    else:
        from hybridnav.experiments.baselines import make_baseline

        module, own = make_baseline(cfg, controller)
        if own is not None:
            raise SystemExit(f"--baselines: {controller} has its own avoidance (no Z to choose)")
        label, seed = controller, None
    Z = candidate_z(z_scale, rear)
    avoid = Avoidance(Z, robot.ir.max_reading, robot.ir.background_max)
    world = load_world(name) if name.endswith(".yaml") else None  # a world file: noise variants
    res = S.run_variants(cfg, "custom" if world is not None else name, module, n, seed=variant_seed,
                         avoidance=avoid, world=world, mcap=False,
                         out_dir=Path(tmp) / f"{Path(controller).stem}_z{z_scale:g}_{rear}_{Path(name).stem}")
    runs = res["variants"]
    causes = Counter(r["failure"] for r in runs if not r["success"])
    return {
        "phase": phase, "config": str(config), "controller": label, "model": controller if controller.endswith(".npz") else "",
        "train_seed": seed, "variant_seed": variant_seed, "z_scale": z_scale, "rear": rear,
        "front_10deg_weight": float(Z[0, 3]), "front_45deg_weight": float(Z[0, 4]),
        "rear_weight": float(Z[0, REAR_RIGHT]), "scenario": Path(name).stem, "variants": n,
        "success_rate": res["success_rate"],
        "all_checkpoints": sum(all(r["checkpoints_reached"]) for r in runs),
        "stopped_at_goal": sum(bool(r["stopped_at_goal"]) for r in runs),
        "contact_free": sum(r["contacts"] == 0 for r in runs),
        "failures": ";".join(f"{k}:{v}" for k, v in sorted(causes.items())),
        "cpu_s": round(time.process_time() - t0, 1),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "paper.yaml"))
    ap.add_argument("--baselines", nargs="*", default=["proportional", "oracle"])
    ap.add_argument("--models", nargs="*", default=[], help="EKM snapshots of validation seeds (reported)")
    ap.add_argument("--z-scales", type=float, nargs="+", default=[1.0, 2.0])
    ap.add_argument("--rear", nargs="+", default=["small", "axial", "side"],
                    help=f"rear crossed weight: {', '.join(REAR)} or a number")
    ap.add_argument("--variants", type=int, default=20)
    ap.add_argument("--variant-seed", type=int, default=777)
    ap.add_argument("--scenarios", nargs="+", default=list(SCENARIOS), choices=SCENARIOS)
    ap.add_argument("--worlds", nargs="*", default=[str(p) for p in WORLDS],
                    help="world files run with --world-baselines (noise variants; default: the "
                         "hand-written test worlds)")
    ap.add_argument("--world-baselines", nargs="*", default=["proportional"])
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--phase", default="3", help="the search phase, written in each row")
    ap.add_argument("--out", default=str(Path(__file__).with_name("choose_z_rear_results.csv")))
    a = ap.parse_args()
    if a.variant_seed == 0:
        ap.error("--variant-seed 0 gives the DAG's reported variants: choose on others")
    for m in a.models:
        if not Path(m).is_file():
            ap.error(f"--models: {m}: not found")
    for r in a.rear:
        if r not in REAR:
            try:
                float(r)
            except ValueError:
                ap.error(f"--rear: {r!r} (allowed: {', '.join(REAR)} or a number)")

    controllers = list(a.baselines) + list(a.models)
    for w in a.worlds:
        if not Path(w).is_file():
            ap.error(f"--worlds: {w}: not found")
    jobs = [(a.phase, a.config, c, z, r, s, a.variants, a.variant_seed)
            for z in a.z_scales for r in a.rear
            for c, s in [(c, s) for c in controllers for s in a.scenarios]
            + [(c, w) for c in a.world_baselines for w in a.worlds]]
    votes: dict[tuple, list[float]] = defaultdict(list)
    with TemporaryDirectory() as tmp, ProcessPoolExecutor(a.jobs) as ex:
        for row in append_rows(ex.map(one, [(*j, tmp) for j in jobs]), a.out):
            show(row)
            if not row["model"]:
                votes[(row["z_scale"], row["rear"], row["rear_weight"])].append(row["success_rate"])
    if not votes:
        return
    print("\nz_scale rear (weight)    lowest  mean   (baselines x scenarios)")
    for key in sorted(votes):
        print(f"{key[0]:7g} {key[1]:>6} ({key[2]:g})  {min(votes[key]):.2f}  {statistics.mean(votes[key]):.3f}")
    best = max(sorted(votes, key=lambda k: (k[0], k[2])),
               key=lambda k: (min(votes[k]), statistics.mean(votes[k])))
    print(f"chosen: z_scale {best[0]:g}, rear {best[1]} ({best[2]:g})")


if __name__ == "__main__":
    main()
