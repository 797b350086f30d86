"""benchmarks/studies/scenario_sensitivity/scenario_sensitivity.py --count: where on the
robot a contact happened (the bearing zones of the touched point: front, side, the blind rear quarter, rear)."""

from __future__ import annotations

import math

import pytest
from conftest import benchmark_module

WORLD = {
    "name": "zones", "bounds": [-0.5, -0.5, 0.5, 0.5],
    "boxes": [{"name": "box", "center": [0.1, 0.0], "size": [0.04, 0.04]}],
    "moving_obstacles": [{"name": "mover", "center": [0.0, 0.0], "radius_m": 0.1, "speed_m_s": 0.0,
                          "phase_deg": 90.0}],
}


@pytest.fixture(scope="module")
def study():
    """benchmarks/studies/scenario_sensitivity/scenario_sensitivity.py as a module."""
    return benchmark_module("studies/scenario_sensitivity/scenario_sensitivity")


@pytest.fixture(scope="module")
def zone(study):
    return study.contact_zone


@pytest.fixture(scope="module")
def closer(study):
    return study.contact_closer


@pytest.mark.parametrize("heading_deg, expected", [
    (0.0, "front"), (50.0, "front"), (90.0, "side"), (-110.0, "side"),
    (135.0, "rear_quarter"), (-140.0, "rear_quarter"), (180.0, "rear"), (-160.0, "rear")])
def test_the_touched_box_point_is_placed_by_its_bearing_from_the_heading(zone, heading_deg, expected):
    cause = {"kind": "contact", "t_s": 1.0, "body": "box", "x": 0.0, "y": 0.0}
    assert zone(WORLD, cause, math.radians(heading_deg)) == expected


def test_a_moving_obstacle_is_placed_where_it_was_and_an_unknown_body_is_not_placed(zone):
    at = {"kind": "contact", "t_s": 0.0, "body": "mover", "x": 0.0, "y": 0.05}  # mover at (0, 0.1)
    assert zone(WORLD, at, math.radians(90.0)) == "front"
    assert zone(WORLD, at, 0.0) == "side"
    assert zone(WORLD, {**at, "body": "nothing"}, 0.0) == "?"


def _track(robot_x, mover_x):
    import pandas as pd

    n = len(robot_x)
    return pd.DataFrame({"t_s": [0.128 * i for i in range(n)], "x": robot_x, "y": [0.0] * n,
                         "mover_x": mover_x, "mover_y": [0.0] * n})


def test_who_closed_the_gap_at_a_contact(closer):
    movers = {"mover"}
    # the robot stands, the mover drives into it: the obstacle's doing
    t = _track([0.0, 0.0, 0.0], [0.10, 0.08, 0.055])
    assert closer(t, 0.256, "mover", movers) == "obstacle"
    # the robot drives into a mover that stands or backs off: the robot's
    t = _track([0.0, 0.02, 0.045], [0.10, 0.10, 0.101])
    assert closer(t, 0.256, "mover", movers) == "robot"
    # both close: whoever was faster (the robot, 20 mm per sample against 5)
    t = _track([0.0, 0.02, 0.04], [0.10, 0.10, 0.095])
    assert closer(t, 0.256, "mover", movers) == "robot"
    # the 0.128 s just before the contact count, not an earlier or a later interval: the
    # mover drove in over [0.128, 0.256] after the robot had driven at it over [0, 0.128],
    # and the robot backs off after the contact
    t = _track([0.0, 0.03, 0.03, -0.05], [0.10, 0.10, 0.06, 0.06])
    assert closer(t, 0.256, "mover", movers) == "obstacle"
    t = _track([0.0, 0.0, 0.04, 0.04], [0.10, 0.10, 0.09, 0.09])
    assert closer(t, 0.256, "mover", movers) == "robot"
    # a contact between samples: positions interpolated at t and t - 0.128 s (the mover
    # closes over [0.128, 0.256] only, the robot, faster, over [0.256, 0.384] only)
    t = _track([0.0, 0.0, 0.0, 0.04], [0.10, 0.10, 0.07, 0.07])
    assert closer(t, 0.192, "mover", movers) == "obstacle"
    assert closer(t, 0.320, "mover", movers) == "robot"
    # only the robot moves a wall; an unnamed body, no window before the contact, no mover
    # columns: "?"
    assert closer(t, 0.256, "south", movers) == "robot"
    assert closer(t, 0.256, None, movers) == "?"
    assert closer(t, 0.1, "mover", movers) == "?"
    assert closer(t.drop(columns=["mover_x"]), 0.256, "mover", movers) == "?"
