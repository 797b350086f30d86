"""How the DWA baseline's objective weights were set (hybridnav/control/baselines.py).

The dynamic window approach scores each admissible command by w_heading × heading +
w_clearance × clearance + w_progress × progress (each normalised over the window); the
weights are controller parameters, not from the paper or Fox et al.'s robot. A few
settings are run on held-out variants of the three scenarios (noise seed 1000, not the
DAG's seed 0) and on the validation targets (seed 777, not the test's); the defaults are
the setting with the most variant successes, ties broken by fewer contacts. One CSV row per
setting and scenario, and one per setting for the validation test.

Recorded run (tune_dwa_results.csv beside this script, --variants 5, the speed-mode robot
of fb9045e): successes of 15 held-out variants (static / moving / changed): (0.3, 0.3, 1.0)
3/2/4, contacts 0.6 a run; (0.0, 0.3, 1.0) 1/2/3; (0.3, 0.0, 1.0) 0/0/0 (it stops short:
without clearance it noses into the inadmissible set); (0.8, 0.1, 1.0) 0/4/5, contacts 0.2
a run, validation E 0.84 mm (others 1.5 mm); (0.3, 1.0, 1.0) 0/0/5. Chosen: (0.8, 0.1, 1.0).

    python benchmarks/studies/dwa_tuning/tune_dwa.py --variants 5     # ~15 min on 2 free cores
    python benchmarks/studies/dwa_tuning/tune_dwa.py --variants 2 --out /tmp/dwa.csv  # a smoke run
"""

from __future__ import annotations

import argparse
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from tempfile import TemporaryDirectory

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # benchmarks/: studylib
from studylib import show, write_rows  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]
SETTINGS = [  # (w_heading, w_clearance, w_progress)
    (0.3, 0.3, 1.0),
    (0.0, 0.3, 1.0),
    (0.3, 0.0, 1.0),
    (0.8, 0.1, 1.0),
    (0.3, 1.0, 1.0),
]
SCENARIOS = ("static_obstacle", "moving_obstacle", "changed_environment")


def _dwa(cfg, w):
    from hybridnav.control.baselines import DynamicWindow
    from hybridnav.control.motion_model import MotionModel

    robot = cfg.load_robot()
    steps = round(cfg.architecture.avoidance_period_s / robot.physics_dt_s)
    return DynamicWindow(MotionModel.from_robot(robot), robot, cfg.architecture.beta, steps,
                         w_heading=w[0], w_clearance=w[1], w_progress=w[2])


def run_one(job):
    from hybridnav.analysis import metrics
    from hybridnav.experiments import protocols
    from hybridnav.experiments import scenarios as S
    from hybridnav.experiments.config import load_experiment

    w, name, n, seed = job
    cfg = load_experiment(ROOT / "configs" / "paper.yaml")
    dwa = _dwa(cfg, w)
    if name == "validation":
        s = metrics.summary(protocols.evaluate(cfg, dwa, cfg.validation, avoidance=dwa), [0.01])
        return {"w_heading": w[0], "w_clearance": w[1], "w_progress": w[2], "scenario": "validation_test",
                "runs": cfg.validation.n_targets, "success_rate": None, "contacts_mean": None,
                "path_efficiency_mean": None, "E_mm": s["E_m"] * 1000, "T_10mm": s["T_10mm"]}
    with TemporaryDirectory() as tmp:
        res = S.run_variants(cfg, name, dwa, n, seed=seed, out_dir=tmp, avoidance=dwa)
    runs = res["variants"]
    effs = [r["path_efficiency"] for r in runs if r["path_efficiency"] is not None]
    return {"w_heading": w[0], "w_clearance": w[1], "w_progress": w[2], "scenario": name, "runs": len(runs),
            "success_rate": res["success_rate"], "contacts_mean": statistics.mean(r["contacts"] for r in runs),
            "path_efficiency_mean": statistics.mean(effs) if effs else None, "E_mm": None, "T_10mm": None}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", type=int, default=5)
    ap.add_argument("--seed", type=int, default=1000, help="variant seed (held out: the DAG uses 0)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=str(Path(__file__).with_name("tune_dwa_results.csv")))
    a = ap.parse_args()
    jobs = [(w, name, a.variants, a.seed) for w in SETTINGS for name in (*SCENARIOS, "validation")]
    rows = []
    with ProcessPoolExecutor(a.jobs) as ex:
        for row in ex.map(run_one, jobs):
            show(row)
            rows.append(row)
    write_rows(rows, a.out)


if __name__ == "__main__":
    main()
