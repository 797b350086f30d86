"""Differential-drive kinematics and the motor model: pure math, no PyBullet.

Conventions: SI units, heading ``theta`` in rad (0 = +x, anticlockwise positive), wheel
speeds in m/s at the rim. Reference: Siegwart, Nourbakhsh & Scaramuzza, *Introduction to
Autonomous Mobile Robots* (2nd ed.), §3.2 (differential drive forward kinematics).
"""

from __future__ import annotations

import math


def body_twist(v_left: float, v_right: float, axle_m: float) -> tuple[float, float]:
    """Wheel rim speeds [m/s] -> (forward speed v [m/s], yaw rate omega [rad/s])."""
    return 0.5 * (v_left + v_right), (v_right - v_left) / axle_m


def arc_step(
    x: float, y: float, theta: float, v: float, omega: float, dt: float
) -> tuple[float, float, float]:
    """Exact pose after moving at constant (v, omega) for dt seconds (a circular arc)."""
    if abs(omega) < 1e-12:
        return x + v * math.cos(theta) * dt, y + v * math.sin(theta) * dt, theta
    th2 = theta + omega * dt
    r = v / omega
    return x + r * (math.sin(th2) - math.sin(theta)), y - r * (math.cos(th2) - math.cos(theta)), th2


SPEED_SNAP_M_S = 1e-6  # a wheel this close to its command is at it [m/s] (0.000125 units)


def speed_response(speed: float, target: float, gain: float, max_delta: float) -> float:
    """One physics step of a wheel's speed toward its command ``target`` [m/s].

    The step is ``gain · (target − speed)`` clipped to ``±max_delta``: a first-order lag
    discretised exactly over a step of dt (``gain = 1 − exp(−dt/τ)``, ``max_delta = ∞``;
    speed mode), or an acceleration limit (``gain = 1``, ``max_delta = a·dt``; the
    position-mode ramp). Within ``SPEED_SNAP_M_S`` of the command the wheel is at it, so a
    lag ends (a stopped robot stands exactly still). See ``RobotConfig.motor_gains``.
    """
    if speed == target:
        return speed
    step = gain * (target - speed)
    if step > max_delta:
        step = max_delta
    elif step < -max_delta:
        step = -max_delta
    speed += step
    if -SPEED_SNAP_M_S < target - speed < SPEED_SNAP_M_S:
        return target
    return speed


def ramp(speed: float, target: float, max_delta: float) -> float:
    """Move ``speed`` toward ``target`` by at most ``max_delta`` (an acceleration limit)."""
    return speed_response(speed, target, 1.0, max_delta)


def wrap_angle(a: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    a = math.fmod(a + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


def bearing_distance(
    x: float, y: float, theta: float, tx: float, ty: float
) -> tuple[float, float]:
    """Egocentric (alpha [rad] in (-pi, pi], d [m]) of point (tx, ty) from pose (x, y, theta)."""
    dx, dy = tx - x, ty - y
    return wrap_angle(math.atan2(dy, dx) - theta), math.hypot(dx, dy)


def quantize_command(units: float, limit: int) -> int:
    """Round a command to whole Khepera speed units and clip it to ±limit.

    Rounds half away from zero (0.5 -> 1), so the dead zone is |c| < 0.5 unit.
    """
    if units != units:  # NaN: a broken controller must not move the robot
        return 0
    q = int(math.floor(abs(units) + 0.5))
    q = min(q, limit)
    return q if units >= 0 else -q


def stopping_distance(v: float, accel: float) -> float:
    """Distance [m] to stop from speed v [m/s] at deceleration accel [m/s²]."""
    return 0.5 * v * v / accel
