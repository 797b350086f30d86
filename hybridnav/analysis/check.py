"""The metric check (``hybridnav check``): paper bands, regression tolerances, claims.

Input: ``metrics.json`` from :mod:`hybridnav.analysis.aggregate` (``{"meta": ..., "methods":
{method: {key: float}}}``); metric names below are dotted, ``method.key``.

Three kinds of check, each a dict with exactly the keys ``name``, ``paper`` (the paper's
value or None), ``measured`` (float or None when the metric is missing), ``band`` (a
string: ``[lo, hi]``, ``>= lo``, ``<= hi``, ``> lo``, ``== v`` or ``|x - ref| <= tol``),
``pass`` (bool) and ``strict`` (bool: a failure fails the exit):

1. ``paper:<name>``: the bands of ``configs/paper_targets.yaml``; ``strict`` as set there.
2. ``regression:<method>.<key>``: around ``reference/metrics.json`` when it exists and was
   made with the same config (``meta.config_fingerprint``; otherwise one non-strict
   ``regression:config`` failure says so and nothing else is compared). The DAG is
   deterministic, so a rerun of the same code gives the same numbers, and any change of
   the numbers is a change of behaviour: ``|measured - reference| <= max(rel * |reference|,
   floor)`` with :data:`REGRESSION_TOLERANCES` (3 % with floors of E 0.1 mm, P 0.01,
   T 0.2 steps/m, d 1 mm; scenario success rates 0.05, one variant in 20). Strict. When
   the numbers change on purpose, refresh the reference (``snakemake -j2 reference``).
3. ``claim:<name>``: the paper's qualitative claims: indirect beats direct
   on E (lower) and T(10 mm) (lower), and is at least as good on P(10 mm) (>=: both may
   reach 1.0; the strictly-greater version is the paper band ``P_10mm_indirect_gt_direct``);
   every configured scenario of the indirect method succeeds. A claim is strict unless
   ``claims:`` in ``configs/paper_targets.yaml`` sets ``strict: false`` for it; the same
   ratchet as the bands applies (strict as soon as the reproduction meets it, never back),
   so a claim the reproduction has never met is reported as failing without blocking CI,
   while one it has met can never silently regress.

4. ``ordering_ci:<name>``: the same orderings with their 95 % bootstrap interval over
   seeds (metrics.json ``orderings``): pass when the interval of the difference excludes
   zero on the side of the paper's claim. Reported only, never strict.

A missing measured value fails its check. The exit is non-zero iff a strict check fails.
"""

from __future__ import annotations

import json
import math
import os
import shutil
from pathlib import Path
from typing import Any

import yaml

from hybridnav.core.errors import ConfigError, DataError

CHECK_KEYS = ("name", "paper", "measured", "band", "pass", "strict")
MEASURES = ("value", "ratio", "diff", "rel_change")
# (key, relative tolerance, absolute floor) of the regression checks, per method: a few
# per cent, so that a real change trips them (issue 12), never the seeds' spread.
REGRESSION_TOLERANCES: list[tuple[str, float, float]] = [
    ("E_final_m", 0.03, 0.0001),
    ("E_50k_m", 0.03, 0.0001),
    ("P_5mm", 0.03, 0.01),
    ("P_10mm", 0.03, 0.01),
    ("P_25mm", 0.03, 0.01),
    ("T_5mm", 0.03, 0.2),
    ("T_10mm", 0.03, 0.2),
    ("T_25mm", 0.03, 0.2),
    ("d_max_mean_m", 0.03, 0.001),
]
SCENARIO_RATE_FLOOR = 0.05  # one variant in 20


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
    if not p.is_file():
        raise ConfigError(f"{p}: targets file not found")
    try:
        data = yaml.safe_load(p.read_text()) or {}
    except yaml.YAMLError as e:
        raise ConfigError(f"{p}: not valid YAML ({e})") from e
    bands = data.get("bands")
    if not isinstance(bands, list):
        raise ConfigError(f"{p}: bands: expected a list")
    allowed = {"name", "claim", "measure", "of", "paper", "min", "max", "gt", "strict"}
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
        if not (isinstance(of, list) and len(of) == n and all(isinstance(x, str) for x in of)):
            raise ConfigError(f"{where}.of: expected a list of {n} dotted metric names")
        if not any(k in b for k in ("min", "max", "gt")):
            raise ConfigError(f"{where}: needs at least one of min, max, gt")
        if not isinstance(b.get("strict"), bool):
            raise ConfigError(f"{where}.strict: expected true or false")
    return bands


