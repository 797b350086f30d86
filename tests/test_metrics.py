"""E, P(eps), T(eps) (Eqs. 11-12) on hand-made records with known values."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from hybridnav.analysis import metrics


@pytest.fixture
def records() -> pd.DataFrame:
    # three targets; dist_min_m = closest approach during each step [m]
    return pd.DataFrame(
        {
            "final_error_m": [0.002, 0.006, 0.040],
            "stopped": [True, True, False],
            "l_m": [0.5, 0.25, 1.0],
            "dist_min_m": [
                [0.30, 0.10, 0.004, 0.002],  # within 5 mm at step 3, 10 mm at step 3
                [0.20, 0.008, 0.006],  # within 10 mm at step 2, never within 5 mm
                [0.50, 0.20, 0.04],  # never within 25 mm
            ],
        }
    )


def test_E_is_the_mean_final_error(records):
    assert metrics.E(records) == pytest.approx((0.002 + 0.006 + 0.040) / 3)
    assert metrics.E_stopped(records) == pytest.approx(0.004)


def test_P_counts_approaches_stopped_or_not(records):
    assert metrics.P(records, 0.005) == pytest.approx(1 / 3)
    assert metrics.P(records, 0.010) == pytest.approx(2 / 3)
    assert metrics.P(records, 0.050) == pytest.approx(1.0)


def test_T_over_reached_targets_in_steps_per_metre(records):
    assert metrics.T(records, 0.005) == pytest.approx(3 / 0.5)
    assert metrics.T(records, 0.010) == pytest.approx((3 / 0.5 + 2 / 0.25) / 2)
    # capped: unreached targets at their step count
    assert metrics.T(records, 0.010, capped=True) == pytest.approx((6 + 8 + 3 / 1.0) / 3)
    assert math.isnan(metrics.T(records, 0.001))


def test_summary_keys(records):
    s = metrics.summary(records, [0.005, 0.01])
    assert {"E_m", "P_5mm", "T_5mm", "P_10mm", "T_10mm"} <= set(s)


def test_first_within():
    assert metrics.first_within([0.3, 0.2, 0.01], 0.01) == 3
    assert metrics.first_within([0.3], 0.01) is None


def test_failure_modes_sort_every_way_a_target_ends():
    recs = pd.DataFrame({
        "final_error_m": [0.004, 0.015, 0.060, 0.030, 0.200],
        "stopped": [True, True, True, False, False],
        "dist_min_m": [[0.1, 0.004], [0.1, 0.015], [0.3, 0.06], [0.1, 0.008, 0.03], [0.3, 0.2]],
    })
    assert metrics.failure_mode(recs).tolist() == [
        "stopped", "stopped_10_25mm", "false_stop", "circling", "far_cap"]
    assert set(metrics.failure_mode(recs)) == set(metrics.FAILURE_MODES)
