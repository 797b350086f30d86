"""The metric check (``hybridnav check``): the paper's bands and claims are reported; only
what CI can vouch for sets the exit code.

Input: ``metrics.json`` from :mod:`hybridnav.analysis.aggregate` (``{"meta": ..., "methods":
{method: {key: float}}, "orderings": ..., "seed_values": ...}``); metric names below are
dotted, ``method.key``.

Each check is a dict with exactly the keys of :data:`CHECK_KEYS`: ``name``, ``paper`` (the
paper's value of the measured quantity, or None), ``measured`` (float, or None when
missing), ``ci_low`` / ``ci_high`` (its 95 % bootstrap interval over seeds, or None where
there is none), ``band`` (text: ``[lo, hi]``, ``>= lo``, ``<= hi``, ``> lo``, ``== v``,
``|x - ref| <= tol``, or what was not compared), ``pass`` (True / False, or None when
nothing was evaluated: a regression without a reference of this config, a band of a
method the run does not have) and ``gate`` (True: a failure sets the exit code).

The paper's numbers and orderings are outcomes that this pipeline *tests*, never
constraints on a config (issue 20): a band that vetoed a config would turn the search for
hyper-parameters into a search for the paper's conclusion. So:

1. ``paper:<name>``: the bands of ``configs/paper_targets.yaml``. Reported, never gate.
2. ``claim:<name>``: the paper's qualitative claims (:data:`CLAIMS`): indirect beats
   direct on E (lower) and T(10 mm) (lower) and is at least as good on P(10 mm) (>=: both
   may reach 1.0; the strictly-greater version is the band ``P_10mm_indirect_gt_direct``);
   every configured scenario of the indirect method succeeds. Reported, never gate.
3. ``ordering_ci:<name>``: whether the 95 % interval over seeds of each ordering's
   difference (metrics.json ``orderings``) excludes zero on the side of the paper's claim.
   Reported, never gate.
4. ``regression:<method>.<key>``: the run against ``reference/metrics.json``, when the two
   were made with the same config (``meta.config_fingerprint``,
   :meth:`hybridnav.experiments.config.ExperimentConfig.fingerprint`: the config's keys
   and the robot and world files' contents, not their paths). The DAG is deterministic, so
   a rerun of the same code gives the same numbers and any change of them is a change of
   behaviour: ``|measured - reference| <= max(rel * |reference|, floor)`` with
   :data:`REGRESSION_TOLERANCES` (3 % with floors of E 0.1 mm, P 0.01, T 0.2 steps/m,
   d 1 mm, stopped fraction 0.01; scenario success rates 0.05, one variant in 20). Gate.
   When the numbers change on purpose, refresh the reference (``snakemake -j2 reference``).

   **The paper run.** A run whose config fingerprint equals that of the shipped
   ``configs/paper.yaml`` (loaded from the checkout by ``hybridnav check``, which passes
   it here as ``paper_fingerprint``) must have a reference of the same fingerprint: a
   missing reference (``regression:reference``) or one made with another config
   (``regression:config``: the reference is stale) fails, and gates. A run of any other
   config (a reduced CI config, a user's own, ``--config seeds=...``) has nothing to
   regress against unless a reference of its own fingerprint is given: one
   ``regression:config`` / ``regression:reference`` item with ``pass`` None says so, and
   the exit is 0, so that a user's config never ends their DAG in a failure.
5. ``metric:<method>.<key>``: every metric a band or claim reads, for every method the run
   has, is present and finite (one ``metric:all`` item when they all are). Gate: a
   missing or non-finite headline metric is a broken run, whatever the config.

The exit is non-zero iff a check with ``gate`` fails (:func:`failed_gates`).
"""

from __future__ import annotations

import json
import math
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from hybridnav.analysis.intervals import interval_keys, statistic_ci
from hybridnav.core.config import read_yaml
from hybridnav.core.errors import ConfigError, DataError

