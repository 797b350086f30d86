"""The generated results/REPORT.md (``hybridnav report``).

Inputs: the aggregate directory (``metrics.json``, ``scenarios.csv``), the figures
directory (``figN.png``), ``check.json`` (``hybridnav check --write``), the targets file
(the bands' wording), the effective config (its sha256 goes into the provenance), the
Snakemake benchmark directory (per-job wall times; optional) and the hand-written findings
(``--notes docs/findings.md``, their reference numbers filled in from ``--notes-reference``,
:mod:`hybridnav.analysis.findings`). Output: Markdown that opens with the scorecard (one
table: every paper band and claim, the paper's value, the reproduction with its 95 %
interval, reproduced or not), then the findings, the regression and metric checks, the
headline metrics with their spread across seeds, the scenario summaries, the figures
inline (links relative to the report), the sections beyond the paper and the provenance
(git commit, config hash, package versions, job and DAG wall time).
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
from importlib import metadata
from pathlib import Path
from typing import Any

from hybridnav.analysis.intervals import interval_keys
from hybridnav.core.provenance import git_revision

PACKAGES = ("hybridnav", "numpy", "pandas", "pyarrow", "pybullet", "matplotlib", "snakemake",
            "foxglove-sdk", "mcap", "scipy")
FIGURE_TITLES = {
    1: "the architecture", 2: "the indirect mapping U → M → C", 3: "the avoidance connections",
    4: "E against training steps", 5: "P(ε) and T(ε) after training",
    6: "the neurons' (α_i, d_i) after training", 7: "scenario 1: static obstacle",
    8: "scenario 2: moving obstacle", 9: "scenario 3: changed environment",
}


def _num(v: Any, scale: float = 1.0, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return f"{float(v) * scale:.{digits}g}"


def _sig(v: float | None, scale: float = 1.0) -> str:
    """Three significant digits, never an exponent: 22.5, 0.828, 5,593; '–' for None."""
    if v is None or not math.isfinite(v):
        return "–"
    x = float(v) * scale
    if abs(x) >= 1000:
        return f"{x:,.0f}"
    return f"{x:.3g}" if x == 0 or abs(x) >= 1e-3 else f"{x:.2e}"


def unit(measure: str, key: str) -> tuple[float, str]:
    """(scale, unit) that a measure of metric ``key`` is shown in: E in mm, d in m, T in
    steps/m, P and fractions plain; ratios and relative changes have no unit."""
    if measure in ("ratio", "rel_change"):
        return 1.0, ""
    if key.startswith("E_"):
        return 1000.0, "mm"
    if key.startswith("d_"):
        return 1.0, "m"
    if key.startswith("T_"):
        return 1.0, "steps/m"
    return 1.0, ""


def _with_unit(text: str, u: str) -> str:
    return text if not u or text == "–" else f"{text} {u}"


def _band_shown(b: dict, scale: float, u: str) -> str:
    lo, hi, gt = b.get("min"), b.get("max"), b.get("gt")
    s = lambda x: _sig(x, scale)  # noqa: E731
    if gt is not None:
        text = f"> {s(gt)}" + (f" and ≤ {s(hi)}" if hi is not None else "")
    elif lo is not None and hi is not None:
        text = f"[{s(lo)}, {s(hi)}]"
    else:
        text = f"≥ {s(lo)}" if lo is not None else f"≤ {s(hi)}"
    return _with_unit(text, u)


def _reproduced(c: dict) -> str:
    return "not run" if c["pass"] is None else ("yes" if c["pass"] else "**no**")


def _ci_text(c: dict, scale: float) -> str:
    return "" if c["ci_low"] is None else f" [{_sig(c['ci_low'], scale)}, {_sig(c['ci_high'], scale)}]"


def _stopped(metrics: dict, method: str) -> str:
    """', stopped 80 % [68, 91]' of a method's final maps ('' if metrics.json has no such key)."""
    d = metrics.get("methods", {}).get(method, {})
    f = d.get("stopped_frac_final")
    if f is None:
        return ""
    lo, hi = d.get("stopped_frac_final_ci_low"), d.get("stopped_frac_final_ci_high")
    interval = f" [{_sig(lo, 100)}, {_sig(hi, 100)}]" if lo is not None and hi is not None else ""
    return f"; stopped {_sig(f, 100)} %{interval}"


