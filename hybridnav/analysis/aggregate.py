"""Aggregation: tidy CSV tables and the headline metrics of a run (``hybridnav aggregate``).

Inputs (the DAG's layout; methods, seeds and snapshot steps come from the config):
``EVALS/{method}/seed{seed}/step{step}.parquet`` (``hybridnav evaluate``),
``TRAIN/{method}/seed{seed}/snap_{step:06d}.npz`` (final snapshots only) and, if present,
``SCENARIOS/{method}/{scenario}/summary.json`` and ``.../variants/variants.json``.

Outputs in ``OUT/`` (written atomically; columns exactly in this order):

- ``E.csv``: method, seed, snapshot_step, E_m, E_stopped_m, stopped_frac, P_10mm, T_10mm
  (one row per method, seed and snapshot; E in m, T in steps/m).
- ``E_summary.csv``: method, snapshot_step, E_mean_m, E_std_m, E_min_m, E_max_m, n_seeds,
  E_ci_low_m, E_ci_high_m (95 % bootstrap interval of the mean over seeds, hybridnav.analysis.intervals).
- ``PT.csv``: method, seed, eps_m, P, T (final snapshot, every eps of config epsilons_m).
- ``PT_summary.csv``: method, eps_m, P_mean, P_std, T_mean, T_std, P_ci_low, P_ci_high,
  T_ci_low, T_ci_high.
- ``neurons.csv``: method, seed, neuron, row, col, alpha_rad, d_m (final map of every
  seed; neuron i sits at row i // cols, col i % cols of the lattice).
- ``neurons_summary.csv``: method, seed, d_max_m.
- ``scenarios.csv``: method, scenario, success, contacts, contacts_at_fault (the contacts that fail
  a run: :mod:`hybridnav.analysis.contacts`), final_error_m, time_to_goal_s,
  path_length_m, min_clearance_m, replans, n_checkpoints_reached, n_checkpoints,
  variants_success_rate, n_variants (empty when no variants.json), path_efficiency,
  smoothness_units (the single run's), variants_success_ci_low, variants_success_ci_high
  (the interval over variants).
- ``holdout.csv``: method, seed, E_m, E_stopped_m, stopped_frac, P_10mm, T_10mm: the final
  map of every trial on the holdout targets (config ``holdout``), when
  ``EVALS/{method}/seed{seed}/holdout.parquet`` exist (empty otherwise); a check of the
  test's numbers on a third target set, which chooses nothing.
- ``metrics.json``: ``{"meta": {...}, "methods": {method: {key: float}}, "orderings": {...},
  "seed_values": {...}}``; the keys per method are listed in :data:`METRIC_KEYS` (see
  :func:`headline`), each with its 95 % bootstrap interval over seeds (``<key>_ci_low``/
  ``_ci_high``, before the unit suffix: ``E_final_ci_low_m``); ``orderings`` holds the
  paper's orderings with the interval of the difference (:func:`orderings`);
  ``seed_values[method][key]`` lists the per-seed values (in ``meta.seeds`` order, null
  where not finite) whose mean is ``methods[method][key]``, for the keys of
  :data:`SEED_VALUE_KEYS`, so that ``hybridnav check`` can bootstrap any band's measure
  (a ratio, a difference) over the seeds.

Spread across seeds: ``*_std`` is the sample standard deviation (ddof = 1) over the
per-seed values, and 0.0 when there is one seed. Means are over the per-seed values (for
E and P this equals the paper's mean over all R·N targets, the seeds having the same N
targets; for T, which leaves out unreached targets, it can differ slightly).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from hybridnav.analysis import metrics
from hybridnav.analysis.intervals import diff_ci, interval_keys, mean_ci
from hybridnav.core.errors import DataError

E_COLUMNS = ["method", "seed", "snapshot_step", "E_m", "E_stopped_m", "stopped_frac", "P_10mm", "T_10mm"]
E_SUMMARY_COLUMNS = ["method", "snapshot_step", "E_mean_m", "E_std_m", "E_min_m", "E_max_m", "n_seeds",
                     "E_ci_low_m", "E_ci_high_m"]
PT_COLUMNS = ["method", "seed", "eps_m", "P", "T"]
PT_SUMMARY_COLUMNS = ["method", "eps_m", "P_mean", "P_std", "T_mean", "T_std",
                      "P_ci_low", "P_ci_high", "T_ci_low", "T_ci_high"]
NEURON_COLUMNS = ["method", "seed", "neuron", "row", "col", "alpha_rad", "d_m"]
NEURON_SUMMARY_COLUMNS = ["method", "seed", "d_max_m"]
SCENARIO_COLUMNS = [
    "method", "scenario", "success", "contacts", "contacts_at_fault", "final_error_m", "time_to_goal_s",
    "path_length_m", "min_clearance_m", "replans", "n_checkpoints_reached", "n_checkpoints",
    "variants_success_rate", "n_variants",
    "path_efficiency", "smoothness_units", "variants_success_ci_low", "variants_success_ci_high",
]
HEADLINE_EPS_M = (0.005, 0.01, 0.025)
# Per method in metrics.json (each with a "<key>_std" twin where a spread exists, except
# the scenario keys): see headline().
METRIC_KEYS = [
    "E_final_m", "E_50k_m", "E_50k_step", "stopped_frac_final",
    "P_5mm", "P_10mm", "P_25mm", "T_5mm", "T_10mm", "T_25mm",
    "d_max_m", "d_max_mean_m",
    "scenario_success_<scenario>", "scenario_success_rate_<scenario>",
]
# stopped_frac_final: the fraction of test targets (final snapshot) at which the robot came
# to a stop before the step cap; E is the error "after it has come to a stop" (§3.1), so it
# is reported beside E.
# metrics.json seed_values: the keys of METRIC_KEYS that are means over seeds (d_max_m is
# the first seed's map, Fig. 6; the per-seed maxima are under d_max_mean_m).
SEED_VALUE_KEYS = ["E_final_m", "E_50k_m", "stopped_frac_final", "P_5mm", "P_10mm", "P_25mm",
                   "T_5mm", "T_10mm", "T_25mm", "d_max_mean_m"]


def _std(x: pd.Series | np.ndarray) -> float:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(np.std(x, ddof=1)) if len(x) >= 2 else 0.0


def _mean(x: pd.Series | np.ndarray) -> float:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(np.mean(x)) if len(x) else math.nan


def eps_key(eps_m: float) -> str:
    """0.01 -> '10mm' (the suffix metrics.summary uses)."""
    return f"{eps_m * 1000:g}mm"


def read_evals(evals: Path, methods: list[str], seeds: list[int], steps: list[int]) -> dict:
    """{(method, seed, step): per-target DataFrame}; DataError naming the first missing file."""
    out = {}
    for m in methods:
        for s in seeds:
            for step in steps:
                p = evals / m / f"seed{s}" / f"step{step}.parquet"
                if not p.is_file():
                    raise DataError(f"{p}: evaluation not found (run hybridnav evaluate)")
                try:
                    out[(m, s, step)] = pd.read_parquet(p)
                except Exception as e:  # noqa: BLE001 - any parse failure is a data error
                    raise DataError(f"{p}: cannot read parquet ({e})") from e
    return out


def e_table(records: dict) -> pd.DataFrame:
    rows = []
    for (m, s, step), df in records.items():
        sm = metrics.summary(df, [0.01])
        rows.append([m, s, step, sm["E_m"], sm["E_stopped_m"], sm["stopped_frac"], sm["P_10mm"], sm["T_10mm"]])
    return pd.DataFrame(rows, columns=E_COLUMNS)


HOLDOUT_COLUMNS = ["method", "seed", "E_m", "E_stopped_m", "stopped_frac", "P_10mm", "T_10mm"]
HOLDOUT_KEYS = HOLDOUT_COLUMNS[2:]


def holdout_table(evals: Path, methods: list[str], seeds: list[int]) -> pd.DataFrame:
    """The final maps on the holdout targets (``holdout.parquet`` beside a trial's
    evaluations), one row per method and seed; rows only for the files that exist."""
    rows = []
    for m in methods:
        for s in seeds:
            p = evals / m / f"seed{s}" / "holdout.parquet"
            if not p.is_file():
                continue
            try:
                sm = metrics.summary(pd.read_parquet(p), [0.01])
            except Exception as e:  # noqa: BLE001 - any parse failure is a data error
                raise DataError(f"{p}: cannot read parquet ({e})") from e
            rows.append([m, s] + [sm[k] for k in HOLDOUT_KEYS])
    return pd.DataFrame(rows, columns=HOLDOUT_COLUMNS)


def holdout_summary(h: pd.DataFrame) -> dict[str, dict[str, float]]:
    """metrics.json's ``holdout``: per method, each key's mean over seeds and its 95 %
    interval, spelt as ``methods``' are (``E_ci_low_m``, ``P_10mm_ci_low``:
    :func:`~hybridnav.analysis.intervals.interval_keys`), and ``n_seeds``. A reference made
    before issue 30 spells them ``E_m_ci_low``; its readers take both (docs/formats.md)."""
    out = {}
    for m, g in h.groupby("method", sort=False):
        d: dict[str, float] = {"n_seeds": float(len(g))}
        for k in HOLDOUT_KEYS:
            d[k] = _mean(g[k])
            _ci(d, k, g[k])
        out[m] = d
    return out


def e_summary(e: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for (m, step), g in e.groupby(["method", "snapshot_step"], sort=False):
        ci = mean_ci(g["E_m"])
        rows.append([m, int(step), _mean(g["E_m"]), _std(g["E_m"]), float(g["E_m"].min()),
                     float(g["E_m"].max()), int(len(g)), ci["ci_low"], ci["ci_high"]])
    return pd.DataFrame(rows, columns=E_SUMMARY_COLUMNS)


def pt_table(records: dict, final_step: int, epsilons: list[float]) -> pd.DataFrame:
    rows = []
    for (m, s, step), df in records.items():
        if step != final_step:
            continue
        for eps in epsilons:
            rows.append([m, s, float(eps), metrics.P(df, eps), metrics.T(df, eps)])
    return pd.DataFrame(rows, columns=PT_COLUMNS)


def pt_summary(pt: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for (m, eps), g in pt.groupby(["method", "eps_m"], sort=False):
        p, t = mean_ci(g["P"]), mean_ci(g["T"])
        rows.append([m, float(eps), _mean(g["P"]), _std(g["P"]), _mean(g["T"]), _std(g["T"]),
                     p["ci_low"], p["ci_high"], t["ci_low"], t["ci_high"]])
    return pd.DataFrame(rows, columns=PT_SUMMARY_COLUMNS)


def neuron_table(train: Path, methods: list[str], seeds: list[int], final_step: int) -> pd.DataFrame:
    from hybridnav.control.ekm import EKM

    frames = []
    for m in methods:
        for s in seeds:
            ekm, _ = EKM.load(train / m / f"seed{s}" / f"snap_{final_step:06d}.npz")
            n, cols = ekm.w.shape[0], ekm.config.cols
            i = np.arange(n)
            frames.append(pd.DataFrame({
                "method": m, "seed": s, "neuron": i, "row": i // cols, "col": i % cols,
                "alpha_rad": ekm.w[:, 0].astype(float), "d_m": ekm.w[:, 1].astype(float),
            }, columns=NEURON_COLUMNS))
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=NEURON_COLUMNS)


def neuron_summary(neurons: pd.DataFrame) -> pd.DataFrame:
    g = neurons.groupby(["method", "seed"], sort=False)["d_m"].max().reset_index()
    return g.rename(columns={"d_m": "d_max_m"})[NEURON_SUMMARY_COLUMNS]


def _read_json(p: Path) -> dict:
    try:
        return json.loads(p.read_text())
    except (OSError, ValueError) as e:
        raise DataError(f"{p}: cannot read JSON ({e})") from e


def _num(s: dict, key: str) -> float:
    x = s.get(key)
    return math.nan if x is None else float(x)


def scenario_table(scen: Path, methods: list[str], scenarios: list[str]) -> pd.DataFrame:
    """One row per scenario run found under scen/ (missing runs are left out)."""
    rows = []
    for m in methods:
        for name in scenarios:
            p = scen / m / name / "summary.json"
            if not p.is_file():
                continue
            s = _read_json(p)
            reached = list(s.get("checkpoints_reached") or [])
            rate, n_var, lo, hi = math.nan, math.nan, math.nan, math.nan
            for vp in (scen / m / name / "variants" / "variants.json", scen / m / name / "variants.json"):
                if vp.is_file():
                    v = _read_json(vp)
                    rate = float(v.get("success_rate", math.nan))
                    n_var = len(v.get("variants") or [])
                    ci = mean_ci([float(bool(x.get("success"))) for x in v.get("variants") or []])
                    lo, hi = ci["ci_low"], ci["ci_high"]
                    break

            at_fault = s.get("contacts_at_fault", s.get("contacts"))  # before classes: all
            rows.append([m, name, bool(s.get("success", False)), _num(s, "contacts"),
                         math.nan if at_fault is None else float(at_fault), _num(s, "final_error_m"),
                         _num(s, "time_to_goal_s"), _num(s, "path_length_m"), _num(s, "min_clearance_m"),
                         _num(s, "replans"), int(sum(bool(r) for r in reached)), len(reached), rate, n_var,
                         _num(s, "path_efficiency"), _num(s, "smoothness_units"), lo, hi])
    return pd.DataFrame(rows, columns=SCENARIO_COLUMNS)


def nearest_step(steps: list[int], target: float) -> int:
    """The snapshot step nearest target (the lower one on a tie)."""
    return min(steps, key=lambda s: (abs(s - target), s))


def headline(e: pd.DataFrame, pt: pd.DataFrame, ns: pd.DataFrame, sc: pd.DataFrame,
             methods: list[str], seeds: list[int], steps: list[int],
             scenarios: list[str] = (), scenario_methods: list[str] = ()) -> dict[str, Any]:
    """metrics.json: per method, floats (NaN written as null)."""
    final = steps[-1]
    mid = nearest_step(steps, final / 2)
    out: dict[str, Any] = {
        "meta": {"seeds": [int(s) for s in seeds], "n_seeds": len(seeds), "final_step": int(final),
                 "E_50k_step": int(mid), "scenarios": list(scenarios),
                 "scenario_methods": list(scenario_methods), "std": "sample std over seeds (ddof=1); 0 for one seed"},
        "methods": {},
    }
    for m in methods:
        d: dict[str, float] = {}
        for key, step in (("E_final_m", final), ("E_50k_m", mid)):
            v = e[(e["method"] == m) & (e["snapshot_step"] == step)]["E_m"]
            d[key], d[key.replace("_m", "_std_m")] = _mean(v), _std(v)
            _ci(d, key, v)
        d["E_50k_step"] = float(mid)
        sf = e[(e["method"] == m) & (e["snapshot_step"] == final)]["stopped_frac"]
        d["stopped_frac_final"], d["stopped_frac_final_std"] = _mean(sf), _std(sf)
        _ci(d, "stopped_frac_final", sf)
        pm = pt[pt["method"] == m]
        for eps in HEADLINE_EPS_M:
            g = pm[np.isclose(pm["eps_m"], eps)]
            if not len(g):  # eps not in the config grid: compute is not possible here
                continue
            k = eps_key(eps)
            d[f"P_{k}"], d[f"P_{k}_std"] = _mean(g["P"]), _std(g["P"])
            d[f"T_{k}"], d[f"T_{k}_std"] = _mean(g["T"]), _std(g["T"])
            _ci(d, f"P_{k}", g["P"])
            _ci(d, f"T_{k}", g["T"])
        nm = ns[ns["method"] == m]
        first = nm[nm["seed"] == seeds[0]]["d_max_m"]
        d["d_max_m"] = float(first.iloc[0]) if len(first) else math.nan
        d["d_max_mean_m"], d["d_max_std_m"] = _mean(nm["d_max_m"]), _std(nm["d_max_m"])
        _ci(d, "d_max_m", nm["d_max_m"])  # of every seed's map: d_max_ci_low_m
        for _, r in sc[sc["method"] == m].iterrows():
            d[f"scenario_success_{r['scenario']}"] = float(bool(r["success"]))
            if np.isfinite(r["variants_success_rate"]):
                d[f"scenario_success_rate_{r['scenario']}"] = float(r["variants_success_rate"])
                # (not "scenario_success_rate_*_ci": check.py regresses every key of that prefix)
                d[f"scenario_rate_ci_low_{r['scenario']}"] = float(r["variants_success_ci_low"])
                d[f"scenario_rate_ci_high_{r['scenario']}"] = float(r["variants_success_ci_high"])
        out["methods"][m] = d
    out["orderings"] = orderings(e, pt, final)
    out["seed_values"] = seed_values(e, pt, ns, methods, seeds, final, mid)
    return out


def seed_values(e: pd.DataFrame, pt: pd.DataFrame, ns: pd.DataFrame, methods: list[str],
                seeds: list[int], final: int, mid: int) -> dict[str, dict[str, list[float]]]:
    """metrics.json ``seed_values``: {method: {key: [value of each seed, in seeds order]}}
    for :data:`SEED_VALUE_KEYS` (NaN where a seed has no value; written as null)."""
    def per_seed(df: pd.DataFrame, col: str) -> list[float]:
        by = {int(s): float(v) for s, v in zip(df["seed"], df[col], strict=True)}
        return [by.get(int(s), math.nan) for s in seeds]

    out: dict[str, dict[str, list[float]]] = {}
    for m in methods:
        em = e[e["method"] == m]
        d = {"E_final_m": per_seed(em[em["snapshot_step"] == final], "E_m"),
             "E_50k_m": per_seed(em[em["snapshot_step"] == mid], "E_m"),
             "stopped_frac_final": per_seed(em[em["snapshot_step"] == final], "stopped_frac")}
        pm = pt[pt["method"] == m]
        for eps in HEADLINE_EPS_M:
            g = pm[np.isclose(pm["eps_m"], eps)]
            if len(g):
                d[f"P_{eps_key(eps)}"], d[f"T_{eps_key(eps)}"] = per_seed(g, "P"), per_seed(g, "T")
        d["d_max_mean_m"] = per_seed(ns[ns["method"] == m], "d_max_m")
        out[m] = {k: d[k] for k in SEED_VALUE_KEYS if k in d}
    return out


def _ci(d: dict, key: str, values) -> None:
    """``key``'s 95 % bootstrap interval of the mean of ``values`` into ``d``, under the
    names :func:`~hybridnav.analysis.intervals.interval_keys` gives it."""
    ci = mean_ci(values)
    low, high = interval_keys(key)
    d[low], d[high] = ci["ci_low"], ci["ci_high"]


#: The paper's orderings (indirect beats direct), as (metrics.json key, claim name, sign):
#: the difference is sign * (direct - indirect), so that > 0 means indirect is better.
ORDERINGS = (("E_final_m", "E_indirect_lt_direct", 1.0), ("P_10mm", "P_10mm_indirect_gt_direct", -1.0),
             ("T_10mm", "T_10mm_indirect_lt_direct", 1.0))


def orderings(e: pd.DataFrame, pt: pd.DataFrame, final: int) -> dict[str, dict]:
    """metrics.json ``orderings``: for E, P(10 mm) and T(10 mm), the difference of the
    methods' means over seeds (> 0: indirect better), its 95 % bootstrap interval (the two
    methods' seeds resampled independently) and whether that interval excludes zero."""
    methods = set(e["method"])
    if not {"indirect", "direct"} <= methods:
        return {}
    out = {}
    for key, name, sign in ORDERINGS:
        if key == "E_final_m":
            vals = {m: e[(e["method"] == m) & (e["snapshot_step"] == final)]["E_m"] for m in ("indirect", "direct")}
        else:
            eps = float(key.split("_")[1].removesuffix("mm")) / 1000.0
            col = key[0]
            vals = {m: pt[(pt["method"] == m) & np.isclose(pt["eps_m"], eps)][col] for m in ("indirect", "direct")}
        a, b = (vals["direct"], vals["indirect"]) if sign > 0 else (vals["indirect"], vals["direct"])
        out[name] = {"metric": key, **diff_ci(a, b),
                     "meaning": "mean(direct) - mean(indirect)" if sign > 0 else "mean(indirect) - mean(direct)"}
    return out


