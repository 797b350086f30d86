"""Search phase T (benchmarks/studies/ekm_search/tune_ekm_results.md): Eq. 7 minimised by
another step than Eq. 8's gradient descent, for the indirect map, on the VALIDATION targets.

Eq. 7 is the error e = 1/2 G(k, i) |c_p - M_i v|² that each neuron's M_i minimises; Eq. 8
takes one gradient step of the shared rate eta. The rules here minimise the same error
with another step, written as a numpy wrapper around ``EKM.train`` (as
benchmarks/studies/ideal_map/neuron_diagnostic.py records the training): Eq. 6 moves the
w_i exactly as the EKM does (eta G (v - w_i)); only the M_i update differs.

- ``rls``: recursive least squares per neuron. Neuron i keeps P_i, the inverse of its
  weighted input covariance (``--p0`` x I at the start); a sample of weight g = G(k, i)
  moves M_i to the exact minimiser of the sum of Eq. 7 over its samples so far, older
  ones discounted by lam = 1 - (1 - ``--lam``) g per update (a neighbour that hardly
  takes part hardly forgets):
  K = g P u / (lam + g uᵀ P u), M_i += (c_p - M_i u) Kᵀ, P_i = (P_i - K (P u)ᵀ) / lam.
- ``nlms``: Eq. 8's step divided by ``--eps`` + |u|² (u = v scaled as Eq. 1 sees it).

Both are switches the paper does not describe (it says gradient descent), so under the
selection rule a tie goes against them. The rows are appended to ``--out``
(output_rules_results.csv beside this script) with the config's validation metrics; the
rule's pick is the row of ``ekm_search/tune_ekm_results.csv`` it is compared with
(``--compare-phase``). A rule the selection rule would pick must first be implemented in
the EKM (numpy reference and kernel, bit for bit) and rerun through
benchmarks/studies/ekm_search/tune_ekm.py: this script chooses nothing.

    python benchmarks/studies/output_rules/output_rules.py --rule rls --lam 0.99 \
        --seeds 10 11 12 13 14
    python benchmarks/studies/output_rules/output_rules.py --rule nlms --eps 0.1 \
        --seeds 10 11 12 13 14
    python benchmarks/studies/output_rules/output_rules.py --verdicts
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from tempfile import TemporaryDirectory

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # benchmarks/: studylib
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "ekm_search"))  # tune_ekm, select_config
from studylib import append_rows, show  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]


def rule_train(ekm, rule: str, lam: float = 1.0, p0: float = 1.0, eps: float = 0.01):
    """A replacement for ``ekm.train`` (indirect): Eq. 6 as the EKM's, the M_i by ``rule``."""
    if ekm.method != "indirect":
        raise ValueError("the output rules are for the indirect map's M_i")
    if rule not in ("rls", "nlms"):
        raise ValueError(f"rule must be 'rls' or 'nlms', got {rule!r}")
    n = len(ekm.w)
    P = np.tile(np.eye(2) * p0, (n, 1, 1))

    def train(v_alpha, v_d, c_p):
        eta, sigma = ekm.schedule()
        k = ekm._winner_numpy(v_alpha, v_d)
        g = np.exp(ekm._nbr_d2[k] * (-0.5 / (sigma * sigma)))
        m = int(np.count_nonzero(g >= ekm.config.neighbourhood_cutoff))
        idx, g = ekm._nbr[k][:m], g[:m]
        eg = eta * g
        wa, wd = ekm._wa, ekm._wd
        if v_d >= ekm.config.learn_alpha_min_d_m:
            wa_i = wa.take(idx)
            wa[idx] = wa_i + eg * (v_alpha - wa_i)  # Eq. 6, as EKM._train_numpy
        wd_i = wd.take(idx)
        wd[idx] = wd_i + eg * (v_d - wd_i)
        u = np.array([v_alpha * ekm._scale[0], v_d * ekm._scale[1]])
        c = np.asarray(c_p, dtype=float)
        for j, i in enumerate(idx):
            e = c - ekm.M[i] @ u
            if rule == "rls":
                lam_i = 1.0 - (1.0 - lam) * g[j]
                Pu = P[i] @ u
                K = g[j] * Pu / (lam_i + g[j] * (u @ Pu))
                ekm.M[i] += np.outer(e, K)
                P[i] = (P[i] - np.outer(K, Pu)) / lam_i
            else:
                ekm.M[i] += np.outer(e * (eg[j] / (eps + u @ u)), u)
        ekm.step += 1
        return k

    return train


def one(job) -> dict:
    config, rule, par, steps, seed = job
    from tune_ekm import load_with  # the search's own override merge

    from hybridnav.analysis import metrics
    from hybridnav.control.ekm import EKM
    from hybridnav.experiments import protocols

    cfg = load_with(config, {"training.steps": steps, "training.snapshot_every": steps,
                             "ekm.schedule_steps": steps})
    ekm = protocols.new_ekm(cfg, "indirect", seed)
    ekm.train = rule_train(ekm, rule, **par)  # the Architecture calls self.ekm.train
    t0 = time.perf_counter()
    with TemporaryDirectory() as tmp:
        paths = protocols.train(cfg, "indirect", seed, tmp, show_progress=False, initial=ekm)
        final, _ = EKM.load(paths[-1])
    df = protocols.evaluate(cfg, final, cfg.validation, seed=seed)
    s = metrics.summary(df, [0.005, 0.01, 0.025])
    try:
        config = str(Path(config).resolve().relative_to(ROOT))
    except ValueError:
        pass
    return {"phase": "T", "config": config, "rule": rule, "params": json.dumps(par, sort_keys=True),
            "steps": steps, "seed": seed, "method": "indirect", "E_mm": round(s["E_m"] * 1e3, 3),
            "E_stopped_mm": round(s["E_stopped_m"] * 1e3, 3), "stopped": round(s["stopped_frac"], 3),
            "P10": round(s["P_10mm"], 3), "T10": round(s["T_10mm"], 2),
            "d_max_m": round(float(final.w[:, 1].max()), 4), "wall_s": round(time.perf_counter() - t0, 1)}