def scorecard(metrics: dict, checks: list[dict], bands: dict[str, dict]) -> list[str]:
    """REPORT.md's opening table: every paper band and claim, the paper's value, the
    reproduction with its 95 % interval over seeds, the band and whether it is reproduced."""
    from hybridnav.analysis.check import (
        CLAIMS,
        SCENARIO_CLAIM,
        failed_gates,
        reproduced_text,
        verdict,
    )

    L = ["## Scorecard: the paper's numbers and claims", "",
         "Every number and claim of the paper that the check tests (`configs/paper_targets.yaml`, and "
         "`CLAIMS` in `hybridnav/analysis/check.py`): the paper's value, this run's with its 95 % "
         "bootstrap interval over seeds (– where there is none), and whether it is reproduced (inside the "
         "band). E is the error after the robot has come to a stop; the fraction of targets at which it "
         "stopped (before the step cap) stands beside it. These are outcomes, never gates: the exit code "
         "of `hybridnav check` follows only the regression against `results/reference/` and the metrics' "
         "presence (see the checks after the findings).", "",
         "| The paper's number or claim | Paper | Reproduction [95 % interval] | Reproduced if | Reproduced |",
         "|---|---|---|---|---|"]
    for c in checks:
        kind, _, name = c["name"].partition(":")
        if kind == "paper":
            b = bands.get(name)
            if b is None:
                L.append(f"| `{name}` | {_sig(c['paper'])} | {_sig(c['measured'])}{_ci_text(c, 1.0)} | "
                         f"{c['band']} | {_reproduced(c)} |")
                continue
            scale, u = unit(b["measure"], b["of"][0].partition(".")[2])
            cell = _with_unit(_sig(c["measured"], scale), u) + _ci_text(c, scale)
            method, _, key = b["of"][0].partition(".")
            if b["measure"] == "value" and key == "E_final_m":
                cell += _stopped(metrics, method)
            claim = (b.get("claim") or name).replace("|", "\\|")
            L.append(f"| {claim} (`{name}`) | {_with_unit(_sig(c['paper'], scale), u)} | {cell} | "
                     f"{_band_shown(b, scale, u)} | {_reproduced(c)} |")
        elif kind == "claim" and name in CLAIMS:
            spec = CLAIMS[name]
            scale, u = unit("diff", spec["key"])
            what = "indirect − direct" if spec["key"].startswith("P") else "direct − indirect"
            cell = f"{what}: " + _with_unit(_sig(c["measured"], scale), u) + _ci_text(c, scale)
            op = ">" if c["band"].startswith(">") and not c["band"].startswith(">=") else "≥"
            L.append(f"| {spec['claim']} (`{name}`) | {_with_unit(_sig(c['paper'], scale), u)} | {cell} | "
                     f"{op} 0 | {_reproduced(c)} |")
        elif kind == "claim" and name.startswith("scenario_"):
            sc = name.removeprefix("scenario_").removesuffix("_indirect_succeeds")
            d = metrics.get("methods", {}).get("indirect", {})
            nominal = "–" if c["measured"] is None else ("succeeds" if c["measured"] == 1 else "fails")
            rate = d.get(f"scenario_success_rate_{sc}")
            variants = ""
            if rate is not None:
                lo, hi = d.get(f"scenario_rate_ci_low_{sc}"), d.get(f"scenario_rate_ci_high_{sc}")
                interval = f" [{_sig(lo, 100)}, {_sig(hi, 100)}]" if lo is not None and hi is not None else ""
                variants = f"; variants {_sig(rate, 100)} %{interval}"
            L.append(f"| {SCENARIO_CLAIM.format(scenario=sc)} (`{name}`) | completes | nominal run "
                     f"{nominal}{variants} | the nominal run succeeds | {_reproduced(c)} |")
    L += ["", reproduced_text(checks).capitalize() + ".", ""]
    bad = failed_gates(checks)
    ci_lines = verdict(checks)[1:]
    L += ["What sets the exit code: " + "; ".join(ci_lines)
          + (f". **{len(bad)} failed**: " + ", ".join(f"`{c['name']}`" for c in bad) if bad else
             ". None failed."), ""]
    return L


