"""Every controller side by side (``hybridnav compare``): the EKMs and the baselines on the
same 50-target test and the same scenarios.

Inputs (the DAG's layout; seeds, methods, baselines and scenarios from the config):

- EKMs: ``EVALS/{method}/seed{seed}/step{final}.parquet`` (the final snapshot's test) and
  ``SCENARIOS/{method}/{scenario}/summary.json``, ``.../variants/variants.json``;
- baselines: ``BASELINES/eval/{name}/seed{seed}/test.parquet`` and
  ``BASELINES/scenarios/{name}/{scenario}/summary.json``, ``.../variants/variants.json``.

Outputs in ``OUT/`` (written atomically):

- ``controllers_PT.csv``: controller, seed, eps_m, P, T, E_m, E_stopped_m, stopped_frac;
- ``controllers_PT_summary.csv``: controller, eps_m, P_mean, P_ci_low, P_ci_high, T_mean,
  T_ci_low, T_ci_high (95 % bootstrap intervals over seeds, :mod:`hybridnav.analysis.intervals`);
- ``scenario_runs.csv``: one row per scenario run (each variant, or the single run when
  there are no variants): controller, scenario, variant, success, contacts,
  contacts_by_body, final_error_m, path_length_m, path_efficiency, min_clearance_m,
  time_to_goal_s, smoothness_units;
- ``controller_scenarios.csv``: per controller and scenario, the runs' success rate and
  the means of their navigation metrics, each with its 95 % bootstrap interval over runs;
- ``controllers.csv``: the table of every controller: E, P and T at 5, 10 and 25 mm
  (mean and interval over seeds), and over all its scenario runs the success rate,
  contacts per run, path efficiency and time to goal (over the runs that stopped at the
  goal), each with its interval;
- ``metrics.json``: the same table as ``{"meta": ..., "controllers": {name: {key: value}}}``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from hybridnav.analysis import metrics
from hybridnav.analysis.aggregate import _clean, _read_json, eps_key, write_atomic
from hybridnav.analysis.intervals import mean_ci
from hybridnav.core.errors import DataError

HEADLINE_EPS_M = (0.005, 0.01, 0.025)
RUN_COLUMNS = ["controller", "scenario", "variant", "success", "contacts", "contacts_at_fault",
               "contacts_by_class", "contacts_by_body",
               "final_error_m", "path_length_m", "path_efficiency", "min_clearance_m",
               "time_to_goal_s", "smoothness_units"]
NAV_METRICS = ("success", "contacts", "contacts_at_fault", "path_efficiency", "time_to_goal_s", "min_clearance_m",
               "smoothness_units")


def _read_parquet(p: Path) -> pd.DataFrame:
    if not p.is_file():
        raise DataError(f"{p}: evaluation not found (run hybridnav evaluate)")
    try:
        return pd.read_parquet(p)
    except Exception as e:  # noqa: BLE001 - any parse failure is a data error
        raise DataError(f"{p}: cannot read parquet ({e})") from e


def test_tables(records: dict[tuple[str, int], pd.DataFrame], epsilons) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(per seed and eps, summary per eps) of P and T, with E per seed."""
    rows = []
    for (c, s), df in records.items():
        e, es = metrics.E(df), metrics.E_stopped(df)
        sf = float(np.mean(df["stopped"])) if len(df) else math.nan
        for eps in epsilons:
            rows.append([c, s, float(eps), metrics.P(df, eps), metrics.T(df, eps), e, es, sf])
    pt = pd.DataFrame(rows, columns=["controller", "seed", "eps_m", "P", "T", "E_m", "E_stopped_m", "stopped_frac"])
    summ = []
    for (c, eps), g in pt.groupby(["controller", "eps_m"], sort=False):
        p, t = mean_ci(g["P"]), mean_ci(g["T"])
        summ.append([c, float(eps), p["mean"], p["ci_low"], p["ci_high"], t["mean"], t["ci_low"], t["ci_high"]])
    return pt, pd.DataFrame(summ, columns=["controller", "eps_m", "P_mean", "P_ci_low", "P_ci_high",
                                           "T_mean", "T_ci_low", "T_ci_high"])


def scenario_runs(controller: str, base: Path, scenarios: list[str]) -> list[list]:
    """The rows of scenario_runs.csv for one controller's runs under ``base``."""
    rows = []
    for name in scenarios:
        vp = base / name / "variants" / "variants.json"
        sp = base / name / "summary.json"
        if vp.is_file():
            runs = [(int(v.get("variant", i)), v) for i, v in enumerate(_read_json(vp).get("variants") or [])]
        elif sp.is_file():
            runs = [(-1, _read_json(sp))]
        else:
            continue
        for i, s in runs:
            by = s.get("contacts_by_body") or {}
            cls = s.get("contacts_by_class") or {}
            rows.append([controller, name, i, bool(s.get("success", False)), _n(s.get("contacts")),
                         _n(s.get("contacts_at_fault", s.get("contacts"))),  # before classes: all
                         " ".join(f"{k}:{v}" for k, v in cls.items()),
                         " ".join(f"{k}:{v}" for k, v in sorted(by.items())), _n(s.get("final_error_m")),
                         _n(s.get("path_length_m")), _n(s.get("path_efficiency")), _n(s.get("min_clearance_m")),
                         _n(s.get("time_to_goal_s")), _n(s.get("smoothness_units"))])
    return rows