CHECK_KEYS = ("name", "paper", "measured", "ci_low", "ci_high", "band", "pass", "gate")
MEASURES = ("value", "ratio", "diff", "rel_change")
# (key, relative tolerance, absolute floor) of the regression checks, per method: a few
# per cent, so that a real change trips them (issue 12), never the seeds' spread. A key
# the reference does not have is not compared.
REGRESSION_TOLERANCES: list[tuple[str, float, float]] = [
    ("E_final_m", 0.03, 0.0001),
    ("E_50k_m", 0.03, 0.0001),
    ("stopped_frac_final", 0.03, 0.01),
    ("P_5mm", 0.03, 0.01),
    ("P_10mm", 0.03, 0.01),
    ("P_25mm", 0.03, 0.01),
    ("T_5mm", 0.03, 0.2),
    ("T_10mm", 0.03, 0.2),
    ("T_25mm", 0.03, 0.2),
    ("d_max_mean_m", 0.03, 0.001),
]
SCENARIO_RATE_FLOOR = 0.05  # one variant in 20

# The paper's qualitative claims (§3.1, §3.2): name -> wording, the metric key the claim
# compares (its unit is the claim's), the paper's value of the measured difference (None
# if the paper gives none) and the metrics.json ordering holding its interval.
CLAIMS: dict[str, dict[str, Any]] = {
    "E_indirect_lt_direct": {
        "claim": "E after training: indirect lower than direct (3 mm against 8 mm)",
        "key": "E_final_m", "paper": 0.005, "ordering": "E_indirect_lt_direct"},
    "P_10mm_indirect_ge_direct": {
        "claim": "P(10 mm) after training: indirect at least as high as direct",
        "key": "P_10mm", "paper": None, "ordering": "P_10mm_indirect_gt_direct"},
    "T_10mm_indirect_lt_direct": {
        "claim": "T(10 mm) after training: indirect faster than direct (9 against 17.5 steps/m)",
        "key": "T_10mm", "paper": 8.5, "ordering": "T_10mm_indirect_lt_direct"},
}
SCENARIO_CLAIM = "§3.2: the indirect robot completes the scenario ({scenario})"


def load_json(path: str | Path, what: str) -> dict:
    p = Path(path)
    if not p.is_file():
        raise DataError(f"{p}: {what} not found")
    try:
        data = json.loads(p.read_text())
    except ValueError as e:
        raise DataError(f"{p}: {what} is not valid JSON ({e})") from e
    if not isinstance(data, dict) or not isinstance(data.get("methods"), dict):
        raise DataError(f"{p}: {what}: expected an object with a 'methods' mapping")
    return data


def load_targets(path: str | Path) -> list[dict]:
    """The bands of configs/paper_targets.yaml, validated (ConfigError naming the key)."""
    p = Path(path)
    data = read_yaml(p, "targets file")
    if "claims" in data:
        raise ConfigError(f"{p}: claims: no longer read: the claims are reported, never "
                          "gates (hybridnav/analysis/check.py, CLAIMS); remove the key")
    extra = set(data) - {"bands"}
    if extra:
        raise ConfigError(f"{p}: unknown key(s) {sorted(extra)} (allowed: ['bands'])")
    bands = data.get("bands")
    if not isinstance(bands, list):
        raise ConfigError(f"{p}: bands: expected a list")
    allowed = {"name", "claim", "measure", "of", "paper", "min", "max", "gt"}
    for i, b in enumerate(bands):
        where = f"{p}: bands[{i}]"
        if not isinstance(b, dict):
            raise ConfigError(f"{where}: expected a mapping")
        extra = set(b) - allowed
        if extra:
            raise ConfigError(f"{where}: unknown key(s) {sorted(extra)} (allowed: {sorted(allowed)})")
        if not isinstance(b.get("name"), str):
            raise ConfigError(f"{where}.name: expected a string")
        if b.get("measure") not in MEASURES:
            raise ConfigError(f"{where}.measure: {b.get('measure')!r} (allowed: {', '.join(MEASURES)})")
        n = 1 if b["measure"] == "value" else 2
        of = b.get("of")
        if not (isinstance(of, list) and len(of) == n and all(isinstance(x, str) and "." in x for x in of)):
            raise ConfigError(f"{where}.of: expected a list of {n} dotted metric names")
        if not any(k in b for k in ("min", "max", "gt")):
            raise ConfigError(f"{where}: needs at least one of min, max, gt")
        for k in ("min", "max", "gt", "paper"):
            v = b.get(k)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))):
                raise ConfigError(f"{where}.{k}: expected a number, got {v!r}")
    return bands


