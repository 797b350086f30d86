"""The arena in PyBullet: walls, boxes, cylinders, doors and moving obstacles from a WorldConfig.

All static geometry (walls, boxes, cylinders) is one multi-shape body, so a clearance
query against it is one call. Each door is its own body, parked far away while open.
Each moving obstacle is a Khepera-sized cylinder whose pose is a closed-form function of
its own clock (a circle of given centre, radius, speed and direction): simulated time less
the time it has waited. Only a yielding mover (``yield_m`` > 0) ever waits
(:meth:`Arena.yield_movers`); every other mover's clock is simulated time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pybullet as pb

from hybridnav.core.world import MovingObstacle, WorldConfig

PARKED = (1.0e3, 1.0e3, -1.0e3)  # where an open door waits [m]
IDENTITY = (0.0, 0.0, 0.0, 1.0)


def yaw_quat(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))


def segment_box(a, b, thickness: float, height: float):
    """(centre xyz, half extents, quaternion) of a wall of ``thickness`` along a->b."""
    (x0, y0), (x1, y1) = a, b
    length = math.hypot(x1 - x0, y1 - y0)
    yaw = math.atan2(y1 - y0, x1 - x0)
    # Extend by half the thickness at both ends so that walls meeting at corners close.
    half = (0.5 * length + 0.5 * thickness, 0.5 * thickness, 0.5 * height)
    return ((0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * height), half, yaw_quat(yaw))


def mover_state(m: MovingObstacle, t: float) -> tuple[float, float, float, float, float]:
    """Pose (x, y, yaw) and velocity (vx, vy) of moving obstacle ``m`` at time t [s]."""
    sign = 1.0 if m.direction == "ccw" else -1.0
    omega = sign * m.speed_m_s / m.radius_m
    phi = math.radians(m.phase_deg) + omega * t
    x = m.center[0] + m.radius_m * math.cos(phi)
    y = m.center[1] + m.radius_m * math.sin(phi)
    vx = -m.radius_m * omega * math.sin(phi)
    vy = m.radius_m * omega * math.cos(phi)
    return x, y, phi + sign * 0.5 * math.pi, vx, vy


@dataclass
class DoorBody:
    name: str
    body: int
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    open: bool


@dataclass
class MoverBody:
    spec: MovingObstacle
    body: int
    waited_s: float = 0.0  # [s] time spent yielding: the mover's clock is t - waited_s

    def clock(self, t: float) -> float:
        """[s] The time on the mover's circle at simulated time t."""
        return t - self.waited_s


