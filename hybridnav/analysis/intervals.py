"""Confidence intervals over seeds (or over scenario variants): a thin, deterministic
wrapper around :func:`scipy.stats.bootstrap`.

Every interval is a 95 % bootstrap interval (``CONFIDENCE``) of the mean, bias-corrected
and accelerated (BCa, scipy's default), from ``N_RESAMPLES`` resamples drawn by a
Generator seeded with ``SEED``, so the same values always give the same interval. With
one value there is no interval (NaN); with values that are all equal the interval is
that value. Where BCa is undefined (e.g. two distinct values among five, which makes its
acceleration degenerate) the percentile interval is used instead, and ``method`` says so.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

CONFIDENCE = 0.95
N_RESAMPLES = 9999
SEED = 20020715


def interval_keys(key: str) -> tuple[str, str]:
    """The names of ``key``'s interval in metrics.json (every section: ``methods``,
    ``holdout``): ``_ci_low`` / ``_ci_high`` before the unit suffix ``_m``
    (``E_final_m`` -> ``E_final_ci_low_m``), else after the key (``P_10mm_ci_low``)."""
    if key.endswith("_m"):
        return f"{key[:-2]}_ci_low_m", f"{key[:-2]}_ci_high_m"
    return f"{key}_ci_low", f"{key}_ci_high"


def _clean(values) -> np.ndarray:
    a = np.asarray(list(values), dtype=float)
    return a[np.isfinite(a)]


def mean_ci(values, confidence: float = CONFIDENCE) -> dict[str, float | str | int]:
    """``{"mean", "ci_low", "ci_high", "n", "method"}`` of the finite ``values``."""
    from scipy import stats

    a = _clean(values)
    n = int(a.size)
    if n == 0:
        return {"mean": math.nan, "ci_low": math.nan, "ci_high": math.nan, "n": 0, "method": "none"}
    m = float(a.mean())
    if n == 1:
        return {"mean": m, "ci_low": math.nan, "ci_high": math.nan, "n": 1, "method": "none"}
    if np.all(a == a[0]):
        return {"mean": m, "ci_low": m, "ci_high": m, "n": n, "method": "constant"}
    for method in ("BCa", "percentile"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = stats.bootstrap((a,), np.mean, confidence_level=confidence, n_resamples=N_RESAMPLES,
                                  method=method, rng=np.random.default_rng(SEED))
        lo, hi = float(res.confidence_interval.low), float(res.confidence_interval.high)
        if math.isfinite(lo) and math.isfinite(hi):
            return {"mean": m, "ci_low": lo, "ci_high": hi, "n": n, "method": method}
    return {"mean": m, "ci_low": math.nan, "ci_high": math.nan, "n": n, "method": "failed"}


def diff_ci(a, b, confidence: float = CONFIDENCE) -> dict[str, float | str | bool]:
    """The difference of means, mean(a) − mean(b), of two independent samples, with its
    bootstrap interval (each sample resampled on its own) and whether the interval
    excludes zero (``excludes_zero``)."""
    from scipy import stats

    x, y = _clean(a), _clean(b)
    if x.size == 0 or y.size == 0:
        return {"diff": math.nan, "ci_low": math.nan, "ci_high": math.nan, "excludes_zero": False,
                "method": "none"}
    d = float(x.mean() - y.mean())
    if x.size < 2 or y.size < 2:
        return {"diff": d, "ci_low": math.nan, "ci_high": math.nan, "excludes_zero": False,
                "method": "none"}
    if np.all(x == x[0]) and np.all(y == y[0]):
        return {"diff": d, "ci_low": d, "ci_high": d, "excludes_zero": d != 0, "method": "constant"}

    def stat(p, q, axis=-1):
        return np.mean(p, axis=axis) - np.mean(q, axis=axis)

    for method in ("BCa", "percentile"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = stats.bootstrap((x, y), stat, confidence_level=confidence, n_resamples=N_RESAMPLES,
                                  method=method, rng=np.random.default_rng(SEED))
        lo, hi = float(res.confidence_interval.low), float(res.confidence_interval.high)
        if math.isfinite(lo) and math.isfinite(hi):
            return {"diff": d, "ci_low": lo, "ci_high": hi, "excludes_zero": bool(lo > 0 or hi < 0),
                    "method": method}
    return {"diff": d, "ci_low": math.nan, "ci_high": math.nan, "excludes_zero": False, "method": "failed"}


def statistic_ci(samples, statistic, paired: bool = False,
                 confidence: float = CONFIDENCE) -> dict[str, float | str]:
    """The 95 % bootstrap interval of ``statistic(*samples)`` for any statistic of one or
    more samples (``statistic`` takes one array per sample and ``axis``, as
    :func:`scipy.stats.bootstrap` passes them). With ``paired``, the samples are the same
    units measured several ways (one value per seed each) and are resampled together;
    otherwise each is resampled on its own (two methods' independent seeds, as
    :func:`diff_ci`). Non-finite values are dropped (with ``paired``, the whole unit).
    Returns ``{"value", "ci_low", "ci_high", "method"}``; no interval (NaN) with fewer
    than two values in a sample or where the statistic is not finite."""
    from scipy import stats

    arrays = [np.asarray(list(s), dtype=float) for s in samples]
    if paired:
        keep = np.logical_and.reduce([np.isfinite(a) for a in arrays])
        arrays = [a[keep] for a in arrays]
    else:
        arrays = [a[np.isfinite(a)] for a in arrays]
    none = {"ci_low": math.nan, "ci_high": math.nan, "method": "none"}
    if any(a.size == 0 for a in arrays):
        return {"value": math.nan, **none}
    with np.errstate(divide="ignore", invalid="ignore"):
        value = float(statistic(*arrays, axis=-1))
    if not math.isfinite(value) or any(a.size < 2 for a in arrays):
        return {"value": value, **none}
    if all(np.all(a == a[0]) for a in arrays):
        return {"value": value, "ci_low": value, "ci_high": value, "method": "constant"}
    for method in ("BCa", "percentile"):
        with warnings.catch_warnings(), np.errstate(divide="ignore", invalid="ignore"):
            warnings.simplefilter("ignore")
            res = stats.bootstrap(tuple(arrays), statistic, paired=paired, confidence_level=confidence,
                                  n_resamples=N_RESAMPLES, method=method, rng=np.random.default_rng(SEED))
        lo, hi = float(res.confidence_interval.low), float(res.confidence_interval.high)
        if math.isfinite(lo) and math.isfinite(hi):
            return {"value": value, "ci_low": lo, "ci_high": hi, "method": method}
    return {"value": value, **none, "method": "failed"}
