"""The paper's performance indices (§3.1, Eqs. 11-12) from per-target test records.

Input: a DataFrame with one row per target (``hybridnav evaluate`` writes it) holding
``final_error_m``, ``stopped``, ``l_m`` (straight-line distance from the previous target)
and ``dist_min_m`` (list: the closest approach during each target-reaching step).

- ``E``: mean distance between robot centre and target after stopping (Eq. 11). Targets
  ended by the step cap (not stopped) are included with their distance at the cap, so a
  map that never stops is not rewarded; ``E_stopped`` gives the mean over stopped ones.
- ``P(eps)``: fraction of targets the robot came within eps of, stopped or not.
- ``T(eps)`` (Eq. 12): mean over targets of t_i(eps) / l_i, in steps per metre, where
  t_i(eps) is the number of the first step (1-based) during which the robot came within
  eps. **Targets never reached within eps are left out of T** (they count against P
  instead); ``T_capped`` counts them at the step cap, as an upper bound.

Over several runs (seeds), each index is the mean over all their targets (1/RN Σ).
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
import pandas as pd


def first_within(dist_min: Iterable[float], eps: float) -> int | None:
    """1-based index of the first step whose closest approach is within eps, or None."""
    for i, d in enumerate(dist_min, start=1):
        if d <= eps:
            return i
    return None


def E(records: pd.DataFrame) -> float:
    """Mean positioning error [m] (Eq. 11)."""
    return float(np.mean(records["final_error_m"])) if len(records) else math.nan


def E_stopped(records: pd.DataFrame) -> float:
    s = records[records["stopped"]]
    return float(np.mean(s["final_error_m"])) if len(s) else math.nan


def P(records: pd.DataFrame, eps: float) -> float:
    """Target reaching probability: fraction of targets approached within eps [m]."""
    if not len(records):
        return math.nan
    hits = [first_within(d, eps) is not None for d in records["dist_min_m"]]
    return float(np.mean(hits))


def T(records: pd.DataFrame, eps: float, capped: bool = False) -> float:
    """Normalised time-to-target [steps/m] (Eq. 12), over targets reached within eps.

    With ``capped``, unreached targets count at their number of steps (an upper bound).
    """
    vals = []
    for d, l in zip(records["dist_min_m"], records["l_m"], strict=True):
        if l <= 0:
            continue
        t = first_within(d, eps)
        if t is None:
            if not capped:
                continue
            t = len(d)
        vals.append(t / l)
    return float(np.mean(vals)) if vals else math.nan


def summary(records: pd.DataFrame, epsilons: Iterable[float]) -> dict[str, float]:
    out = {"E_m": E(records), "E_stopped_m": E_stopped(records),
           "stopped_frac": float(np.mean(records["stopped"])) if len(records) else math.nan}
    for eps in epsilons:
        key = f"{eps * 1000:g}mm"
        out[f"P_{key}"] = P(records, eps)
        out[f"T_{key}"] = T(records, eps)
    return out
