"""The sections REPORT.md gets beyond the paper (``hybridnav report --baselines ...
--sweeps ...``): every controller on the paper's protocols, and the parameter sweeps.

Every number is a mean with its 95 % bootstrap interval, ``m [lo, hi]``
(:mod:`hybridnav.analysis.intervals`): over seeds for the 50-target test and the sweeps, over scenario
runs (variants) for the scenarios.
"""

from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path
from typing import Any

from hybridnav.core.errors import DataError


def _f(v: Any) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        return math.nan
    return x


def ci(d: dict, key: str, scale: float = 1.0, digits: int = 3, unit_suffix: str = "") -> str:
    """``mean [lo, hi]`` of ``d[key_mean{unit_suffix}]`` and its interval, scaled; '–' if missing."""
    m = _f(d.get(f"{key}_mean{unit_suffix}"))
    lo, hi = _f(d.get(f"{key}_ci_low{unit_suffix}")), _f(d.get(f"{key}_ci_high{unit_suffix}"))
    if not math.isfinite(m):
        return "–"
    s = f"{m * scale:.{digits}g}"
    if math.isfinite(lo) and math.isfinite(hi):
        s += f" [{lo * scale:.{digits}g}, {hi * scale:.{digits}g}]"
    return s


def pct(d: dict, key: str) -> str:
    """A rate as ``ci`` in per cent (``'–'`` when there were no runs)."""
    text = ci(d, key, 100, 3)
    return text if text == "–" else f"{text} %"


def _rel(path: Path, out: Path) -> str:
    return os.path.relpath(path, out.parent).replace(os.sep, "/")


def _load(path: Path, what: str) -> dict:
    if not path.is_file():
        raise DataError(f"{path}: {what} not found")
    try:
        return json.loads(path.read_text())
    except ValueError as e:
        raise DataError(f"{path}: {what} is not valid JSON ({e})") from None