def load_claims(path: str | Path) -> dict[str, bool]:
    """``claims:`` of configs/paper_targets.yaml: claim name -> strict (default: strict)."""
    p = Path(path)
    data = yaml.safe_load(p.read_text()) or {}
    claims = data.get("claims", {}) or {}
    if not isinstance(claims, dict):
        raise ConfigError(f"{p}: claims: expected a mapping of claim name to {{strict: bool}}")
    out = {}
    for name, spec in claims.items():
        if not isinstance(spec, dict) or set(spec) - {"strict", "note"} or not isinstance(
            spec.get("strict"), bool
        ):
            raise ConfigError(f"{p}: claims.{name}: expected {{strict: true|false, note: ...}}")
        out[str(name)] = spec["strict"]
    return out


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


def _check(name: str, paper: float | None, measured: float | None, band: str, ok: bool,
           strict: bool) -> dict[str, Any]:
    return {"name": name, "paper": paper, "measured": measured, "band": band, "pass": bool(ok),
            "strict": bool(strict)}


def paper_checks(metrics: dict, bands: list[dict]) -> list[dict]:
    out = []
    for b in bands:
        x = measure(b["measure"], [lookup(metrics, k) for k in b["of"]])
        paper = b.get("paper")
        out.append(_check(f"paper:{b['name']}", None if paper is None else float(paper), x,
                          band_text(b), in_band(x, b), b["strict"]))
    return out


def regression_checks(metrics: dict, reference: dict) -> list[dict]:
    mine = metrics.get("meta", {}).get("config_fingerprint")
    theirs = reference.get("meta", {}).get("config_fingerprint")
    if mine is not None and theirs is not None and mine != theirs:
        return [_check("regression:config", None, None,
                       f"reference config {theirs} == this run's {mine}", False, False)]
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


def claim_checks(metrics: dict, strict: dict[str, bool] | None = None) -> list[dict]:
    strict = strict or {}
    meths = metrics.get("methods", {})
    out = []
    if "indirect" in meths and "direct" in meths:
        for key, name, op in (("E_final_m", "E_indirect_lt_direct", ">"),
                              ("P_10mm", "P_10mm_indirect_ge_direct", ">="),
                              ("T_10mm", "T_10mm_indirect_lt_direct", ">")):
            i, d = lookup(metrics, f"indirect.{key}"), lookup(metrics, f"direct.{key}")
            # measured > 0 means indirect is better (lower E and T, higher P)
            x = None if i is None or d is None else (i - d if key.startswith("P") else d - i)
            ok = x is not None and (x > 0 if op == ">" else x >= 0)
            out.append(_check(f"claim:{name}", None, x, f"{op} 0", ok, strict.get(name, True)))
    meta = metrics.get("meta", {})
    if "indirect" in meta.get("scenario_methods", []):
        for sc in meta.get("scenarios", []):
            x = lookup(metrics, f"indirect.scenario_success_{sc}")
            name = f"scenario_{sc}_indirect_succeeds"
            out.append(_check(f"claim:{name}", None, x, "== 1", x == 1.0, strict.get(name, True)))
    return out


def ordering_ci_checks(metrics: dict) -> list[dict]:
    """``ordering_ci:<claim>``: whether the 95 % bootstrap interval over seeds of the
    difference between the methods (metrics.json ``orderings``, hybridnav.analysis.aggregate;
    measured > 0 means indirect is better) lies above zero, i.e. whether the paper's
    ordering holds beyond the seed-to-seed spread. Reported, never strict."""
    out = []
    for name, o in sorted((metrics.get("orderings") or {}).items()):
        d, lo, hi = o.get("diff"), o.get("ci_low"), o.get("ci_high")
        ok = lo is not None and hi is not None and lo > 0
        band = ("95% CI [-, -]" if lo is None or hi is None else f"95% CI [{lo:.3g}, {hi:.3g}]") + " > 0"
        out.append(_check(f"ordering_ci:{name}", None, d if isinstance(d, (int, float)) else None, band, ok,
                          False))
    return out


