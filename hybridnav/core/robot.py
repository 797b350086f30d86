"""The robot file (configs/robots/*.yaml): ``RobotConfig``, its IR ring and its wheels.

Pure Python, no PyBullet. The simulator builds and steps the robot from it
(:mod:`hybridnav.sim.robot`), obstacle avoidance takes its Z and IR scaling
(:mod:`hybridnav.control.avoidance`) and the baselines' motion model its motor response
(:mod:`hybridnav.control.motion_model`), so it sits below all of them, beside the
kinematics (:mod:`hybridnav.core.kinematics`). Units are SI (m, s, rad; angles in YAML in
degrees where the key says ``_deg``) except where the key names Khepera speed units. A
robot file loads through :func:`hybridnav.core.config.load_yaml`, which rejects unknown
keys, wrong types and out-of-range values with a one-line message.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from hybridnav.core.config import load_yaml, rng
from hybridnav.core.errors import ConfigError

XY = tuple[float, float]
# configs/robots/khepera.yaml's Braitenberg matrix (Eq. 9; its shape and choice are written
# down there): rows (left, right motor), columns the IR sensors of IRConfig's default ring
KHEPERA_Z = ((4.0, 4.0, 4.0, -160.0, -120.0, 4.0, 280.0, 4.0),
             (4.0, -120.0, -160.0, 4.0, 4.0, 4.0, 4.0, 280.0))

# --------------------------------------------------------------------------- robot


@dataclass(frozen=True)
class IRConfig:
    """The 8 Khepera IR proximity sensors (see configs/robots/khepera.yaml)."""

    directions_deg: list[float] = field(
        default_factory=lambda: [90.0, 45.0, 10.0, -10.0, -45.0, -90.0, 180.0, 180.0]
    )
    positions_deg: list[float] = field(
        default_factory=lambda: [68.0, 43.0, 13.0, -13.0, -43.0, -68.0, -158.0, 158.0]
    )
    range_m: float = field(default=0.05, metadata=rng(gt=0, max=1.0))
    max_reading: float = field(default=1023.0, metadata=rng(gt=0))
    response_exponent: float = field(default=2.0, metadata=rng(gt=0, max=10))
    noise: float = field(default=0.1, metadata=rng(min=0, lt=1))
    background_max: float = field(default=6.0, metadata=rng(min=0))
    rays_per_sensor: int = field(default=5, metadata=rng(min=1, max=64))  # rays in a sensor's cone
    aperture_deg: float = field(default=60.0, metadata=rng(min=0, max=170))  # cone full width [deg]

    def validate(self, where: str) -> None:
        if len(self.directions_deg) != len(self.positions_deg):
            raise ConfigError(
                f"{where}.directions_deg: {len(self.directions_deg)} directions but "
                f"{len(self.positions_deg)} positions (allowed: the same count)"
            )
        if not self.directions_deg:
            raise ConfigError(f"{where}.directions_deg: needs at least 1 sensor")

    def distance_m(self, reading: float, noise: float = 0.0) -> float:
        """[m] The inverse of the sensor's response (``Simulation.ir_response`` in
        :mod:`hybridnav.sim.robot`): the sensor-to-surface distance x at which
        ``max_reading (1 - x / range_m)^exponent (1 + noise) = reading``. ``noise`` 0: the
        noise-free response; ``self.noise``: its +noise extreme, the farthest surface that
        can give ``reading``. A reading at or below 0 gives ``range_m``, one at or above
        the peak ``max_reading (1 + noise)`` gives 0."""
        peak = self.max_reading * (1.0 + noise)
        r = max(0.0, min(reading, peak))
        return self.range_m * (1.0 - (r / peak) ** (1.0 / self.response_exponent))


@dataclass(frozen=True)
class WheelsConfig:
    """Parameters of the ``wheels`` dynamics (wheel joints on a floor with friction)."""

    lateral_friction: float = field(default=1.0, metadata=rng(min=0))
    caster_friction: float = field(default=0.0, metadata=rng(min=0))
    max_wheel_torque_Nm: float = field(default=0.05, metadata=rng(gt=0))


@dataclass(frozen=True)
class RobotConfig:
    """A differential-drive robot (defaults: Khepera I, DESIGN.md §3).

    Every default here and in :class:`IRConfig` and :class:`WheelsConfig` is the value of
    configs/robots/khepera.yaml, the robot configs/paper.yaml names (tests/test_config.py
    holds them equal): a robot file names only where it differs from the Khepera."""

    name: str = "khepera"
    dynamics: Literal["planar", "wheels"] = "planar"
    physics_dt_s: float = field(default=0.016, metadata=rng(gt=0, max=0.1))
    body_radius_m: float = field(default=0.0275, metadata=rng(gt=0, max=1.0))
    body_height_m: float = field(default=0.030, metadata=rng(gt=0, max=1.0))
    mass_kg: float = field(default=0.07, metadata=rng(gt=0))
    reach_radius_m: float = field(default=0.025, metadata=rng(gt=0))
    axle_length_m: float = field(default=0.053, metadata=rng(gt=0, max=2.0))
    wheel_radius_m: float = field(default=0.0078, metadata=rng(gt=0, max=1.0))
    speed_unit_m_s: float = field(default=0.008, metadata=rng(gt=0))
    speed_limit_units: int = field(default=20, metadata=rng(min=1, max=1000))
    # The wheel speed's response to a new command (the homeostatic level, DESIGN.md §10):
    # "first_order" (speed mode: the speed controller follows a step as a first-order lag of
    # ``motor_time_constant_s``, 0 = within one physics step) or "accel_limit" (the BIOS's
    # trapezoidal position-mode profile: a ramp of at most ``accel_limit_m_s2``).
    motor_response: Literal["first_order", "accel_limit"] = "first_order"
    motor_time_constant_s: float = field(default=0.03, metadata=rng(min=0, max=10))  # first_order [s]
    accel_limit_m_s2: float = field(default=0.2, metadata=rng(gt=0))  # accel_limit [m/s²]
    motion_noise: float = field(default=0.1, metadata=rng(min=0, lt=1))
    # When the wheel-speed noise factors are drawn: every physics step (as Webots' slip
    # noise and the Khepera Simulator do, per simulation step) or once per motor command.
    motion_noise_per: Literal["physics_step", "command"] = "physics_step"
    ir: IRConfig = field(default_factory=IRConfig)
    avoidance_Z: list[list[float]] = field(default_factory=lambda: [list(r) for r in KHEPERA_Z])
    wheels: WheelsConfig = field(default_factory=WheelsConfig)

    def validate(self, where: str) -> None:
        n = len(self.ir.directions_deg)
        if len(self.avoidance_Z) != 2 or any(len(r) != n for r in self.avoidance_Z):
            raise ConfigError(
                f"{where}.avoidance_Z: must be 2 rows (left, right motor) of {n} weights, "
                f"one per IR sensor"
            )
        for r in self.avoidance_Z:
            for z in r:
                if not math.isfinite(z):
                    raise ConfigError(f"{where}.avoidance_Z: {z!r} is not a finite number")
        if self.axle_length_m / 2 > self.body_radius_m + 1e-9:
            raise ConfigError(
                f"{where}.axle_length_m: {self.axle_length_m} is wider than the body "
                f"(allowed: <= 2 * body_radius_m = {2 * self.body_radius_m})"
            )

    @property
    def v_max_m_s(self) -> float:
        return self.speed_limit_units * self.speed_unit_m_s

    def motor_gains(self) -> tuple[float, float]:
        """(gain, max_delta [m/s]) of one physics step of the wheel-speed response
        (:func:`hybridnav.core.kinematics.speed_response`)."""
        if self.motor_response == "accel_limit":
            return 1.0, self.accel_limit_m_s2 * self.physics_dt_s
        tau = self.motor_time_constant_s
        return (1.0 if tau == 0 else -math.expm1(-self.physics_dt_s / tau)), math.inf


def load_robot(path: str | Path, overrides: dict | None = None) -> RobotConfig:
    """The robot file at ``path``, with top-level keys replaced by ``overrides``."""
    return load_yaml(RobotConfig, path, overrides)
