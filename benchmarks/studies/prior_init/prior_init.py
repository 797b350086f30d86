"""Probe: does online training keep an accurate map accurate?

Builds an indirect EKM whose output weights M_i are fitted, neuron by neuron, to the
hand-written proportional controller of examples/proportional_controller.py (a least-
squares fit of Eq. 5's c = M_i u to the controller's commands around w_i; w_i on the
usual regular grid). Untrained, this map reaches the validation targets within a few mm.
It is then trained by the paper's rule (Eqs. 6-8, configs/paper.yaml as it is) and
tested on the validation targets at every snapshot. The map's initialisation is not the
paper's (a hand-set prior), so nothing here is a reproduction result or chosen from; it
asks whether the paper's training rule, on this robot, holds a good map or drifts away
from it (docs/findings.md, item 7).

    python benchmarks/studies/prior_init/prior_init.py           # ~2 min on 2 cores
    python benchmarks/studies/prior_init/prior_init.py --seeds 10 --robots sourced \
        --steps 20000 --out /tmp/p.csv
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from tempfile import TemporaryDirectory

import numpy as np

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT / "examples"))
sys.path.insert(0, str(ROOT / "benchmarks"))  # studylib
sys.path.insert(0, str(ROOT / "benchmarks" / "studies" / "ekm_search"))  # tune_ekm
from studylib import show, write_rows  # noqa: E402

ROBOTS = {"sourced": "robots/khepera.yaml", "position_mode": "robots/khepera_position_mode.yaml"}


def fitted_map(cfg, seed: int):
    """A fresh indirect EKM (seed's init) with each M_i fitted to the proportional
    controller at 40 points within ±0.15 rad, ±10 mm of w_i (uncapped commands)."""
    from proportional_controller import Proportional

    from hybridnav.architecture import run_parameters
    from hybridnav.experiments import protocols

    ekm = protocols.new_ekm(cfg, "indirect", seed)
    ctrl = Proportional(c_max=1e9, **run_parameters(cfg.architecture, cfg.load_robot()))
    rng = np.random.default_rng(0)
    sa, sd = 1.0 / cfg.ekm.alpha_scale_rad, 1.0 / cfg.ekm.d_scale_m
    for i, (a0, d0) in enumerate(ekm.w):
        a = a0 + rng.uniform(-0.15, 0.15, 40)
        d = np.maximum(1e-4, d0 + rng.uniform(-0.01, 0.01, 40))
        c = np.array([ctrl.control(ai, di)[0] for ai, di in zip(a, d, strict=True)])
        x, *_ = np.linalg.lstsq(np.column_stack([a * sa, d * sd]), c, rcond=None)
        ekm.M[i] = x.T  # c = M_i (alpha / alpha_scale, d / d_scale)
    return ekm


def run(args) -> list[dict]:
    robot, seed, steps, every = args
    from tune_ekm import load_with

    from hybridnav.analysis import metrics
    from hybridnav.control.ekm import EKM
    from hybridnav.experiments import protocols

    cfg = load_with(str(ROOT / "configs" / "paper.yaml"),
                    {"robot": ROBOTS[robot], "training.steps": steps, "training.snapshot_every": every})
    rows = []
    with TemporaryDirectory() as tmp:
        paths = protocols.train(cfg, "indirect", seed, tmp, show_progress=False,
                                initial=fitted_map(cfg, seed))
        for p in paths:
            ekm, _ = EKM.load(p)
            s = metrics.summary(protocols.evaluate(cfg, ekm, cfg.validation, seed=seed), [0.005, 0.01])
            rows.append({"robot": robot, "seed": seed, "step": int(p.stem.split("_")[1]),
                         "E_mm": round(s["E_m"] * 1e3, 2), "P5": round(s["P_5mm"], 2),
                         "P10": round(s["P_10mm"], 2), "T10": round(s["T_10mm"], 1),
                         "stopped": round(s["stopped_frac"], 2)})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[10, 11, 12, 13, 14])  # phase D/E's
    ap.add_argument("--robots", nargs="+", default=list(ROBOTS), choices=list(ROBOTS))
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--every", type=int, default=25_000)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=str(ROOT / "results" / "reference" / "prior_init.csv"))
    a = ap.parse_args()
    jobs = [(r, s, a.steps, min(a.every, a.steps)) for r in a.robots for s in a.seeds]
    rows = []
    with ProcessPoolExecutor(a.jobs) as ex:
        for part in ex.map(run, jobs):
            rows += part
            for r in part:
                show(r)
    write_rows(rows, a.out)


if __name__ == "__main__":
    main()
