"""Navigation metrics of a scenario run (hybridnav/analysis/metrics.py) on hand-made trajectories,
and the bootstrap intervals (hybridnav/analysis/intervals.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hybridnav.analysis import metrics
from hybridnav.analysis.intervals import diff_ci, mean_ci


def test_path_length_of_a_345_triangle_walk():
    assert metrics.path_length([0, 3, 3], [0, 0, 4]) == pytest.approx(7.0)
    assert metrics.path_length([1.0], [2.0]) == 0.0


def test_path_efficiency_is_one_on_the_straight_lines_and_less_on_a_detour():
    start, cps = (0.0, 0.0), [(0.3, 0.0), (0.3, 0.4)]  # polyline 0.7 m
    assert metrics.checkpoint_polyline_length(start, cps) == pytest.approx(0.7)
    x = np.r_[np.linspace(0, 0.3, 31), np.full(40, 0.3)]
    y = np.r_[np.zeros(31), np.linspace(0.01, 0.4, 40)]
    assert metrics.path_efficiency(start, cps, metrics.path_length(x, y)) == pytest.approx(1.0)
    # a detour: out 0.1 m sideways and back on the way (0.2 m more)
    assert metrics.path_efficiency(start, cps, 0.9) == pytest.approx(0.7 / 0.9)
    assert metrics.path_efficiency(start, cps, 0.0) is None
    assert metrics.path_efficiency(start, [], 1.0) is None


def test_smoothness_is_the_mean_absolute_command_change_per_sample():
    assert metrics.smoothness([5, 5, 5], [5, 5, 5]) == 0.0
    # changes (left, right): (2, 0), (-2, 4) -> per sample (1, 3) -> mean 2
    assert metrics.smoothness([0, 2, 0], [1, 1, 5]) == pytest.approx(2.0)
    assert metrics.smoothness([3], [3]) is None


def test_min_clearance_contacts_by_body_and_time_to_goal():
    assert metrics.min_clearance([0.05, 0.01, math.inf, -0.001]) == pytest.approx(-0.001)
    assert metrics.min_clearance([]) is None
    assert metrics.contacts_by_body(["walls", "static_box", "walls"]) == {"static_box": 1, "walls": 2}
    assert metrics.time_to_goal(True, 12.3456789012) == 12.345678901
    assert metrics.time_to_goal(False, 12.0) is None


def test_a_scenario_summary_has_the_navigation_metrics():
    """summarise() puts them in summary.json from the run's own trajectory."""
    from hybridnav.experiments.scenarios import SUMMARY_KEYS

    for key in ("path_length_m", "path_efficiency", "min_clearance_m", "contacts_by_body",
                "time_to_goal_s", "smoothness_units", "run_setup"):
        assert key in SUMMARY_KEYS


def test_mean_ci_is_deterministic_and_holds_the_mean():
    vals = [0.0031, 0.0042, 0.0029, 0.0051, 0.0038]
    a, b = mean_ci(vals), mean_ci(vals)
    assert a == b and a["method"] == "BCa" and a["n"] == 5
    assert a["ci_low"] < a["mean"] < a["ci_high"]
    assert min(vals) <= a["ci_low"] and a["ci_high"] <= max(vals)


def test_mean_ci_of_constant_single_and_empty_values():
    assert mean_ci([1.0, 1.0, 1.0]) == {"mean": 1.0, "ci_low": 1.0, "ci_high": 1.0, "n": 3, "method": "constant"}
    one = mean_ci([2.0])
    assert one["mean"] == 2.0 and math.isnan(one["ci_low"])
    assert math.isnan(mean_ci([math.nan])["mean"])


def test_diff_ci_excludes_zero_only_for_separated_samples():
    far = diff_ci([10.0, 11.0, 12.0, 11.5, 10.5], [1.0, 2.0, 1.5, 2.5, 1.2])
    assert far["excludes_zero"] and far["ci_low"] > 0
    near = diff_ci([1.0, 2.0, 3.0, 2.5, 1.5], [1.2, 2.2, 2.8, 1.9, 2.1])
    assert not near["excludes_zero"] and near["ci_low"] < 0 < near["ci_high"]