def lookup(metrics: dict, dotted: str) -> float | None:
    """metrics['methods'][method][key] for 'method.key'; None if missing or not finite."""
    method, _, key = dotted.partition(".")
    v = metrics.get("methods", {}).get(method, {}).get(key)
    if v is None or isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        return None
    return float(v)


def measure(kind: str, values: list[float | None]) -> float | None:
    if any(v is None for v in values):
        return None
    a = values[0]
    if kind == "value":
        return a
    b = values[1]
    if kind == "diff":
        return a - b
    if b == 0:
        return None
    return a / b if kind == "ratio" else abs(a - b) / abs(b)


def _mean(x, axis=-1):
    return np.mean(x, axis=axis)


# The band measures as statistics of the per-seed samples (one array per dotted key).
STATISTICS = {
    "value": _mean,
    "ratio": lambda a, b, axis=-1: _mean(a, axis) / _mean(b, axis),
    "diff": lambda a, b, axis=-1: _mean(a, axis) - _mean(b, axis),
    "rel_change": lambda a, b, axis=-1: np.abs(_mean(a, axis) - _mean(b, axis)) / np.abs(_mean(b, axis)),
}


def ci_keys(key: str) -> tuple[str, str] | None:
    """The metrics.json keys of ``key``'s interval over seeds (aggregate.headline), or None
    where it has none (``d_max_m`` is the first seed's map; a nominal scenario run)."""
    if key == "d_max_m" or (key.startswith("scenario_success_") and not key.startswith("scenario_success_rate_")):
        return None
    if key == "d_max_mean_m":
        return "d_max_ci_low_m", "d_max_ci_high_m"
    if key.startswith("scenario_success_rate_"):
        sc = key.removeprefix("scenario_success_rate_")
        return f"scenario_rate_ci_low_{sc}", f"scenario_rate_ci_high_{sc}"
    return interval_keys(key)


def _finite(v: Any) -> float | None:
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    return float(v) if ok else None


def value_interval(metrics: dict, dotted: str) -> tuple[float | None, float | None]:
    """The interval metrics.json gives the mean ``method.key``: (None, None) if none."""
    method, _, key = dotted.partition(".")
    keys = ci_keys(key)
    if keys is None:
        return None, None
    d = metrics.get("methods", {}).get(method, {})
    lo, hi = _finite(d.get(keys[0])), _finite(d.get(keys[1]))
    return (lo, hi) if lo is not None and hi is not None else (None, None)


def band_interval(metrics: dict, b: dict) -> tuple[float | None, float | None]:
    """The 95 % bootstrap interval of a band's measure over seeds: for ``value`` the
    metric's own interval; for two metrics a bootstrap of the same statistic over
    metrics.json ``seed_values`` (seeds of one method resampled together, two methods'
    seeds each on their own). (None, None) where the per-seed values are not there (a
    metrics.json older than them, or ``d_max_m``, one seed's map)."""
    if b["measure"] == "value":
        lo, hi = value_interval(metrics, b["of"][0])
        if lo is not None:
            return lo, hi
        if ci_keys(b["of"][0].partition(".")[2]) is None:
            return None, None
    sv = metrics.get("seed_values") or {}
    samples = []
    for dotted in b["of"]:
        method, _, key = dotted.partition(".")
        vals = (sv.get(method) or {}).get(key)
        if not isinstance(vals, list):
            return _ordering_interval(metrics, b)
        samples.append([math.nan if _finite(v) is None else float(v) for v in vals])
    paired = len({d.partition(".")[0] for d in b["of"]}) == 1 and len(samples) > 1
    r = statistic_ci(samples, STATISTICS[b["measure"]], paired=paired)
    lo, hi = _finite(r["ci_low"]), _finite(r["ci_high"])
    return (lo, hi) if lo is not None and hi is not None else (None, None)