def _clean(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_clean(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def aggregate(cfg, evals: Path, train: Path, scenarios: Path, out: Path) -> dict[str, Path]:
    """Read a run's outputs, write every table into out/; returns {name: path}."""
    methods, seeds, steps = list(cfg.methods), [int(s) for s in cfg.seeds], cfg.snapshot_steps()
    records = read_evals(Path(evals), methods, seeds, steps)
    e = e_table(records)
    pt = pt_table(records, steps[-1], list(cfg.epsilons_m))
    neurons = neuron_table(Path(train), methods, seeds, steps[-1])
    ns = neuron_summary(neurons)
    sc = scenario_table(Path(scenarios), list(dict.fromkeys(list(cfg.scenario_methods) + methods)),
                        list(cfg.scenarios))
    holdout = holdout_table(Path(evals), methods, seeds)
    tables = {"E": e, "E_summary": e_summary(e), "PT": pt, "PT_summary": pt_summary(pt),
              "neurons": neurons, "neurons_summary": ns, "scenarios": sc, "holdout": holdout}
    out = Path(out)
    written = {}
    for name, df in tables.items():
        p = out / f"{name}.csv"
        write_atomic(p, df.to_csv(index=False, float_format="%.9g", lineterminator="\n"))
        written[name] = p
    m = headline(e, pt, ns, sc, methods, seeds, steps, list(cfg.scenarios), list(cfg.scenario_methods))
    m["meta"]["config_fingerprint"] = cfg.fingerprint()  # what hybridnav check matches on
    m["holdout"] = holdout_summary(holdout)
    m["meta"]["holdout_seed"] = int(cfg.holdout.seed)
    m["meta"]["holdout_n_targets"] = int(cfg.holdout.n_targets)
    p = out / "metrics.json"
    write_atomic(p, json.dumps(_clean(m), indent=2, sort_keys=True) + "\n")
    written["metrics"] = p
    return written