def run_checks(metrics: dict, bands: list[dict], reference: dict | None,
               claims: dict[str, bool] | None = None) -> list[dict]:
    checks = paper_checks(metrics, bands)
    if reference is not None:
        checks += regression_checks(metrics, reference)
    return checks + claim_checks(metrics, claims) + ordering_ci_checks(metrics)


def failed_strict(checks: list[dict]) -> list[dict]:
    return [c for c in checks if c["strict"] and not c["pass"]]


def format_table(checks: list[dict]) -> str:
    def num(v: float | None) -> str:
        return "-" if v is None else f"{v:.6g}"

    lines = [f"{'status':<6}  {'check':<48} {'measured':>12} {'paper':>10}  band"]
    for c in checks:
        status = "PASS" if c["pass"] else ("FAIL" if c["strict"] else "fail*")
        lines.append(f"{status:<6}  {c['name']:<48} {num(c['measured']):>12} {num(c['paper']):>10}  {c['band']}")
    bad = failed_strict(checks)
    soft = [c for c in checks if not c["pass"] and not c["strict"]]
    lines.append(f"{len(checks)} checks: {sum(c['pass'] for c in checks)} pass, {len(bad)} strict "
                 f"failure(s), {len(soft)} non-strict failure(s) (fail*: a band or claim not yet strict)")
    for c in bad:
        lines.append(f"FAILED: {c['name']}: measured {num(c['measured'])}, band {c['band']}")
    return "\n".join(lines)


def write_json(path: str | Path, data: Any) -> None:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(f".{p.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(data, indent=2) + "\n")
    os.replace(tmp, p)


def update_reference(dest: str | Path, aggregate: str | Path, figures: str | Path,
                     report: str | Path) -> list[Path]:
    """Copy a run into dest/: metrics.json, REPORT.md, aggregate/*.csv, figures/fig*.png."""
    dest, aggregate, figures, report = Path(dest), Path(aggregate), Path(figures), Path(report)
    pairs = [(aggregate / "metrics.json", dest / "metrics.json"), (report, dest / "REPORT.md")]
    pairs += [(p, dest / "aggregate" / p.name) for p in sorted(aggregate.glob("*.csv"))]
    pairs += [(p, dest / "figures" / p.name) for p in sorted(figures.glob("fig*.png"))]
    for src, _ in pairs:
        if not src.is_file():
            raise DataError(f"{src}: not found (run the DAG first: snakemake -j2)")
    written = []
    for src, dst in pairs:
        dst.parent.mkdir(parents=True, exist_ok=True)
        tmp = dst.with_name(f".{dst.name}.tmp")
        shutil.copyfile(src, tmp)
        os.replace(tmp, dst)
        written.append(dst)
    return written


def update_reference_extras(dest: str | Path, baselines: str | Path | None = None,
                            baselines_figures: str | Path | None = None,
                            sweeps: str | Path | None = None) -> list[Path]:
    """Copy the runs beyond the paper into dest/: ``baselines/`` (hybridnav compare's CSVs,
    metrics.json and baselines_pt.png) and ``sweeps/`` (every sweep's CSVs and PNG)."""
    dest = Path(dest)
    pairs: list[tuple[Path, Path]] = []
    if baselines is not None:
        b = Path(baselines)
        pairs += [(p, dest / "baselines" / p.name) for p in sorted(b.glob("*.csv")) + [b / "metrics.json"]]
        fig = Path(baselines_figures or b.parent / "figures") / "baselines_pt.png"
        pairs.append((fig, dest / "baselines" / fig.name))
    if sweeps is not None:
        s = Path(sweeps)
        pairs += [(p, dest / "sweeps" / p.name) for p in sorted(s.glob("*.csv")) + sorted(s.glob("*.png"))]
    for src, _ in pairs:
        if not src.is_file():
            raise DataError(f"{src}: not found (run the target first: snakemake -j2 baselines / sweeps)")
    written = []
    for src, dst in pairs:
        dst.parent.mkdir(parents=True, exist_ok=True)
        tmp = dst.with_name(f".{dst.name}.tmp")
        shutil.copyfile(src, tmp)
        os.replace(tmp, dst)
        written.append(dst)
    return written
