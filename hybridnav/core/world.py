"""A world file (configs/worlds/*.yaml): ``WorldConfig`` and its walls, boxes, cylinders,
doors, moving obstacles and start pose.

Pure Python, no PyBullet. The simulator builds the arena from it
(:mod:`hybridnav.sim.world`), the planner decomposes its free space
(:mod:`hybridnav.planning`) and the figures draw it, so it sits below all of them. Lengths
in m, angles in YAML in degrees where the key says ``_deg``; the format is documented key
by key in docs/formats.md. A world file loads through :func:`load_world`, which rejects
unknown keys, wrong types, out-of-range values and inconsistent geometry with a one-line
message. An element's defaults are the three-room world's (configs/worlds/three_rooms.yaml,
the scenario world of configs/paper.yaml; tests/test_config.py holds them equal); the
arena's own keys (``start``, ``time_limit_s``) keep the format's default, and every shipped
world sets its own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from hybridnav.core.config import load_yaml, rng
from hybridnav.core.errors import ConfigError

XY = tuple[float, float]

@dataclass(frozen=True)
class Wall:
    """A straight wall from ``from`` to ``to`` (its centre line), ``thickness_m`` wide."""

    name: str
    from_: XY
    to: XY
    thickness_m: float = field(default=0.01, metadata=rng(gt=0, max=1.0))

    def validate(self, where: str) -> None:
        if math.dist(self.from_, self.to) < 1e-6:
            raise ConfigError(f"{where}: wall {self.name!r} has zero length (from == to)")


@dataclass(frozen=True)
class Box:
    """A box obstacle. ``optional`` elements exist only when a scenario enables them;
    ``known_to_planner: false`` hides it from the planner's world model."""

    name: str
    center: XY
    size: XY = field(metadata=rng(gt=0))
    yaw_deg: float = 0.0
    known_to_planner: bool = True
    optional: bool = False


@dataclass(frozen=True)
class Cylinder:
    name: str
    center: XY
    radius_m: float = field(metadata=rng(gt=0, max=10.0))
    known_to_planner: bool = True
    optional: bool = False


@dataclass(frozen=True)
class Door:
    """A door filling a gap in wall ``wall`` from ``from`` to ``to``.

    ``open`` is its state at t = 0. It toggles at ``toggle_at_s`` (simulated time) or when
    the robot moves on from checkpoint number ``toggle_after_checkpoint`` (0-based; reached,
    or given up when it stopped short), whichever is given. The world model tells the
    planner of the change (a replan).
    """

    name: str
    wall: str
    from_: XY
    to: XY
    thickness_m: float = field(default=0.01, metadata=rng(gt=0, max=1.0))
    open: bool = True
    toggle_at_s: float | None = field(default=None, metadata=rng(min=0))
    toggle_after_checkpoint: int | None = field(default=None, metadata=rng(min=0))
    optional: bool = False

    def validate(self, where: str) -> None:
        if math.dist(self.from_, self.to) < 1e-6:
            raise ConfigError(f"{where}: door {self.name!r} has zero width (from == to)")


@dataclass(frozen=True)
class MovingObstacle:
    """A second Khepera driving a circle of ``radius_m`` around ``center`` at
    ``speed_m_s``, anticlockwise (``ccw``) or clockwise; starts at angle ``phase_deg``.

    ``yield_m`` 0 (the default): it never yields, as the paper's Fig. 8 obstacle follows
    its circle. ``yield_m`` > 0: a non-adversarial mover (§2.5): it waits on its circle
    while the robot's body is nearer its own than ``yield_m`` and ahead of it (in the
    half-plane its velocity points into), and drives on once the robot has moved off."""

    name: str
    center: XY
    radius_m: float = field(metadata=rng(gt=0, max=10.0))
    speed_m_s: float = field(default=0.03, metadata=rng(min=0, max=1.0))
    direction: Literal["ccw", "cw"] = "ccw"
    phase_deg: float = 0.0
    body_radius_m: float = field(default=0.0275, metadata=rng(gt=0, max=1.0))
    optional: bool = False
    yield_m: float = field(default=0.0, metadata=rng(min=0, max=1.0, omit_default=True))  # [m]


