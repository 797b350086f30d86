"""The project's own loop, paused at every target-reaching tick: the core of the envs.

A Gymnasium env must hand the observation back before it is given the action, but the
project's loop (``Architecture.run``, inside ``protocols.evaluate`` or
``scenarios.simulate``) calls its target-reaching module for the command in the middle of
a tick. So the env runs that very function, unchanged, in a greenlet, with a
:class:`Loop` as its target-reaching module: ``Loop.control(alpha, d)`` switches to the
env with the observation and returns, when the env switches back, the action as c_p.
Nothing of the simulation is re-implemented here; a greenlet switch costs about a
microsecond, and a paused run is just a suspended Python frame (no thread, no process).
"""

from __future__ import annotations

import math

import numpy as np
from greenlet import GreenletExit, greenlet


class Hooks:
    """The Architecture's logger interface: hears of the run (its simulator, the
    Architecture, the IR readings, the ended targets) and forwards every call to the run's
    real logger when there is one (an MCAP log). Without one it asks for no avoidance ticks
    (``logs_avoidance``), unless the env needs the IR readings, so the free-space kernels
    run as in an unlogged evaluation."""

    def __init__(self, sim, inner=None, readings: bool = False):
        self.sim, self.inner, self.arch = sim, inner, None
        self.readings = None  # the last IR scan (8 readings) of an avoidance tick
        self.ended: list = []  # TargetRecords ended since the env last looked
        self.logs_avoidance = readings or (inner is not None
                                           and getattr(inner, "logs_avoidance", True))
        self.takes_pose = inner is not None and getattr(inner, "takes_pose", False)

    def log_avoidance(self, t, arch, readings, *pose) -> None:
        self.arch, self.readings = arch, readings
        if self.inner is not None:
            self.inner.log_avoidance(t, arch, readings, *pose)

    def log_target_reaching(self, t, arch, target, applied) -> None:
        self.arch = arch
        if self.inner is not None:
            self.inner.log_target_reaching(t, arch, target, applied)

    def log_event(self, t, level, kind, msg) -> None:
        if self.inner is not None:
            self.inner.log_event(t, level, kind, msg)

    def log_world(self, t, arch) -> None:
        self.arch = arch
        if self.inner is not None:
            self.inner.log_world(t, arch)

    def target_ended(self, t, rec) -> None:
        self.ended.append(rec)
        inner = getattr(self.inner, "target_ended", None)
        if inner is not None:
            inner(t, rec)

    def close(self, success: bool = True) -> None:
        if self.inner is not None:
            self.inner.close(success=success)


class Loop:
    """One run of ``fn(module, logger_factory)`` (the project's evaluation or scenario
    function), paused at each call of ``module.control``. :meth:`start` and :meth:`send`
    return ``("tick", alpha, d)`` while it runs and ``("end", result)`` when ``fn`` has
    returned. ``inner_factory(sim)``: the run's real logger (None: no log)."""

    method = "policy"  # names the module in summaries and logs
    step = None

    def __init__(self, fn, inner_factory=None, readings: bool = False):
        self.hooks: Hooks | None = None
        self._inner, self._readings = inner_factory, readings

        def factory(sim):
            inner = self._inner(sim) if self._inner is not None else None
            self.hooks = Hooks(sim, inner, self._readings)
            return self.hooks

        self._g = greenlet(lambda: ("end", fn(self, factory)))

    def control(self, alpha: float, d: float):  # called by the Architecture, in the greenlet
        c_p = self._g.parent.switch(("tick", alpha, d))
        return c_p, -1

    def start(self):
        return self._g.switch()

    def send(self, c_p: np.ndarray):
        return self._g.switch(c_p)

    @property
    def running(self) -> bool:
        return bool(self._g) and not self._g.dead

    def abandon(self) -> None:
        """End a paused run: its simulator is closed and a log left ``.partial`` (the
        project's rule for a run that did not end)."""
        if self.running:
            try:
                self._g.throw(GreenletExit)
            except GreenletExit:
                pass


def command(action, c_star: float) -> np.ndarray:
    """An action -> c_p: a finite (left, right) pair in speed units, clipped to +-c*."""
    try:
        left, right = action.tolist() if type(action) is np.ndarray else action
        left, right = float(left), float(right)
    except (TypeError, ValueError):
        raise ValueError(f"action must be 2 wheel commands (speed units), got {action!r}") from None
    if -c_star <= left <= c_star and -c_star <= right <= c_star:  # the usual case: no clip
        return np.array((left, right))
    if not (math.isfinite(left) and math.isfinite(right)):
        raise ValueError(f"action must be finite, got {action!r}")
    return np.array((min(max(left, -c_star), c_star), min(max(right, -c_star), c_star)))


def mm(x_m: float) -> float:
    return 1000.0 * x_m


def finite_or(x: float, default: float) -> float:
    return x if math.isfinite(x) else default