def holdout_section(metrics: dict) -> list[str]:
    """The final maps on the holdout targets beside the test's numbers (nothing when the run
    has no holdout evaluations): a check that the test's numbers are not its targets' luck."""
    h = metrics.get("holdout") or {}
    if not h:
        return []
    seed = metrics.get("meta", {}).get("holdout_seed")
    n = metrics.get("meta", {}).get("holdout_n_targets", 50)

    def cell(d: dict, key: str, scale: float = 1.0) -> str:
        lo, hi = (d.get(k) for k in interval_keys(key))
        if lo is None:  # a holdout written before issue 30: E_m_ci_low (docs/formats.md)
            lo, hi = d.get(f"{key}_ci_low"), d.get(f"{key}_ci_high")
        interval = f" [{_sig(lo, scale)}, {_sig(hi, scale)}]" if lo is not None and hi is not None else ""
        return _sig(d.get(key), scale) + interval

    L = ["### The same numbers on a second target set", "",
         f"The final map of every trial on another {n} targets of the same region (config `holdout`, "
         f"seed {seed}), which no choice ever saw: if the test's numbers were the luck of its "
         "targets, they would differ here. Mean [95 % interval] over seeds.", "",
         "| Method | Set | E [mm] | stopped [%] | P(10 mm) | T(10 mm) [steps/m] |", "|---|---|---|---|---|---|"]
    for m in sorted(h, key=lambda name: (name != "indirect", name)):  # the paper's method first
        d, t = h[m], metrics.get("methods", {}).get(m, {})
        L.append(f"| {m} | test | {cell(t, 'E_final_m', 1000) if 'E_final_m' in t else '–'} | "
                 f"{cell(t, 'stopped_frac_final', 100)} | {cell(t, 'P_10mm')} | {cell(t, 'T_10mm')} |")
        L.append(f"| {m} | holdout | {cell(d, 'E_m', 1000)} | {cell(d, 'stopped_frac', 100)} | "
                 f"{cell(d, 'P_10mm')} | {cell(d, 'T_10mm')} |")
    return L + [""]


def git_commit(cwd: str | Path = ".") -> str:
    rev, dirty = git_revision(cwd)
    if rev == "unknown":
        return "unknown (not a git checkout)"
    return rev + (" (with uncommitted changes)" if dirty == "true" else "")


