"""Random search of the EKM hyper-parameters on the VALIDATION targets (recorded).

Draws N settings from the ranges below with a fixed search seed, trains both methods
(the same values) for each on a few seeds at a reduced length, scores them on the
validation set, and appends every row to tune_ekm_results.csv (beside this script) through
tune_ekm.py. Rerun: python benchmarks/studies/ekm_search/search_ekm.py --n 16 --steps 30000
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

import numpy as np

SPACE = {
    "ekm.sigma_start": ("log", 0.4, 1.5),
    "ekm.sigma_end": ("log", 0.15, 0.5),
    "ekm.eta_start": ("log", 0.1, 0.6),
    "ekm.eta_end": ("log", 0.003, 0.05),
    "ekm.gamma_d": ("log", 25.0, 800.0),
    "ekm.alpha_tolerance_rad": ("log", 0.01, 0.2),
    "ekm.init_output_std": ("lin", 1.0, 8.0),
    "ekm.learn_alpha_min_d_m": ("choice", [0.0, 0.002, 0.005]),
    "training.step_cap": ("choice", [15, 30, 60]),
    "training.train_target": ("choice", ["c_p", "executed"]),
}


def draw(rng: np.random.Generator) -> dict:
    out = {}
    for k, spec in SPACE.items():
        if spec[0] == "log":
            out[k] = round(float(np.exp(rng.uniform(np.log(spec[1]), np.log(spec[2])))), 4)
        elif spec[0] == "lin":
            out[k] = round(float(rng.uniform(spec[1], spec[2])), 3)
        else:
            out[k] = spec[1][int(rng.integers(len(spec[1])))]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=16)
    ap.add_argument("--steps", type=int, default=30000)
    ap.add_argument("--seeds", default="0 1")
    ap.add_argument("--search-seed", type=int, default=2002)
    ap.add_argument("--out", default="benchmarks/studies/ekm_search/tune_ekm_results.csv")
    a = ap.parse_args()
    rng = np.random.default_rng(a.search_seed)
    trials = [draw(rng) for _ in range(a.n)]
    cmd = [sys.executable, "benchmarks/studies/ekm_search/tune_ekm.py", "--steps", str(a.steps),
           "--seeds", *a.seeds.split(), "--out", a.out]
    for t in trials:
        cmd += ["--trial", json.dumps(t)]
    subprocess.run(cmd, check=True)


if __name__ == "__main__":
    main()