def verdicts(rows_csv: Path, search_csv: Path) -> pd.DataFrame:
    """The selection rule (tune_ekm_results.md) applied to each rule's rows against the
    setting it picks from the recorded search (``select_config.py``): the mean
    validation E of the indirect map over the validation seeds, the difference paired
    over the seeds and its standard error. Every rule here is a switch, so a tie goes to
    the pick; only a rule lower by more than one paired SE would take its place."""
    import select_config as sc

    r = sc.apply_rule(sc.table(search_csv))
    pick = r[r.verdict == "CHOSEN"].iloc[0]
    e_pick = pick["_E"].reindex(sc.SEEDS)
    d = pd.read_csv(rows_csv)
    d = d[(d.steps == sc.STEPS) & d.seed.isin(sc.SEEDS)]
    out = [{"setting": f"the pick: {pick.setting}", "E_by_seed": pick.E_by_seed, "E": pick.E,
            "diff": 0.0, "paired_se": 0.0, "stopped": pick.stopped, "T10": pick.T10, "verdict": "CHOSEN"}]
    for (rule, par), g in d.groupby(["rule", "params"], sort=False):
        g = g.drop_duplicates("seed", keep="last").set_index("seed")
        if not set(sc.SEEDS) <= set(g.index):
            continue
        dd = g.E_mm.reindex(sc.SEEDS) - e_pick
        se = dd.std(ddof=1) / math.sqrt(len(sc.SEEDS))
        verdict = ("lower by more than 1 SE: implement and rerun" if dd.mean() < -se else
                   "tie, loses on switches" if abs(dd.mean()) <= se else "worse by more than 1 SE")
        out.append({"setting": f"{rule} {par}", "E_by_seed": ", ".join(f"{e:.1f}" for e in g.E_mm.reindex(sc.SEEDS)),
                    "E": g.E_mm.reindex(sc.SEEDS).mean(), "diff": dd.mean(), "paired_se": se,
                    "stopped": g.stopped.mean(), "T10": g.T10.mean(), "verdict": verdict})
    return pd.DataFrame(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "paper.yaml"))
    ap.add_argument("--rule", choices=["rls", "nlms"], help="train and evaluate with this rule")
    ap.add_argument("--verdicts", action="store_true",
                    help="apply the selection rule to the rows of --out against the recorded search's pick")
    ap.add_argument("--search-csv", default=str(ROOT / "benchmarks" / "studies" / "ekm_search"
                                                / "tune_ekm_results.csv"))
    ap.add_argument("--lam", type=float, default=1.0, help="rls: forgetting factor per update, (0, 1]")
    ap.add_argument("--p0", type=float, default=1.0, help="rls: P_i at the start, x identity (> 0)")
    ap.add_argument("--eps", type=float, default=0.01, help="nlms: added to |u|² (> 0)")
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--seeds", type=int, nargs="+", default=[10, 11, 12, 13, 14])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=str(Path(__file__).with_name("output_rules_results.csv")))
    a = ap.parse_args(argv)
    if a.verdicts:
        if not Path(a.out).is_file():
            ap.error(f"--verdicts: {a.out} not found")
        t = verdicts(Path(a.out), Path(a.search_csv))
        with pd.option_context("display.width", 200, "display.max_colwidth", 80):
            print(t.to_string(index=False, float_format=lambda x: f"{x:.3g}"))
        return 0
    if a.rule is None:
        ap.error("give --rule (train and evaluate) or --verdicts")
    if not 0.0 < a.lam <= 1.0:
        ap.error(f"--lam must be in (0, 1], got {a.lam}")
    if a.p0 <= 0 or a.eps <= 0:
        ap.error("--p0 and --eps must be > 0")
    if a.steps < 1:
        ap.error(f"--steps must be >= 1, got {a.steps}")
    from tune_ekm import load_with

    from hybridnav.core.errors import UserError

    try:  # a bad config fails here, in one line, before any training
        load_with(a.config, {})
    except (UserError, OSError) as e:
        ap.error(f"--config: {e}")
    par = {"lam": a.lam, "p0": a.p0} if a.rule == "rls" else {"eps": a.eps}
    jobs = [(a.config, a.rule, par, a.steps, s) for s in a.seeds]
    rows = []
    with ProcessPoolExecutor(a.jobs) as ex:
        for r in append_rows(ex.map(one, jobs), a.out):  # each row as it is written
            show(r)
            rows.append(r)
    E = [r["E_mm"] for r in rows]
    print(f"{a.rule} {json.dumps(par)}: mean validation E {statistics.mean(E):.2f} mm, stopped "
          f"{statistics.mean(r['stopped'] for r in rows):.3f}, T(10 mm) "
          f"{statistics.mean(r['T10'] for r in rows):.2f} over seeds {a.seeds}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
