"""Scenario sensitivity study: why do the §3.2 scenarios fail their variant bar?

Issue 4's bar is >= 90 % success over 20 seeded variants of each scenario, where success
means every checkpoint within 5 mm, a stop at the goal, and no contact. This study splits
the failures into those three causes, for the seed-0 indirect map trained at paper scale:

- with the sourced robot (configs/robots/khepera.yaml, speed mode), the same robot with the
  position-mode ramp (configs/robots/khepera_position_mode.yaml) and with an ideal motor
  (no lag, no wheel noise: configs/robots/khepera_ideal_motor.yaml), the study robots of
  benchmarks/studies/motor_sensitivity/sensitivity_motor.sh; each robot gets its own map,
  trained with configs/paper.yaml unchanged;
- with the avoidance matrix Z as shipped and with its large negative (forward, crossed)
  weights scaled by each factor of --z-scales;
- with the EKM and, as a control, with the hand-written proportional controller of
  examples/proportional_controller.py (not the paper's; no training) in its place.

It chooses nothing: the reproduction keeps the sourced robot, the shipped Z and the EKM.
The variants are the DAG's (noise seed 0). Output: one CSV row per controller, robot,
Z scale and scenario.

    python benchmarks/studies/scenario_sensitivity/scenario_sensitivity.py  # ~1.5 min, 2 cores
    python benchmarks/studies/scenario_sensitivity/scenario_sensitivity.py --steps 2000 \
        --variants 2 --z-scales 1 3 --out /tmp/smoke.csv             # a smoke run, seconds

``--count DIR ...`` runs nothing: it counts the failures by cause of every variants.json
under the directories (e.g. ``results/scenarios`` and ``results/baselines/scenarios``
after ``snakemake -j2 baselines``), one row per controller and scenario: the first cause
of each failed variant (``failure`` of its summary; for runs written before that field,
:func:`hybridnav.experiments.scenarios.failure_analysis` of its files), every cause
counted once per run it occurs in, contacts by direction of travel, and contacts by where
on the body they happened (``contacts_by_bearing``: the touched point's bearing from the
heading, |b| < 60 front, 60-120 side, 120-150 the rear quarter that no IR cone covers,
150-180 rear; from the variant's world, the touched body's nearest point or the moving
obstacle's centre at the contact's time), and contacts by who closed the gap
(``contacts_by_closer``, :func:`contact_closer`: the robot, or a moving obstacle that
closed faster than the robot did); ``failed_only_by_obstacles_closing`` counts
the runs that failed by contacts alone, each of them one that the obstacle closed faster.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from tempfile import TemporaryDirectory

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # benchmarks/: studylib
from studylib import show, write_rows  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]
CONTROLLERS = ("ekm", "proportional")
CONFIG = ROOT / "configs" / "paper.yaml"
ROBOTS = {"sourced": ROOT / "configs" / "robots" / "khepera.yaml",
          "position_mode": ROOT / "configs" / "robots" / "khepera_position_mode.yaml",
          "ideal_motor": ROOT / "configs" / "robots" / "khepera_ideal_motor.yaml"}
SCENARIOS = ("static_obstacle", "moving_obstacle", "changed_environment")


def config(robot_path: Path, steps: int | None = None):
    from hybridnav.experiments.config import load_experiment

    cfg = load_experiment(CONFIG)
    if steps is not None:  # a smoke run: fewer training steps, one snapshot
        cfg = dataclasses.replace(cfg, training=dataclasses.replace(
            cfg.training, steps=steps, snapshot_every=steps))
    return dataclasses.replace(cfg, robot=str(robot_path))


def train(args) -> str:
    robot, steps, tmp = args
    from hybridnav.experiments import protocols

    paths = protocols.train(config(ROBOTS[robot], steps), "indirect", 0, Path(tmp) / robot,
                            show_progress=False)
    return str(paths[-1])


def controller(kind: str, model: str, cfg):
    if kind == "ekm":
        from hybridnav.control.ekm import EKM

        return EKM.load(model)[0]
    import sys

    sys.path.insert(0, str(ROOT / "examples"))
    from proportional_controller import Proportional

    from hybridnav.architecture import run_parameters

    return Proportional(**run_parameters(cfg.architecture, cfg.load_robot()))


def scenario(args) -> dict:
    kind, robot, z_scale, name, model, n, tmp = args
    from hybridnav.experiments import scenarios as S

    t0 = time.perf_counter()
    from hybridnav.control.avoidance import Avoidance

    cfg = config(ROBOTS[robot])
    avoid = Avoidance.from_robot(cfg.load_robot(), negative_scale=z_scale)
    res = S.run_variants(cfg, name, controller(kind, model, cfg), n, seed=0, avoidance=avoid,
                         out_dir=Path(tmp) / "runs" / f"{kind}_{robot}_z{z_scale:g}_{name}")
    runs = res["variants"]
    bodies: Counter = Counter()
    for r in runs:
        bodies.update(r["contacts_by_body"] or {})
    closest = [d for r in runs for d in r["checkpoint_distances_m"] if d is not None]
    return {
        "controller": kind, "robot": robot, "z_scale": z_scale, "scenario": name, "variants": n,
        "success_rate": res["success_rate"],
        "all_checkpoints_within_5mm": sum(all(r["checkpoints_reached"]) for r in runs),
        "checkpoints_within_5mm_frac": round(
            sum(sum(r["checkpoints_reached"]) for r in runs)
            / max(1, sum(len(r["checkpoints_reached"]) for r in runs)), 3),
        "median_closest_mm": round(statistics.median(closest) * 1e3, 1) if closest else None,
        "stopped_at_goal": sum(bool(r["stopped_at_goal"]) for r in runs),
        "contact_free": sum(r["contacts"] == 0 for r in runs),
        "contacts_by_body": json.dumps(dict(sorted(bodies.items()))),
        "wall_s": round(time.perf_counter() - t0, 1),
    }


def contact_zone(world: dict, cause: dict, theta: float, traj=None) -> str:
    """Where on the robot a contact cause happened: the bearing zone (module docstring) of
    the touched point from the robot's heading ``theta`` [rad] at the contact (``traj``, the
    run's trajectory, places a yielding mover)."""
    import math

    from shapely.geometry import Point

    from hybridnav.core.config import from_dict
    from hybridnav.core.world import WorldConfig
    from hybridnav.figures.common import mover_xy_at
    from hybridnav.planning.cells import obstacles

    w = from_dict(WorldConfig, world, "run_setup.world: ")
    x, y, body = cause["x"], cause["y"], cause.get("body")
    movers = {m.name: m for m in w.moving_obstacles}
    if body in movers:
        px, py = mover_xy_at(movers[body], cause["t_s"], traj)
    else:
        polys = dict(obstacles(w, closed_doors=[d.name for d in w.doors], include_unknown=True))
        if body not in polys:
            return "?"
        from shapely.ops import nearest_points

        q = nearest_points(polys[body], Point(x, y))[0]
        px, py = q.x, q.y
    b = abs((math.degrees(math.atan2(py - y, px - x) - theta) + 180.0) % 360.0 - 180.0)
    return "front" if b < 60 else "side" if b <= 120 else "rear_quarter" if b < 150 else "rear"