class Arena:
    """The world's bodies in one PyBullet client."""

    def __init__(self, world: WorldConfig, client: int):
        self.world = world
        self.client = client
        c = client
        h = world.wall_height_m
        # The walls are one static body (a compound shape, "walls"); every enabled box and
        # cylinder is a static body of its own, so contacts and clearances name it.
        walls = [(pb.GEOM_BOX, half, pos, q)
                 for pos, half, q in (segment_box(w.from_, w.to, w.thickness_m, h) for w in world.walls)]
        self.static_body = self._static(walls)
        self.obstacles: list[tuple[str, int]] = []  # (name, body): a list, so no body is lost
        for b in world.boxes:
            if world.is_enabled(b):
                half = (0.5 * b.size[0], 0.5 * b.size[1], 0.5 * h)
                pos = (b.center[0], b.center[1], 0.5 * h)
                self.obstacles.append((b.name, self._static(
                    [(pb.GEOM_BOX, half, pos, yaw_quat(math.radians(b.yaw_deg)))])))
        for cy in world.cylinders:
            if world.is_enabled(cy):
                pos = (cy.center[0], cy.center[1], 0.5 * h)
                self.obstacles.append((cy.name, self._static(
                    [(pb.GEOM_CYLINDER, (cy.radius_m, h), pos, IDENTITY)])))
        self.doors: dict[str, DoorBody] = {}
        for d in world.doors:
            if not world.is_enabled(d):
                continue
            pos, half, q = segment_box(d.from_, d.to, d.thickness_m, h)
            # A door is slightly shorter than its gap so it does not overlap the jambs.
            half = (max(half[0] - d.thickness_m, 1e-4), half[1], half[2])
            shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=c)
            body = pb.createMultiBody(0.0, shape, basePosition=PARKED, physicsClientId=c)
            self.doors[d.name] = DoorBody(d.name, body, pos, q, open=True)
            self.set_door(d.name, d.open)
        self.movers: list[MoverBody] = []
        for m in world.moving_obstacles:
            if not world.is_enabled(m):
                continue
            shape = pb.createCollisionShape(
                pb.GEOM_CYLINDER, radius=m.body_radius_m, height=0.03, physicsClientId=c
            )
            body = pb.createMultiBody(0.0, shape, basePosition=PARKED, physicsClientId=c)
            self.movers.append(MoverBody(m, body))
        self.mover_speed_max = max((m.spec.speed_m_s for m in self.movers), default=0.0)
        self.yielding = [m for m in self.movers if m.spec.yield_m > 0]
        self.yield_max_m = max((m.spec.yield_m for m in self.yielding), default=0.0)
        self.place_movers(0.0)

    def _static(self, parts) -> int | None:
        """One static body from (shape type, size, position, orientation) parts; a box's size
        is its half extents, a cylinder's (radius, length)."""
        if not parts:
            return None
        types = [t for t, *_ in parts]
        shape = pb.createCollisionShapeArray(
            shapeTypes=types,
            halfExtents=[sz if t == pb.GEOM_BOX else (0.0, 0.0, 0.0) for t, sz, *_ in parts],
            radii=[sz[0] if t == pb.GEOM_CYLINDER else 0.0 for t, sz, *_ in parts],
            lengths=[sz[1] if t == pb.GEOM_CYLINDER else 0.0 for t, sz, *_ in parts],
            collisionFramePositions=[pos for *_, pos, _ in parts],
            collisionFrameOrientations=[q for *_, q in parts],
            physicsClientId=self.client,
        )
        return pb.createMultiBody(0.0, shape, physicsClientId=self.client)

    @property
    def has_obstacles(self) -> bool:
        return (self.static_body is not None or bool(self.obstacles) or bool(self.doors)
                or bool(self.movers))

    def set_door(self, name: str, open_: bool) -> None:
        d = self.doors[name]
        if d.open == open_:
            return
        d.open = open_
        pos = PARKED if open_ else d.pos
        pb.resetBasePositionAndOrientation(d.body, pos, d.quat, physicsClientId=self.client)

    def mover_pose(self, m: MoverBody, t: float) -> tuple[float, float, float, float, float]:
        """(x, y, yaw, vx, vy) of mover ``m`` at simulated time t, on its own clock (the
        velocity is its circle's, also while it waits: it is placed, not driven)."""
        return mover_state(m.spec, m.clock(t))

    def yield_movers(self, x: float, y: float, robot_radius_m: float, t: float, dt: float) -> None:
        """Before the physics step from t: each yielding mover whose way the robot (centre
        (x, y)) blocks waits this step (its clock stands still): the bodies' surfaces
        nearer than its ``yield_m`` and the robot in the half-plane its velocity points
        into. The others drive on."""
        for m in self.yielding:
            mx, my, _, vx, vy = mover_state(m.spec, m.clock(t))
            dx, dy = x - mx, y - my
            gap = math.hypot(dx, dy) - robot_radius_m - m.spec.body_radius_m
            if gap < m.spec.yield_m and dx * vx + dy * vy > 0.0:
                m.waited_s += dt

    def place_movers(self, t: float) -> None:
        for m in self.movers:
            x, y, yaw, vx, vy = mover_state(m.spec, m.clock(t))
            pb.resetBasePositionAndOrientation(
                m.body, (x, y, 0.015), yaw_quat(yaw), physicsClientId=self.client
            )
            pb.resetBaseVelocity(m.body, (vx, vy, 0.0), (0.0, 0.0, 0.0), physicsClientId=self.client)

    def obstacle_bodies(self) -> list[int]:
        out = [] if self.static_body is None else [self.static_body]
        out += [body for _, body in self.obstacles]
        out += [d.body for d in self.doors.values() if not d.open]
        out += [m.body for m in self.movers]
        return out

    def body_names(self) -> dict[int, str]:
        names = {} if self.static_body is None else {self.static_body: "walls"}
        names.update({body: name for name, body in self.obstacles})
        names.update({d.body: d.name for d in self.doors.values()})
        names.update({m.body: m.spec.name for m in self.movers})
        return names

    def clearance(self, robot_body: int, horizon: float) -> float:
        """Smallest surface distance [m] from the robot to any obstacle, capped at horizon."""
        best = horizon
        for b in self.obstacle_bodies():
            for cp in pb.getClosestPoints(robot_body, b, horizon, physicsClientId=self.client):
                if cp[8] < best:
                    best = cp[8]
        return best