def _ordering_interval(metrics: dict, b: dict) -> tuple[float | None, float | None]:
    """Without per-seed values: a difference of one metric between two methods is one of
    metrics.json's orderings when their ``meaning`` is that difference."""
    if b["measure"] != "diff":
        return None, None
    (m1, _, k1), (m2, _, k2) = (d.partition(".") for d in b["of"])
    for o in (metrics.get("orderings") or {}).values():
        if k1 == k2 == o.get("metric") and o.get("meaning") == f"mean({m1}) - mean({m2})":
            lo, hi = _finite(o.get("ci_low")), _finite(o.get("ci_high"))
            if lo is not None and hi is not None:
                return lo, hi
    return None, None


def band_text(b: dict) -> str:
    lo, hi, gt = b.get("min"), b.get("max"), b.get("gt")
    if gt is not None:
        return f"> {gt:g}" + (f" and <= {hi:g}" if hi is not None else "")
    if lo is not None and hi is not None:
        return f"[{lo:g}, {hi:g}]"
    return f">= {lo:g}" if lo is not None else f"<= {hi:g}"


def in_band(x: float | None, b: dict) -> bool:
    if x is None:
        return False
    lo, hi, gt = b.get("min"), b.get("max"), b.get("gt")
    return (lo is None or x >= lo) and (hi is None or x <= hi) and (gt is None or x > gt)


def _check(name: str, paper: float | None, measured: float | None, band: str, ok: bool | None,
           gate: bool, ci: tuple[float | None, float | None] = (None, None)) -> dict[str, Any]:
    return {"name": name, "paper": paper, "measured": measured, "ci_low": ci[0], "ci_high": ci[1],
            "band": band, "pass": None if ok is None else bool(ok), "gate": bool(gate)}


def _has_methods(metrics: dict, dotted: list[str]) -> bool:
    return all(d.partition(".")[0] in metrics.get("methods", {}) for d in dotted)


def paper_checks(metrics: dict, bands: list[dict]) -> list[dict]:
    """``paper:<name>`` for every band; ``pass`` None for a band of a method not run."""
    out = []
    for b in bands:
        x = measure(b["measure"], [lookup(metrics, k) for k in b["of"]])
        paper = b.get("paper")
        ran = _has_methods(metrics, b["of"])
        ci = band_interval(metrics, b) if x is not None else (None, None)
        out.append(_check(f"paper:{b['name']}", None if paper is None else float(paper), x,
                          band_text(b) if ran else band_text(b) + " (method not run)",
                          in_band(x, b) if ran else None, False, ci))
    return out


def claim_checks(metrics: dict) -> list[dict]:
    """``claim:<name>``: :data:`CLAIMS` when both methods ran (measured > 0 means indirect
    is better: direct − indirect for E and T, indirect − direct for P; the interval is the
    ordering's, metrics.json ``orderings``), and every scenario of the indirect method."""
    meths = metrics.get("methods", {})
    out = []
    if "indirect" in meths and "direct" in meths:
        for name, c in CLAIMS.items():
            key = c["key"]
            i, d = lookup(metrics, f"indirect.{key}"), lookup(metrics, f"direct.{key}")
            x = None if i is None or d is None else (i - d if key.startswith("P") else d - i)
            op = ">=" if name.endswith("_ge_direct") else ">"
            ok = x is not None and (x >= 0 if op == ">=" else x > 0)
            o = (metrics.get("orderings") or {}).get(c["ordering"]) or {}
            lo, hi = _finite(o.get("ci_low")), _finite(o.get("ci_high"))
            ci = (lo, hi) if x is not None and lo is not None and hi is not None else (None, None)
            out.append(_check(f"claim:{name}", c["paper"], x, f"{op} 0", ok, False, ci))
    meta = metrics.get("meta", {})
    if "indirect" in meta.get("scenario_methods", []) and "indirect" in meths:
        for sc in meta.get("scenarios", []):
            x = lookup(metrics, f"indirect.scenario_success_{sc}")
            out.append(_check(f"claim:scenario_{sc}_indirect_succeeds", 1.0, x, "== 1", x == 1.0, False))
    return out