def _n(x) -> float:
    return math.nan if x is None else float(x)


def _put(d: dict, key: str, ci: dict, suffix: str = "") -> None:
    d[f"{key}_mean{suffix}"], d[f"{key}_ci_low{suffix}"], d[f"{key}_ci_high{suffix}"] = (
        ci["mean"], ci["ci_low"], ci["ci_high"])


def nav_summary(g: pd.DataFrame) -> dict[str, float]:
    """Success rate and mean navigation metrics of a set of runs, each with its interval."""
    d: dict[str, float] = {"n_runs": float(len(g))}
    _put(d, "success_rate", mean_ci(g["success"].astype(float)))
    for key in NAV_METRICS[1:]:
        _put(d, key, mean_ci(g[key]))
    return d


def controller_row(c: str, kind: str, n_seeds: int, pt: pd.DataFrame,
                   runs_df: pd.DataFrame) -> dict[str, Any]:
    """One controller's row of controllers.csv: E, stopped, P and T at the headline epsilons
    over its seeds (``pt``, of :func:`test_tables`) and its scenario runs' navigation summary."""
    d: dict[str, Any] = {"kind": kind, "n_seeds": float(n_seeds)}
    g = pt[pt["controller"] == c].drop_duplicates("seed")
    _put(d, "E", mean_ci(g["E_m"]), "_m")
    _put(d, "E_stopped", mean_ci(g["E_stopped_m"]), "_m")
    _put(d, "stopped_frac", mean_ci(g["stopped_frac"]))
    for eps in HEADLINE_EPS_M:
        h = pt[(pt["controller"] == c) & np.isclose(pt["eps_m"], eps)]
        if len(h):
            _put(d, f"P_{eps_key(eps)}", mean_ci(h["P"]))
            _put(d, f"T_{eps_key(eps)}", mean_ci(h["T"]))
    r = runs_df[runs_df["controller"] == c]
    if len(r):
        d.update(nav_summary(r))
    return d


def aggregate_controllers(cfg, evals: Path, scenarios: Path, baselines: Path, out: Path,
                          final_step: int | None = None) -> dict[str, Path]:
    """Read every controller's test and scenario runs; write the tables into ``out``."""
    evals, scenarios, baselines, out = Path(evals), Path(scenarios), Path(baselines), Path(out)
    final = final_step if final_step is not None else cfg.snapshot_steps()[-1]
    seeds = [int(s) for s in cfg.seeds]
    ekms, bases = list(cfg.methods), list(cfg.baselines)
    records = {}
    for m in ekms:
        for s in seeds:
            records[(m, s)] = _read_parquet(evals / m / f"seed{s}" / f"step{final}.parquet")
    for b in bases:
        for s in seeds:
            records[(b, s)] = _read_parquet(baselines / "eval" / b / f"seed{s}" / "test.parquet")
    pt, pt_sum = test_tables(records, list(cfg.epsilons_m))
    runs = []
    for m in dict.fromkeys(list(cfg.scenario_methods)):
        runs += scenario_runs(m, scenarios / m, list(cfg.scenarios))
    for b in bases:
        runs += scenario_runs(b, baselines / "scenarios" / b, list(cfg.scenarios))
    runs_df = pd.DataFrame(runs, columns=RUN_COLUMNS)
    per_scen = []
    for (c, name), g in runs_df.groupby(["controller", "scenario"], sort=False):
        per_scen.append({"controller": c, "scenario": name, **nav_summary(g)})
    per_scen_df = pd.DataFrame(per_scen)
    table: dict[str, dict[str, Any]] = {}
    for c in ekms + bases:
        table[c] = controller_row(c, "ekm" if c in ekms else "baseline", len(seeds), pt, runs_df)
    controllers = pd.DataFrame([{"controller": c, **d} for c, d in table.items()])
    out.mkdir(parents=True, exist_ok=True)
    written = {}
    for name, df in (("controllers_PT", pt), ("controllers_PT_summary", pt_sum), ("scenario_runs", runs_df),
                     ("controller_scenarios", per_scen_df), ("controllers", controllers)):
        p = out / f"{name}.csv"
        write_atomic(p, df.to_csv(index=False, float_format="%.9g", lineterminator="\n"))
        written[name] = p
    meta = {"seeds": seeds, "final_step": int(final), "scenarios": list(cfg.scenarios),
            "ekms": ekms, "baselines": bases,
            "interval": "95 % bootstrap (BCa, scipy.stats.bootstrap) over seeds for the test, over "
                        "scenario runs for the scenarios; mean_ci in hybridnav/analysis/intervals.py"}
    per = {c: {r["scenario"]: {k: v for k, v in r.items() if k not in ("controller", "scenario")}
               for r in per_scen if r["controller"] == c} for c in table}
    p = out / "metrics.json"
    write_atomic(p, json.dumps(_clean({"meta": meta, "controllers": table, "scenarios": per}), indent=2,
                               sort_keys=True) + "\n")
    written["metrics"] = p
    return written