@dataclass(frozen=True)
class Pose2D:
    xy: XY = (0.0, 0.0)
    heading_deg: float = 0.0


@dataclass(frozen=True)
class WorldConfig:
    """An arena: see README "World format" and configs/worlds/*.yaml."""

    name: str
    bounds: tuple[float, float, float, float]  # xmin, ymin, xmax, ymax [m]
    wall_height_m: float = field(default=0.05, metadata=rng(gt=0, max=10.0))
    walls: list[Wall] = field(default_factory=list)
    boxes: list[Box] = field(default_factory=list)
    cylinders: list[Cylinder] = field(default_factory=list)
    doors: list[Door] = field(default_factory=list)
    moving_obstacles: list[MovingObstacle] = field(default_factory=list)
    start: Pose2D = field(default_factory=Pose2D)
    goal: XY | None = None
    enable: list[str] = field(default_factory=list)
    time_limit_s: float = field(default=300.0, metadata=rng(gt=0))

    def validate(self, where: str) -> None:
        xmin, ymin, xmax, ymax = self.bounds
        if not (xmax > xmin and ymax > ymin):
            raise ConfigError(f"{where}.bounds: need xmin < xmax and ymin < ymax, got {self.bounds}")
        names = [e.name for e in self.elements()]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ConfigError(f"{where}: element name {sorted(dup)[0]!r} is used twice")
        walls = {w.name: w for w in self.walls}
        for d in self.doors:
            if d.wall not in walls:
                raise ConfigError(
                    f"{where}.doors: door {d.name!r} names wall {d.wall!r}, which does not "
                    f"exist (allowed: {', '.join(sorted(walls)) or 'no walls defined'})"
                )
            w = walls[d.wall]
            if not (_collinear(w.from_, w.to, d.from_) and _collinear(w.from_, w.to, d.to)):
                raise ConfigError(
                    f"{where}.doors: door {d.name!r} does not lie on the line of wall {d.wall!r}"
                )
        optional = {e.name for e in self.elements() if getattr(e, "optional", False)}
        for n in self.enable:
            if n not in optional:
                raise ConfigError(
                    f"{where}.enable: {n!r} is not an optional element of this world "
                    f"(allowed: {', '.join(sorted(optional)) or 'none'})"
                )
        for label, p in (("start.xy", self.start.xy), ("goal", self.goal)):
            if p is not None and not (xmin <= p[0] <= xmax and ymin <= p[1] <= ymax):
                raise ConfigError(f"{where}.{label}: {p} lies outside the world bounds {self.bounds}")

    def elements(self) -> list:
        return [*self.walls, *self.boxes, *self.cylinders, *self.doors, *self.moving_obstacles]

    def is_enabled(self, element) -> bool:
        return not getattr(element, "optional", False) or element.name in self.enable

    def unknown_obstacle_names(self) -> frozenset[str]:
        """The static obstacles (boxes, cylinders) hidden from the planner's world model
        (``known_to_planner: false``)."""
        return frozenset(o.name for o in (*self.boxes, *self.cylinders) if not o.known_to_planner)

    def with_enabled(self, names: list[str]) -> WorldConfig:
        import dataclasses

        w = dataclasses.replace(self, enable=sorted(set(self.enable) | set(names)))
        w.validate(self.name)
        return w


def _collinear(a: XY, b: XY, p: XY, tol: float = 1e-6) -> bool:
    cross = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
    return abs(cross) <= tol * max(1.0, math.dist(a, b))


def load_world(path: str | Path) -> WorldConfig:
    return load_yaml(WorldConfig, path)
