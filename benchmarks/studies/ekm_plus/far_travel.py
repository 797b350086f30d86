"""Where EKM+ loses T on the far travel (issue 27): a trace of the validation test.

Trains the indirect map of a setting (search.py's names) for one seed, runs the validation
test with every target-reaching tick recorded, and puts the greedy kinematic oracle's
command for the same input beside the map's (the oracle from rest: a diagnostic of the arc
it would choose, not a controller). For the far ticks (d > ``--far-m``) it prints:

- the bearing |alpha| at each target's first tick, and the ticks until |alpha| < 0.3 rad;
- how often Eq. 5 is realisable, and the share of ticks at the motor limit;
- the progress per tick (the drop of d) [mm], the map's and the oracle's predicted;
- the wheel-ratio curvature (r - l) / (|l| + |r|) of the map's and the oracle's commands,
  and their mean absolute difference;
- the winners' d_k.

    nice python benchmarks/studies/ekm_plus/far_travel.py --setting rls+tolerance+far_scale --seed 10
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from tempfile import TemporaryDirectory

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from search import ROOT, config, settings  # noqa: E402


class Recorder:
    """A target-reaching module: the map's control, with each tick's input and output kept."""

    def __init__(self, ekm):
        self.ekm, self.ticks = ekm, []

    def control(self, alpha: float, d: float):
        c, k = self.ekm.control(alpha, d)
        self.ticks.append((alpha, d, k, float(c[0]), float(c[1])))
        return c, k


def curvature(l, r):
    s = np.abs(l) + np.abs(r)
    return np.where(s > 0, (r - l) / np.where(s > 0, s, 1.0), 0.0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--setting", default="paper")
    ap.add_argument("--seed", type=int, default=10)
    ap.add_argument("--far-m", type=float, default=0.05)
    a = ap.parse_args(argv)
    named = settings()
    if a.setting not in named:
        ap.error(f"--setting: unknown {a.setting!r}")
    from hybridnav.control.ekm import EKM
    from hybridnav.experiments import protocols
    from hybridnav.experiments.baselines import make_baseline

    cfg = config(named[a.setting], ROOT / "configs" / "paper.yaml")
    with TemporaryDirectory() as tmp:
        ekm, _ = EKM.load(protocols.train(cfg, "indirect", a.seed, tmp, show_progress=False)[-1])
    rec = Recorder(ekm)
    df = protocols.evaluate(cfg, rec, cfg.validation, seed=a.seed)
    oracle, _ = make_baseline(cfg, "oracle")
    t = np.array(rec.ticks)
    alpha, d, k, cl, cr = t.T
    far = d > a.far_m
    oc = []
    for al, dd in zip(alpha[far], d[far], strict=True):
        oracle.reset()
        oc.append(oracle.control(float(al), float(dd))[0])
    oc = np.array(oc)
    # the first tick of each target: where d jumps up (a new target)
    starts = np.r_[0, np.nonzero(np.diff(d) > 0.02)[0] + 1]
    turn = []
    for s in starts:
        j = s
        while j < len(alpha) and abs(alpha[j]) >= 0.3 and d[j] > a.far_m:
            j += 1
        turn.append(j - s)
    progress = -np.diff(d)[far[:-1]]
    progress = progress[progress > -0.02]  # not across a target change
    c_star = ekm.c_star
    at_limit = np.maximum(np.abs(cl), np.abs(cr))[far] >= c_star * (1 - 1e-9)
    kappa_map, kappa_or = curvature(cl[far], cr[far]), curvature(oc[:, 0], oc[:, 1])
    big = np.abs(alpha[far]) > 0.3
    print(f"{a.setting} seed {a.seed}: {len(t)} ticks, {far.sum()} far (d > {a.far_m} m); "
          f"E {df.final_error_m.mean() * 1e3:.2f} mm")
    print(f"  first-tick |alpha|: mean {np.mean(np.abs(alpha[starts])):.2f} rad; ticks to "
          f"|alpha| < 0.3: mean {np.mean(turn):.2f}")
    print(f"  far ticks at the motor limit: {at_limit.mean():.2f}; progress per far tick "
          f"{np.mean(progress) * 1e3:.1f} mm (one step's reach ~160 mm)")
    print(f"  curvature (r-l)/(|l|+|r|), |alpha| > 0.3: map {np.mean(np.abs(kappa_map[big])):.2f}, "
          f"oracle {np.mean(np.abs(kappa_or[big])):.2f}, mean |diff| "
          f"{np.mean(np.abs(kappa_map - kappa_or)[big]):.2f}; |alpha| <= 0.3: map "
          f"{np.mean(np.abs(kappa_map[~big])):.2f}, oracle {np.mean(np.abs(kappa_or[~big])):.2f}")
    print(f"  far ticks' speed (|l|+|r|)/2: map {np.mean((np.abs(cl) + np.abs(cr))[far]) / 2:.1f}, "
          f"oracle {np.mean(np.abs(oc).sum(axis=1)) / 2:.1f} units")
    print(f"  winners' d_k on far ticks: median {np.median(ekm.w[k[far].astype(int), 1]) * 1e3:.0f} mm, "
          f"map's largest d_i {ekm.w[:, 1].max() * 1e3:.0f} mm")
    err = df.final_error_m.to_numpy() * 1e3
    print(f"  ends: median {np.median(err):.1f} mm, mean {err.mean():.2f} mm, > 5 mm: {(err > 5).sum()} "
          f"({', '.join(f'{e:.0f} mm {r}' for e, r in zip(err[err > 5], df.reason[err > 5], strict=True))})")
    zero = (cl == 0) & (cr == 0)
    print(f"  ticks with c_p = 0: {zero.sum()}, d there: median {np.median(d[zero]) * 1e3:.1f} mm; "
          f"won by a d_k = 0 neuron: {(ekm.w[k[zero].astype(int), 1] == 0).mean():.2f}")
    print(f"  ticks per metre of far travel: {far.sum() / max(1e-9, progress.sum()):.1f}"
          if math.isfinite(progress.sum()) else "")
    return 0


if __name__ == "__main__":
    sys.exit(main())
