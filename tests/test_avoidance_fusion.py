"""Braitenberg type-3C avoidance (Eq. 9) and command fusion (Eq. 10)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hybridnav.control.avoidance import Avoidance
from hybridnav.control.fusion import MotorState, fuse
from hybridnav.core.robot import load_robot

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def robot():
    return load_robot(ROOT / "configs/robots/khepera.yaml")


@pytest.fixture(scope="module")
def avoid(robot):
    return Avoidance.from_robot(robot)


def _readings(high, value=800.0, base=3.0):
    r = np.full(8, base)
    r[list(high)] = value
    return r


def test_front_left_obstacle_turns_right(avoid):
    left, right = avoid(_readings([1, 2]))
    assert left > right
    assert right < 0


def test_front_right_obstacle_turns_left(avoid):
    left, right = avoid(_readings([3, 4]))
    assert right > left
    assert left < 0


def test_symmetric_response(avoid):
    a = avoid(_readings([1, 2]))
    b = avoid(_readings([3, 4]))
    assert a == pytest.approx(b[::-1])


def test_free_space_gives_exactly_zero(avoid, robot):
    bg = robot.ir.background_max
    for r in (np.zeros(8), np.full(8, bg), np.arange(8) % (bg + 1)):
        c = avoid(r)
        assert c.shape == (2,)
        assert np.all(c == 0.0)


def test_matches_eq9_with_deadband(avoid, robot):
    r = np.array([0, 100, 500, 1023, 30, 6, 7, 2000], dtype=float)
    bg, mx = robot.ir.background_max, robot.ir.max_reading
    u = np.clip((r - bg) / (mx - bg), 0, 1)
    assert avoid(r) == pytest.approx(np.array(robot.avoidance_Z) @ u)
    assert avoid.inputs(r).max() == 1.0


def test_plain_scaling_without_threshold():
    Z = [[1, 2], [3, 4]]
    a = Avoidance(Z, max_reading=10.0, threshold=0.0)
    assert a([5, 10]) == pytest.approx([0.5 + 2.0, 1.5 + 4.0])


def test_bad_inputs():
    with pytest.raises(ValueError):
        Avoidance([[1, 2, 3]], 10.0, 0.0)
    a = Avoidance([[1, 2], [3, 4]], 10.0, 0.0)
    with pytest.raises(ValueError):
        a([1, 2, 3])


def test_fuse_arithmetic():
    c = fuse((10, 20), (-5, 5), 0.8)
    assert isinstance(c, np.ndarray)
    assert c == pytest.approx([7.0, 17.0])
    assert fuse((10, 20), (-5, 5), 1.0) == pytest.approx([10, 20])
    assert fuse((10, 20), (-5, 5), 0.0) == pytest.approx([-5, 5])


@pytest.mark.parametrize("beta", [-0.1, 1.5, float("nan")])
def test_beta_range(beta):
    with pytest.raises(ValueError):
        fuse((1, 1), (1, 1), beta)
    with pytest.raises(ValueError):
        MotorState(beta)


def test_motor_state_recomputes_on_each_update():
    m = MotorState(0.8)
    assert np.all(m.c == 0)
    assert m.update_p((10, 20)) == pytest.approx([8, 16])  # c_o still 0
    assert m.update_o((-5, 5)) == pytest.approx([7, 17])
    assert m.update_o((0, 0)) == pytest.approx([8, 16])  # latest c_p kept
    assert m.update_p((0, 0)) == pytest.approx([0, 0])
    c = m.update_p((1, 1))
    c[0] = 99.0  # the returned array is a copy
    assert m.c == pytest.approx([0.8, 0.8])


def test_from_robot_scales_only_the_negative_weights():
    robot = load_robot(ROOT / "configs/robots/khepera.yaml")
    z = np.array(robot.avoidance_Z, dtype=float)
    scaled = Avoidance.from_robot(robot, negative_scale=3.0).Z
    assert np.array_equal(scaled[z < 0], 3.0 * z[z < 0]) and np.array_equal(scaled[z >= 0], z[z >= 0])
    assert np.array_equal(Avoidance.from_robot(robot).Z, z)


# ------------------------------------------------------------ both directions of travel (issue 21)

REAR_RIGHT, REAR_LEFT = 6, 7  # sensor indices: body angles -158 and 158 deg, both facing 180


def test_the_rear_connections_mirror_the_front(robot):
    """Reflected through the axle, the robot's front becomes its rear and backward becomes
    forward: each rear sensor drives the opposite motor with the weight of its side's two
    front sensors together (10 and 45 deg), sign reversed; every other connection stays
    small positive."""
    z = np.array(robot.avoidance_Z, dtype=float)
    assert z[0, REAR_RIGHT] == -(z[0, 3] + z[0, 4]) > 0  # rear-right -> left, as front-right -> left
    assert z[1, REAR_LEFT] == -(z[1, 1] + z[1, 2]) > 0
    small = np.ones_like(z, dtype=bool)
    small[0, [3, 4, REAR_RIGHT]] = small[1, [1, 2, REAR_LEFT]] = False
    assert np.all((z[small] > 0) & (z[small] < 0.05 * np.abs(z).max()))


def test_an_obstacle_behind_brakes_backward_travel_and_swings_the_rear_away(avoid):
    """Rear-left: the right motor is pushed forward (the robot reversing slows down) far
    more than the left, so the robot turns anticlockwise and its rear swings right, away."""
    left, right = avoid(_readings([REAR_LEFT]))
    assert right > left > 0 and right > 10 * left
    left, right = avoid(_readings([REAR_RIGHT]))
    assert left > right > 0
    both = avoid(_readings([REAR_LEFT, REAR_RIGHT]))
    assert both[0] == pytest.approx(both[1]) and both[0] > 0  # straight behind: a brake


def test_avoidance_is_silent_beyond_the_quiet_clearance(robot, avoid):
    """silent_range_m: a surface there reads, at the +noise extreme, exactly the dead-band
    threshold; farther, every reading stays within it and c_o is exactly 0."""
    from hybridnav.control.avoidance import quiet_clearance_m, silent_range_m

    ir = robot.ir
    x = silent_range_m(ir)
    peak = ir.max_reading * (1 - x / ir.range_m) ** ir.response_exponent * (1 + ir.noise)
    assert peak == pytest.approx(ir.background_max)
    far = ir.max_reading * (1 - (x + 1e-4) / ir.range_m) ** ir.response_exponent * (1 + ir.noise)
    assert np.all(avoid(np.full(8, far)) == 0.0)
    assert quiet_clearance_m(robot) == pytest.approx(robot.body_radius_m + x)
    assert 0.07 < quiet_clearance_m(robot) < 0.08  # the Khepera: 73.9 mm