def baselines_section(aggregate: str | Path, figures: str | Path, out: str | Path) -> str:
    """The controllers' tables (``hybridnav compare`` output) and their P/T figure."""
    aggregate, figures, out = Path(aggregate), Path(figures), Path(out)
    m = _load(aggregate / "metrics.json", "controllers' metrics")
    meta, table = m.get("meta", {}), m.get("controllers", {})
    L = ["## Every controller on the paper's protocols", "",
         "The EKMs (final maps of every seed) and the baselines (`hybridnav/experiments/baselines.py`: "
         "the proportional controller, the kinematic oracle, greedy and with a two-step lookahead, "
         "and the dynamic window approach in place of Braitenberg + EKM) on the same 50-target test "
         f"(noise seeds {meta.get('seeds')}), fusion, integer commands and robot, and the same scenarios. "
         "Mean [95 % bootstrap interval] over seeds for the test and over scenario runs "
         "(all variants of the three scenarios) for the rest; path efficiency and time to goal over "
         "the runs that stopped at the goal. E is the error after the robot has come to a stop (a "
         "target at the step cap counts with its distance there); Stopped is the fraction of targets "
         "at which it stopped.", "",
         "| Controller | E [mm] | Stopped | P(5 mm) | P(10 mm) | P(25 mm) | T(5 mm) | T(10 mm) | T(25 mm) | "
         "Scenario success | Contacts per run | At fault per run | Path efficiency | Time to goal [s] |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    order = [c for c in list(meta.get("ekms", [])) + list(meta.get("baselines", [])) if c in table]
    order += [c for c in table if c not in order]
    for c in order:
        d = table[c]
        L.append(f"| {c} | {ci(d, 'E', 1000, unit_suffix='_m')} | {pct(d, 'stopped_frac')} | {ci(d, 'P_5mm')} | "
                 f"{ci(d, 'P_10mm')} | "
                 f"{ci(d, 'P_25mm')} | {ci(d, 'T_5mm')} | {ci(d, 'T_10mm')} | {ci(d, 'T_25mm')} | "
                 f"{pct(d, 'success_rate')} | {ci(d, 'contacts')} | {ci(d, 'contacts_at_fault')} | "
                 f"{ci(d, 'path_efficiency')} | {ci(d, 'time_to_goal_s')} |")
    L.append("")
    per = m.get("scenarios", {})
    if per:
        L += ["Per scenario (navigation metrics of every run, `hybridnav/analysis/metrics.py`; smoothness: mean "
              "|Δ wheel command| per 0.128 s sample, speed units):", "",
              "| Controller | Scenario | Runs | Success | Contacts | At fault | Path efficiency | "
              "Time to goal [s] | Min clearance [mm] | Smoothness |", "|---|---|---|---|---|---|---|---|---|---|"]
        for c in [c for c in order if c in per]:
            for name in [n for n in meta.get("scenarios", []) if n in per[c]] or list(per[c]):
                d = per[c][name]
                L.append(f"| {c} | {name} | {int(_f(d.get('n_runs')) or 0)} | {pct(d, 'success_rate')} | "
                         f"{ci(d, 'contacts')} | {ci(d, 'contacts_at_fault')} | {ci(d, 'path_efficiency')} | "
                         f"{ci(d, 'time_to_goal_s')} | "
                         f"{ci(d, 'min_clearance_m', 1000)} | {ci(d, 'smoothness_units')} |")
        L.append("")
    png = figures / "baselines_pt.png"
    L += ["### P(ε) and T(ε) of every controller", "",
          f"![P and T of every controller]({_rel(png, out)})" if png.is_file() else f"(missing: {_rel(png, out)})",
          ""]
    return "\n".join(L)


def sweeps_section(sweeps_dir: str | Path, sw, sweeps_file: str | Path, out: str | Path) -> str:
    """One subsection per sweep of ``sw`` (the loaded sweeps file ``sweeps_file``, a
    :class:`hybridnav.experiments.sweeps.SweepsConfig`): its figure and its summary table."""
    sweeps_dir, out = Path(sweeps_dir), Path(out)
    L = ["## Sweeps", "",
         f"One parameter at a time (`{sweeps_file}`), seeds {list(sw.seeds)} × {', '.join(sw.methods)}, "
         "the final map of each trial on the test targets. Mean [95 % bootstrap interval] over seeds; "
         "the figures shade the interval and dot every seed. Per-seed tables: "
         f"`{_rel(sweeps_dir, out)}/<sweep>.csv`.", ""]
    if sw.overrides:
        L += ["Every point also sets: " + ", ".join(f"`{k}` = {v}" for k, v in sw.overrides.items())
              + " (a reduced study).", ""]
    for s in sw.sweeps:
        path = sweeps_dir / f"{s.name}_summary.csv"
        if not path.is_file():
            raise DataError(f"{path}: summary of sweep {s.name} not found")
        with path.open() as fh:
            rows = list(csv.DictReader(fh))
        by: dict[tuple[str, str], dict[str, Any]] = {}
        for r in rows:
            d = by.setdefault((r["value"], r["method"]), {})
            d[f"{r['metric']}_mean"], d[f"{r['metric']}_ci_low"], d[f"{r['metric']}_ci_high"] = (
                r["mean"], r["ci_low"], r["ci_high"])
        png = sweeps_dir / f"{s.name}.png"
        L += [f"### {s.name}: {s.label} ({', '.join(s.keys)})", "",
              f"![sweep {s.name}]({_rel(png, out)})" if png.is_file() else f"(missing: {_rel(png, out)})", "",
              "| Value | Method | E [mm] | P(10 mm) | T(10 mm) [steps/m] | T(10 mm) [s/m] | stopped |",
              "|---|---|---|---|---|---|---|"]
        for (v, meth), d in by.items():
            L.append(f"| {v} | {meth} | {ci(d, 'E_m', 1000)} | {ci(d, 'P_10mm')} | {ci(d, 'T_10mm')} | "
                     f"{ci(d, 'T_10mm_s_per_m')} | {ci(d, 'stopped_frac')} |")
        L.append("")
    return "\n".join(L)


def rl_section(rl_dir: str | Path, out: str | Path) -> str:
    """PPO beside the EKMs and the baselines (``snakemake -j2 rl``; hybridnav/envs/ppo.py's
    ``report``): its ``controllers.csv`` (the baselines' table with a row per PPO budget,
    training steps and wall time) and ``ppo_vs_steps.png``."""
    rl_dir, out = Path(rl_dir), Path(out)
    path = rl_dir / "controllers.csv"
    if not path.is_file():
        raise DataError(f"{path}: the PPO table not found (snakemake -j2 rl writes it)")
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    need = {"controller", "kind", "training_steps", "training_wall_s_mean", "E_mean_m"}
    if not rows or not need <= set(rows[0]):
        raise DataError(f"{path}: not a PPO controllers table (columns {', '.join(sorted(need))})")

    def steps(r: dict) -> str:
        n = _f(r.get("training_steps"))
        return f"{int(n):,}" if math.isfinite(n) else "–"

    def wall(r: dict) -> str:
        w = _f(r.get("training_wall_s_mean"))
        return f"{w / 60:.3g} min" if math.isfinite(w) else "–"

    L = ["## PPO beside the EKM (Gymnasium, `snakemake -j2 rl`)", "",
         "Stable-baselines3's PPO trained on `hybridnav/TargetReaching-v0` (docs/gym.md; "
         "hyper-parameter rule and runs in results/reference/rl/README.md), tested as the EKMs are: "
         "the same 50-target test (noise seed 0, every training seed), the holdout set, and the "
         "first seed's policy in the variants of each scenario with the fused avoidance. "
         "Training wall time is the mean over seeds of one run on one core (torch on one thread); "
         "the EKMs' training steps are the paper's 100,000 (their wall time is in the provenance above).",
         "",
         "| Controller | Training steps | Training wall | E [mm] | Stopped | P(10 mm) | T(10 mm) | "
         "Holdout E [mm] | Scenario success | At fault per run |",
         "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        name = f"**{r['controller']}**" if r.get("kind") == "ppo" else r["controller"]
        L.append(f"| {name} | {steps(r)} | {wall(r)} | {ci(r, 'E', 1000, unit_suffix='_m')} | "
                 f"{pct(r, 'stopped_frac')} | {ci(r, 'P_10mm')} | {ci(r, 'T_10mm')} | "
                 f"{ci(r, 'holdout_E', 1000, unit_suffix='_m')} | {pct(r, 'success_rate')} | "
                 f"{ci(r, 'contacts_at_fault')} |")
    png = rl_dir / "ppo_vs_steps.png"
    L += ["", "### E and T(10 mm) against training steps", "",
          f"![PPO and the EKMs against training steps]({_rel(png, out)})" if png.is_file()
          else f"(missing: {_rel(png, out)})", ""]
    return "\n".join(L)


EKM_PLUS_STUDY = Path("benchmarks/studies/ekm_plus")


def _farthest_ends(ext: Path, final_step: int) -> dict[str, float]:
    """The largest final error [m] over every target of every seed, per method and target
    set (the final map's test and its holdout run; issue 27's "no target left far")."""
    import pandas as pd

    out: dict[str, float] = {}
    for which, name in (("test", f"step{final_step}.parquet"), ("holdout", "holdout.parquet")):
        for p in sorted(ext.glob(f"eval/*/seed*/{name}")):
            err = pd.read_parquet(p, columns=["final_error_m"])["final_error_m"].max()
            key = f"{p.parent.parent.name} {which}"
            out[key] = max(out.get(key, 0.0), float(err))
    return out


_ABSENT = object()  # a key a config leaves out


def _config_blocks(path: Path) -> dict:
    """A run's config.yaml as a dict whose ekm, training and architecture entries are dicts;
    an unreadable or malformed file is a DataError naming it."""
    import yaml

    try:
        data = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as e:
        raise DataError(f"{path}: cannot read the run's config ({e})") from None
    if not isinstance(data, dict) or not all(isinstance(data.get(b) or {}, dict)
                                             for b in ("ekm", "training", "architecture")):
        raise DataError(f"{path}: not a run config (a mapping with ekm, training and architecture mappings)")
    return {**data, **{b: data.get(b) or {} for b in ("ekm", "training", "architecture")}}


SCENARIO_ORDER = ("static_obstacle", "moving_obstacle", "changed_environment")


# The scenario-chosen phases of the study: (its tables' stem, the value's column, the table's
# heading, the value's header); each ``<stem>.csv`` (EKM+) and ``<stem>_alone.csv`` (the faithful
# maps), and, where the phase read them too, ``<stem>_targets.csv`` (the validation targets)
SCENARIO_PHASES = (
    ("avoidance_gain", "gain", "The avoidance gain (phase 6: `architecture.avoidance_gain`", "Gain"),
    ("reverse_cap", "cap", "The backward-speed cap (phase 7: `architecture.reverse_speed_cap_units`, "
     "0: none; E, stopped and T(10 mm) on the validation targets", "Cap [units]"),
    ("ahead", "bearing", "Training checkpoints ahead (phase 8: `training.around_bearing_max_rad` [rad], "
     "π: all round; E, stopped and T(10 mm) on the validation targets", "Bearing [rad]"),
    ("rear_gain", "rear_gain", "The rear sensors' weights (phase 9: `architecture.avoidance_rear_gain`, "
     "1: the robot file's Z", "Rear gain"),
)


def _phase_table(study: Path, stem: str, col: str, heading: str, header: str) -> list[str]:
    """One scenario-chosen phase's rows: the success rate of each value in each scenario over
    the validation maps' validation variants (and, with a targets table, the mean validation
    E, stopped and T(10 mm) of its maps); nothing when the study has not run."""
    import pandas as pd

    def read(f: Path, cols: tuple[str, ...], what: str):
        try:
            d = pd.read_csv(f)
            for c in cols:
                d[c] = pd.to_numeric(d[c], errors="raise")
            return d
        except (OSError, ValueError, TypeError, KeyError, pd.errors.ParserError) as e:
            raise DataError(f"{f}: not the {what} table ({e})") from None

    tf = study / f"{stem}_targets.csv"
    targets = None
    if tf.is_file():
        t_cols = ("E_mm", "stopped", "T10")
        targets = read(tf, (col, *t_cols), f"{stem.replace('_', '-')} targets")
        targets = targets.groupby(col)[list(t_cols)].mean()
    extra = ("E [mm]", "Stopped", "T(10 mm)") if targets is not None else ()
    out = []
    for name, what in ((f"{stem}.csv", "EKM+"), (f"{stem}_alone.csv", "the faithful maps, alone")):
        f = study / name
        if not f.is_file():
            continue
        what_table = stem.replace("_", "-")
        d = read(f, (col, "success", "variants"), what_table)
        try:
            rate = d.groupby([col, "scenario"])[["success", "variants"]].sum()
        except KeyError as e:
            raise DataError(f"{f}: not the {what_table} table ({e})") from None
        rate = (rate.success / rate.variants).unstack("scenario")
        if not out:
            out += [f"### {heading}; validation seeds 10–14, the scenarios' validation variants)", "",
                    f"| Maps | {header} | " + " | ".join((*SCENARIO_ORDER, *extra)) + " |",
                    "|---|---|" + "---|" * (len(SCENARIO_ORDER) + len(extra))]
        for g, r in rate.iterrows():
            cells = [f"{r[s]:.2f}" if s in r and pd.notna(r[s]) else "–" for s in SCENARIO_ORDER]
            if extra:
                t = targets.loc[g] if what == "EKM+" and g in targets.index else None
                cells += ([f"{v:.{n}f}" if pd.notna(v) else "–" for v, n in ((t.E_mm, 2), (t.stopped, 3), (t.T10, 2))]
                          if t is not None else ["–"] * 3)
            out.append(f"| {what} | {g:g} | " + " | ".join(cells) + " |")
    return out + [""] if out else []


def _phase_tables(study: Path) -> list[str]:
    """The tables of the scenario-chosen phases (SCENARIO_PHASES: 6, the avoidance gain; 7,
    the backward-speed cap; 8, training checkpoints ahead; 9, the rear weights), each only where
    the study has run."""
    return [line for spec in SCENARIO_PHASES for line in _phase_table(study, *spec)]


def ekm_plus_section(ext_dir: str | Path, bands: dict[str, dict], out: str | Path,
                     study: str | Path = EKM_PLUS_STUDY) -> str:
    """"Beyond the paper: EKM+" (``snakemake -j2 ekm_plus``, workflow/rules/ekm_plus.smk):
    EKM+'s own scorecard against the paper's numbers (its run's metrics and check table),
    issue 27's bars as measured, the ablation of the study (``study``/results.csv, validation;
    test_results*.csv, the test set) and EKM+'s figures."""
    from hybridnav.analysis.report import scorecard

    ext, out, study = Path(ext_dir), Path(out), Path(study)
    metrics = _load(ext / "aggregate" / "metrics.json", "EKM+ metrics")
    checks = _load(ext / "check.json", "EKM+ check table")
    if not isinstance(checks, list):
        raise DataError(f"{ext / 'check.json'}: not a check list")
    meta = metrics.get("meta", {})
    ekm, run, faithful_run = {}, {}, {}
    cfg_path = ext / "config.yaml"
    if cfg_path.is_file():
        run = _config_blocks(cfg_path)
        ekm = run.get("ekm", {})
        faithful = ext.parent / "config.yaml"  # the faithful run's, beside results/extended/
        if faithful.is_file():
            faithful_run = _config_blocks(faithful)
    import dataclasses

    from hybridnav.control.ekm import EKMConfig

    # the EKM+ keys: the fields left out of a config while they hold the paper's default
    keys = [f.name for f in dataclasses.fields(EKMConfig) if f.metadata.get("omit_default")]

    def yaml_value(v):
        return str(v).lower() if isinstance(v, bool) else str(v)

    shown = ", ".join([f"`{k}: {yaml_value(ekm[k])}`" for k in keys if k in ekm]
                      # and the training and architecture keys EKM+ sets apart from the faithful run
                      # (a key the faithful config leaves out, at its default there, is shown;
                      # without the faithful run's config beside it, none is)
                      + [f"`{b}.{k}: {yaml_value(v)}`" for b in ("training", "architecture")
                         for k, v in run.get(b, {}).items()
                         if faithful_run and faithful_run[b].get(k, _ABSENT) != v]
                      ) or "(config not found)"
    L = ["## Beyond the paper: EKM+", "",
         "The paper's EKM with the named extensions of `configs/extended.yaml` (DESIGN.md, README "
         "\"EKM+\"), each one key of the `ekm`, `training` or `architecture` block whose default is the paper's behaviour, picked on "
         "validation targets by the rule written before its rows ran "
         f"([{study}/README.md]({_rel(study / 'README.md', out)})): {shown}. The same DAG as the "
         "faithful run (workflow/rules/ekm_plus.smk), with its own reference "
         "(`results/reference/extended/`). Reported beside the faithful result, never in its place.",
         f"Seeds {meta.get('seeds')}, training steps {meta.get('final_step')}.", ""]
    card = scorecard(metrics, checks, bands)
    L += ["### EKM+ against the paper's numbers", ""] + card[3:]
    ind = metrics.get("methods", {}).get("indirect", {})

    def g(key, scale=1.0, digits=3):
        v = _f(ind.get(key))
        return f"{v * scale:.{digits}g}" if math.isfinite(v) else "–"

    far = _farthest_ends(ext, int(meta.get("final_step") or 0))
    hold = metrics.get("holdout", {}).get("indirect", {})

    def h(key, scale=1.0):
        v = _f(hold.get(key))
        return f"{v * scale:.3g}" if math.isfinite(v) else "–"

    scen = [f"{g(f'scenario_success_rate_{s}', 100)} %" for s in
            ("static_obstacle", "moving_obstacle", "changed_environment")]
    L += ["### Issue 27's bars (indirect EKM+)", "",
          "| Bar | Measured (test set) | Holdout set |", "|---|---|---|",
          f"| E ≤ 2 mm with ≥ 95 % stopped | E {g('E_final_m', 1000)} mm, stopped "
          f"{g('stopped_frac_final', 100)} % | E {h('E_m', 1000)} mm, stopped {h('stopped_frac', 100)} % |",
          f"| P(10 mm) ≥ 0.99 | {g('P_10mm')} | {h('P_10mm')} |",
          f"| T(10 mm) ≤ 10.0 steps/m | {g('T_10mm')} | {h('T_10mm')} |",
          "| No target ends farther than 25 mm | "
          + "; ".join(f"{k} {v * 1000:.3g} mm" for k, v in far.items() if k.endswith("test"))
          + " | " + "; ".join(f"{k} {v * 1000:.3g} mm" for k, v in far.items() if k.endswith("holdout")) + " |",
          f"| ≥ 90 % of the variants of each scenario (static / moving / changed) | {' / '.join(scen)} | – |",
          "| All three nominal runs succeed (static / moving / changed) | "
          + " / ".join({1.0: "succeeds", 0.0: "fails"}.get(_f(ind.get(f"scenario_success_{s}")), "–")
                       for s in ("static_obstacle", "moving_obstacle", "changed_environment")) + " | – |",
          ""]
    rows = []
    for p in [study / "results.csv", *sorted(study.glob("test_results*.csv"))]:
        if p.is_file():
            with p.open(newline="") as f:
                rows += list(csv.DictReader(f))
    if rows:
        L += ["### The ablation (the study's rows: validation seeds 10–14; test and holdout seeds 0–4)", "",
              "| Setting | Extensions | Method | Set | E [mm] | Stopped | P(10 mm) | T(10 mm) | "
              "Farthest end [mm] |", "|---|---|---|---|---|---|---|---|---|"]
        for r in rows:
            L.append(f"| {r.get('setting')} | {r.get('n_ext')} | {r.get('method')} | {r.get('set')} | "
                     f"{r.get('E_mm')} | {r.get('stopped')} | {r.get('P10')} | {r.get('T10')} | "
                     f"{r.get('far_end_mm')} |")
        L.append("")
    L += _phase_tables(study)
    figs = ext / "figures"
    L += ["### EKM+'s figures (the paper's figures, drawn for EKM+)", ""]
    for n, what in ((4, "E against training steps"), (5, "P(ε) and T(ε) after training"),
                    (6, "the neurons' (α_i, d_i), the map"), (7, "the static-obstacle run"),
                    (8, "the moving-obstacle run"), (9, "the changed-environment run")):
        png = figs / f"fig{n}.png"
        L += [f"![EKM+: {what}]({_rel(png, out)})" if png.is_file() else f"(missing: {_rel(png, out)})", ""]
    return "\n".join(L)