# Who closed the gap at a contact: the DAG's own measure now (issue 28's at-fault rule),
# hybridnav.analysis.contacts.closer, over the 0.128 s before the contact.
from hybridnav.analysis.contacts import closer as contact_closer  # noqa: E402


def count(dirs: list[str]) -> list[dict]:
    """Failure counts of every variants.json under ``dirs`` (see the module docstring)."""
    import pandas as pd

    from hybridnav.experiments.scenarios import failure_analysis

    rows = []
    for root in dirs:
        for f in sorted(Path(root).rglob("variants.json")):
            res = json.loads(f.read_text())
            first: Counter = Counter()
            anywhere: Counter = Counter()
            travel: Counter = Counter()
            zones: Counter = Counter()
            closers: Counter = Counter()
            only_obstacles = 0  # failed by contact alone, every contact an obstacle's doing
            for v in res["variants"]:
                if "failure_causes" in v:
                    fa = {"failure": v["failure"], "failure_causes": v["failure_causes"]}
                else:  # an older run: from its files
                    d = f.parent / f"variant_{v['variant']:03d}"
                    ev = json.loads((d / "events.json").read_text()) if (d / "events.json").is_file() else []
                    traj = pd.read_parquet(d / "trajectory.parquet") if (d / "trajectory.parquet").is_file() else None
                    fa = failure_analysis(v, ev, traj)
                if fa["failure"]:
                    first[fa["failure"]] += 1
                anywhere.update({c["kind"] for c in fa["failure_causes"]})
                travel.update(c.get("travel", "?") for c in fa["failure_causes"] if c["kind"] == "contact")
                d = f.parent / f"variant_{v['variant']:03d}"
                world = (v.get("run_setup") or {}).get("world")
                hits = [c for c in fa["failure_causes"] if c["kind"] == "contact" and "x" in c]
                if hits and world and (d / "trajectory.parquet").is_file():
                    traj = pd.read_parquet(d / "trajectory.parquet")
                    movers = {m["name"] for m in world.get("moving_obstacles", [])}
                    who = []
                    for c in hits:
                        k = int((traj["t_s"] - c["t_s"]).abs().idxmin())
                        zones[contact_zone(world, c, float(traj["theta"][k]), traj)] += 1
                        who.append(contact_closer(traj, c["t_s"], c.get("body"), movers))
                    closers.update(who)
                    kinds = {c["kind"] for c in fa["failure_causes"]}
                    if kinds == {"contact"} and set(who) == {"obstacle"}:
                        only_obstacles += 1
            method = (res["variants"][0].get("model") or {}).get("method", "?") if res["variants"] else "?"
            rows.append({"dir": str(f.parent), "controller": method, "scenario": res["scenario"],
                         "variants": res["n"], "success": sum(v["success"] for v in res["variants"]),
                         "contact_free": sum(v["contacts"] == 0 for v in res["variants"]),
                         "first_cause": json.dumps(dict(sorted(first.items()))),
                         "runs_with_cause": json.dumps(dict(sorted(anywhere.items()))),
                         "contacts_by_travel": json.dumps(dict(sorted(travel.items()))),
                         "contacts_by_bearing": json.dumps(dict(sorted(zones.items()))),
                         "contacts_by_closer": json.dumps(dict(sorted(closers.items()))),
                         "failed_only_by_obstacles_closing": only_obstacles})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", nargs="+", metavar="DIR", help="count failures of existing runs only")
    ap.add_argument("--variants", type=int, default=20)
    ap.add_argument("--z-scales", type=float, nargs="+", default=[1, 3, 6])
    ap.add_argument("--robots", nargs="+", default=list(ROBOTS), choices=list(ROBOTS))
    ap.add_argument("--controllers", nargs="+", default=list(CONTROLLERS), choices=CONTROLLERS)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--steps", type=int, default=None,
                    help="training steps (default: the config's, paper scale)")
    ap.add_argument("--out", default=str(ROOT / "results" / "reference" / "scenario_sensitivity.csv"))
    a = ap.parse_args()
    out = Path(a.out)
    if a.count:
        rows = count(a.count)
        for row in rows:
            show(row)
        if rows and a.out != ap.get_default("out"):
            write_rows(rows, out)
        return
    with TemporaryDirectory() as tmp, ProcessPoolExecutor(a.jobs) as ex:
        models = (dict(zip(a.robots, ex.map(train, [(r, a.steps, tmp) for r in a.robots]), strict=True))
                  if "ekm" in a.controllers else {})
        jobs = [(k, r, z, s, models.get(r, ""), a.variants, tmp)
                for k in a.controllers for r in a.robots for z in a.z_scales for s in SCENARIOS]
        rows = []
        for row in ex.map(scenario, jobs):
            rows.append(row)
            show(row)
    write_rows(rows, out)


if __name__ == "__main__":
    main()
