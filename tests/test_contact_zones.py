"""benchmarks/scenario_sensitivity.py --count: where on the robot a contact happened (the
bearing zones of the touched point: front, side, the blind rear quarter, rear)."""

from __future__ import annotations

import importlib
import math
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

WORLD = {
    "name": "zones", "bounds": [-0.5, -0.5, 0.5, 0.5],
    "boxes": [{"name": "box", "center": [0.1, 0.0], "size": [0.04, 0.04]}],
    "moving_obstacles": [{"name": "mover", "center": [0.0, 0.0], "radius_m": 0.1, "speed_m_s": 0.0,
                          "phase_deg": 90.0}],
}


@pytest.fixture(scope="module")
def zone():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        return importlib.import_module("scenario_sensitivity").contact_zone
    finally:
        sys.path.remove(str(ROOT / "benchmarks"))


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