def ordering_ci_checks(metrics: dict) -> list[dict]:
    """``ordering_ci:<claim>``: whether the 95 % bootstrap interval over seeds of the
    difference between the methods (metrics.json ``orderings``, hybridnav.analysis.aggregate;
    measured > 0 means indirect is better) lies above zero, i.e. whether the paper's
    ordering holds beyond the seed-to-seed spread. Reported, never a gate."""
    out = []
    for name, o in sorted((metrics.get("orderings") or {}).items()):
        d, lo, hi = _finite(o.get("diff")), _finite(o.get("ci_low")), _finite(o.get("ci_high"))
        ok = lo is not None and hi is not None and lo > 0
        band = ("95% CI [-, -]" if lo is None or hi is None else f"95% CI [{lo:.3g}, {hi:.3g}]") + " > 0"
        out.append(_check(f"ordering_ci:{name}", None, d, band, ok, False,
                          (lo, hi) if lo is not None and hi is not None else (None, None)))
    return out


def regression_checks(metrics: dict, reference: dict | None, paper_fingerprint: str | None = None,
                      paper_name: str = "configs/paper.yaml") -> list[dict]:
    """``regression:*`` against the reference (see the module docstring, item 4).
    ``paper_fingerprint``: the fingerprint of the shipped paper config (None: no run is
    taken for the paper run)."""
    mine = metrics.get("meta", {}).get("config_fingerprint")
    is_paper = paper_fingerprint is not None and mine == paper_fingerprint
    if reference is None:
        if is_paper:
            return [_check("regression:reference", None, None,
                           f"a reference of this run's config ({paper_name}, {mine}): none found", False, True)]
        return [_check("regression:reference", None, None,
                       "no reference: nothing to regress against (reported, exit 0)", None, False)]
    theirs = reference.get("meta", {}).get("config_fingerprint")
    if mine is not None and theirs is not None and mine != theirs:
        if is_paper:
            return [_check("regression:config", None, None,
                           f"reference config {theirs} != this run's {mine} ({paper_name}): the reference "
                           "is stale (refresh it: snakemake -j2 reference)", False, True)]
        return [_check("regression:config", None, None,
                       f"reference config {theirs}, this run's {mine} (not {paper_name}): nothing to "
                       "regress against (reported, exit 0)", None, False)]
    out = []
    for method, ref in sorted(reference.get("methods", {}).items()):
        keys = [(k, rel, f) for k, rel, f in REGRESSION_TOLERANCES if k in ref]
        keys += [(k, 0.0, SCENARIO_RATE_FLOOR) for k in sorted(ref)
                 if k.startswith("scenario_success_rate_")]
        for key, rel, floor in keys:
            r = lookup(reference, f"{method}.{key}")
            if r is None:
                continue
            tol = max(rel * abs(r), floor)
            x = lookup(metrics, f"{method}.{key}")
            ok = x is not None and abs(x - r) <= tol
            out.append(_check(f"regression:{method}.{key}", None, x,
                              f"|x - {r:.6g}| <= {tol:.3g}", ok, True))
    return out


def required_metrics(metrics: dict, bands: list[dict]) -> list[str]:
    """The dotted metrics the bands and claims read, for the methods the run has."""
    meths = metrics.get("methods", {})
    want = [k for b in bands for k in b["of"]]
    if "indirect" in meths and "direct" in meths:
        want += [f"{m}.{c['key']}" for c in CLAIMS.values() for m in ("indirect", "direct")]
    meta = metrics.get("meta", {})
    if "indirect" in meta.get("scenario_methods", []):
        want += [f"indirect.scenario_success_{sc}" for sc in meta.get("scenarios", [])]
    return [k for k in dict.fromkeys(want) if k.partition(".")[0] in meths]


