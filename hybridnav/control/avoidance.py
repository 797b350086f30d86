"""Reactive obstacle avoidance: Braitenberg's type-3C vehicle (paper §2.4, Eq. 9).

    c_o = Z u_o

``u_o`` holds the N IR proximity readings scaled to [0, 1] and ``Z`` (2 x N; rows: left
motor, right motor) is the one control matrix for all situations: forward sensors on one
side connect to the opposite motor with large negative weights (Fig. 3); the Khepera's
rear sensors, which the paper does not describe, connect to the opposite motor with large
positive weights, the front's mirror image through the axle, so that the robot is
protected when it drives backward too (configs/robots/khepera.yaml, docs/formats.md
"Decisions"); every other connection is small positive. The result is in Khepera speed
units (float, not rounded).

Dead-band (our addition, documented): a Khepera IR sensor reads a little noise,
0...``background_max`` of 1023, when nothing is in range; with the raw ``reading /
max_reading`` the small positive weights would turn it into a constant forward push. So

    u_o = max(0, reading - threshold) / (max_reading - threshold),   clipped to [0, 1]

with ``threshold = robot.ir.background_max`` in :meth:`Avoidance.from_robot`, which makes
c_o exactly 0 in free space. With ``threshold = 0`` it is the paper's plain scaling.

Where avoidance falls silent (:func:`silent_range_m`, :func:`quiet_clearance_m`): a reading
leaves the dead-band only for a surface nearer the sensor than the distance at which the
response, at its +noise extreme, equals the threshold; a robot whose centre is farther than
its body radius plus that distance from every surface gets c_o = 0 at any heading. The
planner keeps its checkpoints that far (plus the 5 mm reach) from the obstacles it knows
(:func:`hybridnav.planning.plan`, ``clearance_m``), so that avoidance never holds the robot
off a checkpoint.
"""

from __future__ import annotations

import numpy as np

from hybridnav.core.robot import IRConfig, RobotConfig


def silent_range_m(ir: IRConfig, threshold: float | None = None) -> float:
    """[m] The sensor-to-surface distance beyond which every reading stays within the
    dead-band (``threshold``, default ``ir.background_max``) even at its +noise extreme:
    ``max_reading (1 - x / range)^exponent (1 + noise) = threshold`` solved for x (the IR
    response of the robot file, :meth:`IRConfig.distance_m`). The full ``range_m`` without
    a dead-band."""
    thr = ir.background_max if threshold is None else float(threshold)
    return float(ir.distance_m(thr, noise=ir.noise))


def quiet_clearance_m(robot: RobotConfig) -> float:
    """[m] The clearance of the robot's centre from every surface beyond which c_o = 0 at
    any heading: the body radius (the sensors sit on the rim) plus :func:`silent_range_m`.
    The Khepera: 27.5 mm + 46.3 mm = 73.9 mm (range 5 cm, exponent 2, noise 10 %, dead-band
    6 of 1023)."""
    return float(robot.body_radius_m + silent_range_m(robot.ir))


def rear_columns(robot: RobotConfig) -> list[int]:
    """The sensors that face backward: a direction with a negative forward component
    (the Khepera's two at 180°)."""
    return [i for i, a in enumerate(robot.ir.directions_deg) if np.cos(np.radians(a)) < -1e-9]


class Avoidance:
    """``Avoidance(Z, max_reading, threshold)(readings) -> c_o``, an array of shape (2,).

    No defaults: the three are the robot file's (``avoidance_Z``, ``ir.max_reading``,
    ``ir.background_max``, :meth:`from_robot`), and differ per robot."""

    def __init__(self, Z, max_reading: float, threshold: float) -> None:
        Z = np.array(Z, dtype=float)
        if Z.ndim != 2 or Z.shape[0] != 2 or Z.shape[1] < 1:
            raise ValueError(f"Z must be 2 x N (left, right motor rows), got shape {Z.shape}")
        if not np.all(np.isfinite(Z)):
            raise ValueError("Z must be finite")
        if not (max_reading > threshold >= 0.0):
            raise ValueError(
                f"need 0 <= threshold < max_reading, got threshold={threshold}, "
                f"max_reading={max_reading}"
            )
        self.Z = Z
        self.max_reading = float(max_reading)
        self.threshold = float(threshold)
        self._scale = 1.0 / (self.max_reading - self.threshold)

    @classmethod
    def from_robot(cls, robot: RobotConfig, negative_scale: float = 1.0, rear_gain: float = 1.0) -> Avoidance:
        """The robot's Z (``avoidance_Z``), with its negative (front, crossed) weights times
        ``negative_scale`` (1: as configured; the rear's positive crossed weights stay), and
        the columns of the sensors that face backward (:func:`rear_columns`) times
        ``rear_gain`` (``architecture.avoidance_rear_gain``; 1: as configured)."""
        Z = np.array(robot.avoidance_Z, dtype=float)
        if negative_scale != 1.0:
            Z = np.where(Z < 0, Z * negative_scale, Z)
        if rear_gain != 1.0:
            Z[:, rear_columns(robot)] *= rear_gain
        return cls(Z, robot.ir.max_reading, robot.ir.background_max)

    @property
    def n_sensors(self) -> int:
        return self.Z.shape[1]

    def silent_up_to(self, reading: float) -> bool:
        """Whether c_o is exactly 0 whenever no reading exceeds ``reading`` (it lies in the
        dead-band), as for the background of a sensor that sees nothing."""
        return reading <= self.threshold

    def inputs(self, readings) -> np.ndarray:
        """u_o: the readings with the dead-band removed, scaled to [0, 1]."""
        r = np.asarray(readings, dtype=float)
        if r.shape != (self.Z.shape[1],):
            raise ValueError(f"expected {self.Z.shape[1]} IR readings, got shape {r.shape}")
        return np.clip((r - self.threshold) * self._scale, 0.0, 1.0)

    def __call__(self, readings) -> np.ndarray:
        """c_o = Z u_o in speed units, shape (2,): (left motor, right motor)."""
        if len(readings) == self.Z.shape[1] and max(readings) <= self.threshold:
            return np.zeros(2)  # every reading in the dead-band: u_o = 0 (free space)
        return self.Z @ self.inputs(readings)