def sha256(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def versions() -> dict[str, str]:
    out = {}
    for p in PACKAGES:
        try:
            out[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            out[p] = "not installed"
    return out


RUN_GAP_S = 60.0  # [s] benchmark files further apart than this belong to different DAG runs


def wall_times(bench_dir: str | Path) -> dict[str, float] | None:
    """From Snakemake benchmark TSVs: number of jobs, sum of job seconds and the DAG span
    (latest file end minus earliest job start, from file mtimes and their 's' column) of
    the latest run. Files left by an earlier run (jobs that were up to date this time)
    are not counted: the jobs are grouped into runs wherever nothing ran for more than
    RUN_GAP_S seconds, and only the last group is reported; ``earlier_jobs`` says how many
    files were left out (on a cluster, a queue wait longer than that also splits a run)."""
    files = sorted(Path(bench_dir).rglob("*.tsv")) if Path(bench_dir).is_dir() else []
    jobs = []  # (start, end, seconds)
    for f in files:
        try:
            with f.open() as fh:
                rows = list(csv.DictReader(fh, delimiter="\t"))
            s = float(rows[-1]["s"])
        except (OSError, KeyError, ValueError, IndexError):
            continue
        if not math.isfinite(s) or s < 0:
            continue
        end = f.stat().st_mtime
        jobs.append((end - s, end, s))
    if not jobs:
        return None
    jobs.sort()
    run, reach = [], -math.inf
    for job in jobs:
        if job[0] > reach + RUN_GAP_S:  # nothing ran in between: a new run starts
            run = []
        run.append(job)
        reach = max(reach, job[1])
    return {"jobs": len(run), "job_seconds": sum(j[2] for j in run),
            "dag_seconds": max(j[1] for j in run) - min(j[0] for j in run),
            "earlier_jobs": len(jobs) - len(run)}


def _read_csv(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    with path.open() as fh:
        return list(csv.DictReader(fh))


def bands_by_name(targets: str | Path | None) -> dict[str, dict]:
    """The targets file's bands by name ({} without a targets file)."""
    if not targets:
        return {}
    from hybridnav.analysis.check import load_targets

    return {b["name"]: b for b in load_targets(targets)}


def render(metrics: dict, checks: list[dict], scenarios: list[dict], figures: Path, out: Path,
           bands: dict[str, dict], provenance: dict[str, Any], notes: str = "",
           extra_sections: list[str] = (), after_scorecard: list[str] = ()) -> str:
    """REPORT.md: the scorecard, the findings (``notes``, already rendered), the other
    checks, the headline metrics, the scenarios, the figures, ``extra_sections`` and the
    provenance. ``bands``: the targets file's bands by name (their wording and units)."""
    from hybridnav.analysis.check import status

    L: list[str] = []
    meta = metrics.get("meta", {})
    L += ["# Reproduction report: Low, Leow & Ang (AAMAS 2002)", "",
          "Generated by `hybridnav report` from the Snakemake DAG (`snakemake -j2`); do not edit.",
          f"Seeds: {meta.get('seeds')} ({meta.get('n_seeds')} per method); training steps: "
          f"{meta.get('final_step')}; 'E at 50%' is the snapshot at step {meta.get('E_50k_step')}.", ""]
    L += scorecard(metrics, checks, bands)
    L += holdout_section(metrics)

    if notes.strip():
        L += [notes.strip(), ""]
    for section in after_scorecard:  # beyond the paper, after the faithful scorecard and its findings: EKM+
        L += [section.rstrip(), ""]

    other = [c for c in checks if c["name"].partition(":")[0] in ("regression", "metric", "ordering_ci")]
    if other:
        L += ["## The checks: regression against results/reference, the metrics, the orderings' intervals", "",
              "Regression: |x − reference| ≤ max(3 % of the reference, a small floor), compared only "
              "with a reference of the same config (`meta.config_fingerprint`): the DAG is deterministic, "
              "so any change of behaviour trips it. A run of `configs/paper.yaml` needs such a reference "
              "(a missing or stale one fails); another config has nothing to regress against. Metrics: "
              "every metric the bands and claims read is present and finite. These two set the exit code "
              "of `hybridnav check`. Orderings: whether the 95 % interval of each difference (> 0: "
              "indirect better) excludes zero; reported only.", "",
              "| Check | Measured | 95 % interval | Band | Result | Sets the exit code |",
              "|---|---|---|---|---|---|"]
        for c in other:
            interval = "–" if c["ci_low"] is None else f"[{_num(c['ci_low'], digits=4)}, {_num(c['ci_high'], digits=4)}]"
            band = c["band"].replace("|", "\\|")
            L.append(f"| `{c['name']}` | {_num(c['measured'], digits=4)} | {interval} | {band} | "
                     f"{status(c)} | {'yes' if c['gate'] else 'no'} |")
        L.append("")

    L += ["## Headline metrics (mean ± sample std [95 % bootstrap interval] over seeds)", "",
          "| Method | E final [mm] | stopped, final | E at 50% [mm] | P(10 mm) | T(10 mm) [steps/m] | "
          "max d_i, first seed [m] | max d_i, mean [m] |",
          "|---|---|---|---|---|---|---|---|"]
    for m, d in metrics.get("methods", {}).items():
        def pm(key: str, std: str, scale: float = 1.0, d: dict = d) -> str:
            ci_key = (key[:-2] + "_ci_{}_m") if key.endswith("_m") else key + "_ci_{}"
            ci_key = ci_key.replace("_mean_ci", "_ci")  # d_max_mean_m -> d_max_ci_low_m
            lo, hi = d.get(ci_key.format("low")), d.get(ci_key.format("high"))
            interval = f" [{_num(lo, scale)}, {_num(hi, scale)}]" if lo is not None and hi is not None else ""
            return f"{_num(d.get(key), scale)} ± {_num(d.get(std), scale, 2)}{interval}"
        L.append(f"| {m} | {pm('E_final_m', 'E_final_std_m', 1000)} | "
                 f"{pm('stopped_frac_final', 'stopped_frac_final_std') if 'stopped_frac_final' in d else '–'} | "
                 f"{pm('E_50k_m', 'E_50k_std_m', 1000)} | "
                 f"{pm('P_10mm', 'P_10mm_std')} | {pm('T_10mm', 'T_10mm_std')} | {_num(d.get('d_max_m'))} | "
                 f"{pm('d_max_mean_m', 'd_max_std_m')} |")
    L.append("")

    L += ["## Scenarios (§3.2)", ""]
    if scenarios:
        L += ["Path efficiency: the checkpoint polyline's length over the driven length; smoothness: "
              "mean |Δ wheel command| per 0.128 s sample [speed units] (`hybridnav/analysis/metrics.py`). The "
              "variants' success rate with its 95 % bootstrap interval over variants.", "",
              "| Method | Scenario | Success | Checkpoints | Contacts (at fault) | Final error [mm] | Time to goal [s] | "
              "Path [m] | Path efficiency | Min clearance [m] | Smoothness | Replans | Variants success rate |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in scenarios:
            ok = str(r.get("success")).lower() in ("true", "1", "1.0")
            L.append(f"| {r['method']} | {r['scenario']} | {'yes' if ok else '**no**'} | "
                     f"{r['n_checkpoints_reached']}/{r['n_checkpoints']} | {_contacts_cell(r)} | "
                     f"{_num(_f(r['final_error_m']), 1000)} | {_num(_f(r['time_to_goal_s']))} | "
                     f"{_num(_f(r['path_length_m']))} | {_num(_f(r.get('path_efficiency')))} | "
                     f"{_num(_f(r['min_clearance_m']))} | {_num(_f(r.get('smoothness_units')))} | "
                     f"{r['replans'] or '–'} | {_num(_f(r['variants_success_rate']))}"
                     f"{_interval(r)} (n = {r['n_variants'] or 0}) |")
    else:
        L.append("No scenario results.")
    L.append("")

    L += ["## Figures", ""]
    for n in range(1, 10):
        png = figures / f"fig{n}.png"
        rel = os.path.relpath(png, out.parent).replace(os.sep, "/")
        L += [f"### Fig. {n}: {FIGURE_TITLES[n]}", "",
              f"![Fig. {n}]({rel})" if png.is_file() else f"(missing: {rel})", ""]

    for section in extra_sections:  # beyond the paper: baselines, sweeps (hybridnav/analysis/beyond_paper.py)
        L += [section.rstrip(), ""]

    L += ["## Provenance", "", f"- git commit: `{provenance['commit']}`",
          f"- config: `{provenance['config']}`, sha256 `{provenance['config_sha256']}`",
          "- versions: " + ", ".join(f"{k} {v}" for k, v in provenance["versions"].items())]
    w = provenance.get("wall")
    if w:
        earlier = w.get("earlier_jobs", 0)
        left_out = (f"; {earlier} benchmark files of earlier runs left out" if earlier else "")
        L.append(f"- wall time of the latest Snakemake run: {w['dag_seconds'] / 60:.1f} min "
                 f"({w['jobs']} jobs, {w['job_seconds'] / 60:.1f} job-minutes; from the "
                 f"Snakemake benchmark files{left_out})")
    else:
        L.append("- wall time: no benchmark files")
    L.append("")
    return "\n".join(L)


def _contacts_cell(r: dict) -> str:
    """A scenario row's contacts, with those at fault in brackets where some were not."""
    n, k = _f(r.get("contacts")), _f(r.get("contacts_at_fault"))
    if not n:
        return "–"
    return f"{n:g}" if k is None or k != k or k == n else f"{n:g} ({k:g} at fault)"


def _interval(r: dict) -> str:
    lo, hi = _f(r.get("variants_success_ci_low")), _f(r.get("variants_success_ci_high"))
    return "" if lo is None or hi is None or lo != lo or hi != hi else f" [{_num(lo)}, {_num(hi)}]"


def _f(x: str | None) -> float | None:
    try:
        return float(x) if x not in (None, "") else None
    except ValueError:
        return None


def write_report(config: str | Path, aggregate: str | Path, figures: str | Path, check: str | Path,
                 out: str | Path, targets: str | Path | None = None,
                 benchmarks: str | Path | None = None, notes: str | Path | None = None,
                 baselines: str | Path | None = None, baselines_figures: str | Path | None = None,
                 sweeps: str | Path | None = None, sweeps_file: str | Path | None = None,
                 sweeps_spec=None, notes_reference: str | Path = "results/reference",
                 benchmark: str | Path | None = None, rl: str | Path | None = None,
                 extended: str | Path | None = None) -> Path:
    """Write REPORT.md to ``out`` (see the module docstring); ``sweeps_spec`` is the loaded
    ``sweeps_file`` (:func:`hybridnav.experiments.sweeps.load_sweeps`), needed with ``sweeps``.
    The numbers ``notes`` marks as quoted from the reference run are filled in from
    ``notes_reference`` (:mod:`hybridnav.analysis.findings`)."""
    from hybridnav.analysis import findings
    from hybridnav.analysis.check import CHECK_KEYS, load_json
    from hybridnav.core.errors import DataError

    aggregate, figures, out = Path(aggregate), Path(figures), Path(out)
    metrics = load_json(aggregate / "metrics.json", "metrics")
    try:
        checks = json.loads(Path(check).read_text())
    except (OSError, ValueError) as e:
        raise DataError(f"{check}: cannot read the check JSON ({e})") from e
    if not isinstance(checks, list) or not all(isinstance(c, dict) and tuple(c) == CHECK_KEYS for c in checks):
        raise DataError(f"{check}: not a check list of this version (keys {', '.join(CHECK_KEYS)}); "
                        "rerun hybridnav check --write")
    prov = {"commit": git_commit(), "config": str(config), "config_sha256": sha256(config),
            "versions": versions(), "wall": wall_times(benchmarks) if benchmarks else None}
    notes_text = ""
    if notes is not None:
        if not Path(notes).is_file():
            raise DataError(f"{notes}: notes file not found")
        if not Path(notes_reference).is_dir():
            raise DataError(f"{notes} quotes the reference run, but {notes_reference} is not there "
                            f"(results/reference/ is committed: git checkout -- results/reference)")
        notes_text = findings.render(Path(notes).read_text(), notes_reference, str(notes))
    extras = []
    if baselines is not None:
        from hybridnav.analysis.beyond_paper import baselines_section

        extras.append(baselines_section(baselines, baselines_figures or Path(baselines).parent / "figures", out))
    if sweeps is not None:
        from hybridnav.analysis.beyond_paper import sweeps_section

        if sweeps_file is None or sweeps_spec is None:
            raise DataError("--sweeps needs --sweeps-file (the sweeps file the run used)")
        extras.append(sweeps_section(sweeps, sweeps_spec, sweeps_file, out))
    if benchmark is not None:  # hybridnav worlds leaderboard (snakemake -j2 benchmark)
        from hybridnav.analysis.benchmark import benchmark_section

        extras.append(benchmark_section(benchmark, out))
    if rl is not None:  # PPO (snakemake -j2 rl; hybridnav/envs/ppo.py report)
        from hybridnav.analysis.beyond_paper import rl_section

        extras.append(rl_section(rl, out))
    after = []
    if extended is not None:  # EKM+ (snakemake -j2 ekm_plus), right after the faithful scorecard
        from hybridnav.analysis.beyond_paper import ekm_plus_section

        after.append(ekm_plus_section(extended, bands_by_name(targets), out))
    text = render(metrics, checks, _read_csv(aggregate / "scenarios.csv"), figures, out,
                  bands_by_name(targets), prov, notes_text, extras, after)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, out)
    return out