def metric_checks(metrics: dict, bands: list[dict]) -> list[dict]:
    """``metric:<method>.<key>`` for each required metric that is missing or not finite
    (gate); one passing ``metric:all`` when there is none."""
    need = required_metrics(metrics, bands)
    out = []
    for dotted in need:
        if lookup(metrics, dotted) is None:
            method, _, key = dotted.partition(".")
            what = "missing" if key not in metrics["methods"][method] else "not finite"
            out.append(_check(f"metric:{dotted}", None, None, f"present and finite ({what})", False, True))
    return out or [_check("metric:all", None, None,
                          f"the {len(need)} metrics the bands and claims read are present and finite", True, True)]


def run_checks(metrics: dict, bands: list[dict], reference: dict | None,
               paper_fingerprint: str | None = None, paper_name: str = "configs/paper.yaml") -> list[dict]:
    return (paper_checks(metrics, bands) + claim_checks(metrics) + ordering_ci_checks(metrics)
            + regression_checks(metrics, reference, paper_fingerprint, paper_name)
            + metric_checks(metrics, bands))


def failed_gates(checks: list[dict]) -> list[dict]:
    """The checks that set the exit code: a gate that failed."""
    return [c for c in checks if c["gate"] and c["pass"] is False]


def status(c: dict) -> str:
    """PASS, FAIL (a gate failed: the exit is non-zero), miss (a band, claim or ordering
    not reproduced: reported only) or skip (nothing was evaluated)."""
    if c["pass"] is None:
        return "skip"
    if c["pass"]:
        return "PASS"
    return "FAIL" if c["gate"] else "miss"


def kind(c: dict) -> str:
    return c["name"].partition(":")[0]


def counts(checks: list[dict]) -> dict[str, tuple[int, int]]:
    """{kind: (passed, evaluated)} for paper, claim and ordering_ci."""
    out = {}
    for k in ("paper", "claim", "ordering_ci"):
        cs = [c for c in checks if kind(c) == k and c["pass"] is not None]
        out[k] = (sum(bool(c["pass"]) for c in cs), len(cs))
    return out


def reproduced_text(checks: list[dict]) -> str:
    n = counts(checks)
    return (f"{n['paper'][0]} of {n['paper'][1]} bands and {n['claim'][0]} of {n['claim'][1]} claims "
            f"reproduced; {n['ordering_ci'][0]} of {n['ordering_ci'][1]} orderings beyond the seeds' "
            "spread (their 95 % interval excludes zero)")


def verdict(checks: list[dict]) -> list[str]:
    """Three lines: what the paper's bands and claims say (never the exit code), the
    regression against the reference and the metrics' presence (the exit code)."""
    reg = [c for c in checks if kind(c) == "regression"]
    compared = [c for c in reg if c["name"] not in ("regression:config", "regression:reference")]
    if compared:
        bad = sum(c["pass"] is False for c in compared)
        reg_line = f"regression against the reference: {len(compared)} metrics compared, {bad} outside tolerance"
    else:
        reg_line = "regression against the reference: " + "; ".join(f"{c['band']}" for c in reg)
    met = [c for c in checks if kind(c) == "metric"]
    met_line = ("metrics: " + met[0]["band"] if met and met[0]["name"] == "metric:all"
                else f"metrics: {len(met)} missing or not finite")
    return ["paper: " + reproduced_text(checks) + " (reported; they never set the exit code)",
            reg_line, met_line]


def format_table(checks: list[dict]) -> str:
    def num(v: float | None) -> str:
        return "-" if v is None else f"{v:.6g}"

    def ci(c: dict) -> str:
        return "-" if c["ci_low"] is None else f"[{c['ci_low']:.4g}, {c['ci_high']:.4g}]"

    lines = [f"{'status':<6}  {'check':<48} {'measured':>12} {'95% interval':>22} {'paper':>10}  band"]
    for c in checks:
        lines.append(f"{status(c):<6}  {c['name']:<48} {num(c['measured']):>12} {ci(c):>22} "
                     f"{num(c['paper']):>10}  {c['band']}")
    lines += verdict(checks)
    bad = failed_gates(checks)
    for c in bad:
        lines.append(f"FAILED: {c['name']}: measured {num(c['measured'])}, {c['band']}")
    lines.append(f"exit {1 if bad else 0}: " + ("a regression or metric check failed" if bad else
                 "no regression or metric check failed (paper bands and claims never set it)"))
    return "\n".join(lines)


