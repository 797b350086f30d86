"""The robot's known motion, vectorised over candidate commands: pure numpy, no PyBullet.

The baselines that plan with a model of the robot (the kinematic oracle and the dynamic
window approach, :mod:`hybridnav.control.baselines`) predict where each candidate command
takes it. :class:`MotionModel` does that exactly as the simulator moves the robot in free
space, one physics step at a time: each wheel's speed follows its command through
:func:`hybridnav.core.kinematics.speed_response` (the same gain and clip,
``RobotConfig.motor_gains``), then the body follows the arc of those speeds
(:func:`hybridnav.core.kinematics.arc_step`). Only the motion noise is left out (its mean
factor is 1). ``tests/test_baselines.py`` holds the vectorised steps to the scalar ones.

Poses are egocentric: the robot starts at (0, 0) heading along +x unless a start pose is
given. Units: m, rad, m/s; commands enter in m/s at the wheel rim.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hybridnav.core.kinematics import SPEED_SNAP_M_S


@dataclass
class Rollout:
    """The predicted end of a rollout: pose (x, y, theta) arrays (N,) [m, rad], wheel
    speeds ``v`` (N, 2) [m/s], positions every k-th step ``samples`` (S, N, 2) [m] (or
    None) and ``sumsq`` (N, 2): the sum over physics steps of each wheel's squared speed
    [m²/s²], which sets the spread the motion noise gives the wheel's travel, and ``path``
    (N,) the centre's path length [m]."""

    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    v: np.ndarray
    samples: np.ndarray | None
    sumsq: np.ndarray
    path: np.ndarray


@dataclass(frozen=True)
class MotionModel:
    """One robot's motor response and kinematics (see the module docstring).

    Attributes: ``dt`` [s] physics step; ``axle_m`` [m] wheel separation; ``unit_m_s``
    [m/s] one speed unit; ``limit_units`` c* [units]; ``gain`` and ``max_delta`` [m/s] the
    per-step wheel response of ``RobotConfig.motor_gains()``; ``motion_noise`` the
    wheel-speed noise amplitude (factor U[1 − n, 1 + n]) and ``noise_per_step`` whether it
    is drawn anew every physics step (else held for a whole command).
    """

    dt: float
    axle_m: float
    unit_m_s: float
    limit_units: int
    gain: float
    max_delta: float
    motion_noise: float = 0.0
    noise_per_step: bool = True

    @classmethod
    def from_robot(cls, robot) -> MotionModel:
        gain, max_delta = robot.motor_gains()
        return cls(robot.physics_dt_s, robot.axle_length_m, robot.speed_unit_m_s,
                   int(robot.speed_limit_units), float(gain), float(max_delta),
                   float(robot.motion_noise), robot.motion_noise_per == "physics_step")

    def end_spread(self, r: Rollout, n_steps: int) -> np.ndarray:
        """A first-order estimate [m] (N,) of the spread (standard deviation) that the
        motion noise gives a rollout's end position: each wheel's travel errs by
        n/√3 · dt · √(Σ v²) (noise drawn every step) or n/√3 · its travel (held per
        command); the centre by half their root sum of squares, and sideways by the
        heading error they make over the centre's path."""
        k = self.motion_noise / math.sqrt(3.0)
        var = (k * self.dt) ** 2 * r.sumsq
        if not self.noise_per_step:
            var = var * n_steps  # (Σ|v| dt)² ≈ n Σ v² dt² for a steady speed
        return 0.5 * np.sqrt(var.sum(axis=1) * (1.0 + (r.path / self.axle_m) ** 2 / 3.0))

    def commands(self) -> np.ndarray:
        """Every integer command (left, right) within ±c*, shape (K, 2), K = (2 c* + 1)²;
        row-major in (left, right) from (−c*, −c*)."""
        n = self.limit_units
        g = np.arange(-n, n + 1)
        left, right = np.meshgrid(g, g, indexing="ij")
        return np.stack([left.ravel(), right.ravel()], axis=1)

    def wheel_step(self, v: np.ndarray, target: np.ndarray) -> np.ndarray:
        """One physics step of ``speed_response`` on arrays of wheel speeds [m/s]."""
        st = self.gain * (target - v)
        if math.isfinite(self.max_delta):
            st = np.clip(st, -self.max_delta, self.max_delta)
        v = v + st
        return np.where(np.abs(target - v) < SPEED_SNAP_M_S, target, v)

    def rollout(self, v0, target, n_steps: int, pose0=None, sample_every: int = 0) -> Rollout:
        """Drive ``n_steps`` physics steps toward wheel speeds ``target`` [m/s] from wheel
        speeds ``v0`` [m/s] (both broadcastable to (N, 2)), from ``pose0`` = (x, y, theta)
        arrays (default the origin, heading 0); with ``sample_every`` = k > 0 the positions
        after every k-th step are kept (see :class:`Rollout`). Once every wheel is at its
        command (and nothing is sampled), the rest is one exact arc: the same pose as the
        step-by-step sum up to round-off (~1e-15 m)."""
        target = np.asarray(target, dtype=float)
        v = np.broadcast_to(np.asarray(v0, dtype=float), target.shape).copy()
        n = target.shape[0]
        if pose0 is None:
            x, y, th = np.zeros(n), np.zeros(n), np.zeros(n)
        else:
            x, y, th = (np.broadcast_to(np.asarray(p, dtype=float), (n,)).copy() for p in pose0)
        dt, axle = self.dt, self.axle_m
        samples = []
        sumsq = np.zeros_like(v)
        path = np.zeros(n)
        i = 0
        while i < n_steps:
            v = self.wheel_step(v, target)
            steps = 1
            if not sample_every and np.array_equal(v, target):
                steps = n_steps - i  # every wheel is at its command: one arc for the rest
            step_dt = steps * dt
            sumsq += steps * (v * v)
            lin = 0.5 * (v[:, 0] + v[:, 1])
            path += np.abs(lin) * step_dt
            w = (v[:, 1] - v[:, 0]) / axle
            straight = np.abs(w) < 1e-12  # as arc_step: no arc for round-off turns
            w_safe = np.where(straight, 1.0, w)
            th2 = th + w * step_dt
            r = lin / w_safe
            x = np.where(straight, x + lin * np.cos(th) * step_dt, x + r * (np.sin(th2) - np.sin(th)))
            y = np.where(straight, y + lin * np.sin(th) * step_dt, y - r * (np.cos(th2) - np.cos(th)))
            th = np.where(straight, th, th2)
            i += steps
            if sample_every and i % sample_every == 0:
                samples.append(np.stack([x, y], axis=1))
        out = np.stack(samples) if samples else (np.zeros((0, n, 2)) if sample_every else None)
        return Rollout(x, y, th, v, out, sumsq, path)

    def settles_within(self, n_steps: int) -> bool:
        """Whether a wheel reaches any command from any other within ``n_steps`` (then the
        wheel speeds at the start of a step are the previous step's command)."""
        v_max = self.limit_units * self.unit_m_s
        v = np.array([[-v_max, v_max]])
        return bool(np.all(self.rollout(v, -v, n_steps).v == -v))

    def stop_steps(self, max_s: float = 2.0) -> int:
        """Physics steps a wheel needs to stop from the top speed under a zero command (at
        most ``max_s`` [s] worth)."""
        v = np.array([[self.limit_units * self.unit_m_s] * 2])
        for n in range(1, max(1, round(max_s / self.dt)) + 1):
            if not self.rollout(v, np.zeros((1, 2)), n).v.any():
                return n
        return max(1, round(max_s / self.dt))
