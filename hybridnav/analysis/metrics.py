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


FAILURE_MODES = ("stopped", "stopped_10_25mm", "false_stop", "circling", "far_cap")


def failure_mode(records: pd.DataFrame) -> pd.Series:
    """How each target ended (issue 12's failure modes), one of ``FAILURE_MODES``:
    ``stopped`` within 10 mm (the paper's case), ``stopped_10_25mm``, ``false_stop``
    (stopped more than 25 mm away), ``circling`` (never stopped, but came within 10 mm:
    the step cap ended it near the target) and ``far_cap`` (never stopped, never within
    10 mm)."""
    dmin = records["dist_min_m"].apply(lambda x: min(x) if len(x) else math.inf)
    err = records["final_error_m"]
    stopped = records["stopped"].to_numpy(dtype=bool)
    mode = np.where(stopped & (err <= 0.01), "stopped",
           np.where(stopped & (err <= 0.025), "stopped_10_25mm",
           np.where(stopped, "false_stop",
           np.where(dmin <= 0.01, "circling", "far_cap"))))
    return pd.Series(mode, index=records.index, name="mode")


def summary(records: pd.DataFrame, epsilons: Iterable[float]) -> dict[str, float]:
    out = {"E_m": E(records), "E_stopped_m": E_stopped(records),
           "stopped_frac": float(np.mean(records["stopped"])) if len(records) else math.nan}
    for eps in epsilons:
        key = f"{eps * 1000:g}mm"
        out[f"P_{key}"] = P(records, eps)
        out[f"T_{key}"] = T(records, eps)
    return out


# ---------------------------------------------------------------------- navigation (§3.2)
# Metrics of one scenario run (hybridnav.experiments.scenarios writes them to summary.json)
# from its trajectory table: positions x, y [m] and the applied wheel commands c_l, c_r
# [speed units] sampled at every avoidance tick (0.128 s), the clearance [m] at each.


def path_length(x, y) -> float:
    """Length [m] of the polyline through the points (x[i], y[i]); 0 for fewer than two."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.size < 2:
        return 0.0
    return float(np.sum(np.hypot(np.diff(x), np.diff(y))))


def checkpoint_polyline_length(start_xy, checkpoints) -> float:
    """Length [m] of the planner's route: from the start through the checkpoints in order
    (the last is the goal), straight between them."""
    pts = np.array([tuple(start_xy), *[tuple(c) for c in checkpoints]], dtype=float).reshape(-1, 2)
    return path_length(pts[:, 0], pts[:, 1])


def path_efficiency(start_xy, checkpoints, driven_m: float) -> float | None:
    """The checkpoint polyline's length over the driven path's length (1 = the robot drove
    the straight lines between checkpoints; lower = detours). None when the robot drove no
    distance, and for a run that did not get to the goal (the caller decides: a robot that
    stopped halfway would otherwise score above 1)."""
    if not driven_m or driven_m <= 0 or not checkpoints:
        return None
    return checkpoint_polyline_length(start_xy, checkpoints) / float(driven_m)


def min_clearance(clearance_m) -> float | None:
    """The smallest clearance [m] of the run (negative while penetrating); None if empty."""
    c = np.asarray(clearance_m, dtype=float)
    c = c[np.isfinite(c)]
    return float(c.min()) if c.size else None


def contacts_by_body(bodies) -> dict[str, int]:
    """Contacts counted by what was touched, from the sequence of touched body names
    (``walls`` stands for all walls; obstacles by their names in the world file)."""
    out: dict[str, int] = {}
    for b in bodies:
        out[str(b)] = out.get(str(b), 0) + 1
    return dict(sorted(out.items()))


def smoothness(c_l, c_r) -> float | None:
    """Mean absolute change of the wheel commands per sample [speed units]: the mean over
    consecutive samples (avoidance ticks, 0.128 s) of (|Δc_l| + |Δc_r|) / 2. 0 for a
    command that never changes; lower is smoother. None with fewer than two samples."""
    l, r = np.asarray(c_l, dtype=float), np.asarray(c_r, dtype=float)
    if l.size < 2:
        return None
    return float(np.mean(0.5 * (np.abs(np.diff(l)) + np.abs(np.diff(r)))))


def time_to_goal(stopped_at_goal: bool, end_time_s: float) -> float | None:
    """Simulated time [s] until the robot stood still at the goal; None if it never did."""
    return round(float(end_time_s), 9) if stopped_at_goal else None