def write_json(path: str | Path, data: Any) -> None:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(f".{p.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(data, indent=2) + "\n")
    os.replace(tmp, p)


def _copy_all(pairs: list[tuple[Path, Path]], hint: str) -> list[Path]:
    """Copy every (source, destination) pair, each atomically (temporary name, rename),
    after checking that every source exists: a missing one is a DataError naming it and
    what to run (``hint``), before anything is written."""
    for src, _ in pairs:
        if not src.is_file():
            raise DataError(f"{src}: not found ({hint})")
    written = []
    for src, dst in pairs:
        dst.parent.mkdir(parents=True, exist_ok=True)
        tmp = dst.with_name(f".{dst.name}.tmp")
        shutil.copyfile(src, tmp)
        os.replace(tmp, dst)
        written.append(dst)
    return written


def update_reference(dest: str | Path, aggregate: str | Path, figures: str | Path,
                     report: str | Path) -> list[Path]:
    """Copy a run into dest/: metrics.json, REPORT.md, aggregate/*.csv, figures/fig*.png.
    ``report`` None (``--report none``): no REPORT.md (the EKM+ run's is the main one's)."""
    dest, aggregate, figures = Path(dest), Path(aggregate), Path(figures)
    pairs = [(aggregate / "metrics.json", dest / "metrics.json")]
    if report is not None and str(report).lower() != "none":
        pairs.append((Path(report), dest / "REPORT.md"))
    pairs += [(p, dest / "aggregate" / p.name) for p in sorted(aggregate.glob("*.csv"))]
    pairs += [(p, dest / "figures" / p.name) for p in sorted(figures.glob("fig*.png"))]
    return _copy_all(pairs, "run the DAG first: snakemake -j2")


def update_reference_extras(dest: str | Path, baselines: str | Path | None = None,
                            baselines_figures: str | Path | None = None,
                            sweeps: str | Path | None = None, rl: str | Path | None = None) -> list[Path]:
    """Copy the runs beyond the paper into dest/: ``baselines/`` (hybridnav compare's CSVs,
    metrics.json and baselines_pt.png), ``sweeps/`` (every sweep's CSVs and PNG) and ``rl/``
    (``snakemake -j2 rl``'s report, its selection and every run's train.json; the models
    themselves are not kept)."""
    dest = Path(dest)
    pairs: list[tuple[Path, Path]] = []
    if rl is not None:
        r = Path(rl)
        pairs += [(r / "report" / n, dest / "rl" / n) for n in
                  ("controllers.csv", "ppo_runs.csv", "ppo_vs_steps.png", "ppo_vs_steps.json")]
        pairs.append((r / "select" / "choice.json", dest / "rl" / "select" / "choice.json"))
        pairs += [(p, dest / "rl" / "select" / f"train_{p.parent.name}.json")
                  for p in sorted(r.glob("select/lr*/train.json"))]
        pairs += [(p, dest / "rl" / p.parent.parent.name / f"train_{p.parent.name}.json")
                  for p in sorted(r.glob("ppo_*/seed*/train.json"))]
    if baselines is not None:
        b = Path(baselines)
        pairs += [(p, dest / "baselines" / p.name) for p in sorted(b.glob("*.csv")) + [b / "metrics.json"]]
        fig = Path(baselines_figures or b.parent / "figures") / "baselines_pt.png"
        pairs.append((fig, dest / "baselines" / fig.name))
    if sweeps is not None:
        s = Path(sweeps)
        pairs += [(p, dest / "sweeps" / p.name) for p in sorted(s.glob("*.csv")) + sorted(s.glob("*.png"))]
    return _copy_all(pairs, "run the target first: snakemake -j2 baselines / sweeps / rl")
