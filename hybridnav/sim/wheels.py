"""The ``wheels`` dynamics: a Khepera multibody with two driven wheel joints on a floor.

Selected by ``dynamics: wheels`` in the robot config; :meth:`Simulation.step` calls
:func:`step_wheels`. On first use the planar body is replaced by a multibody (built once
per Simulation, cached as ``sim._wheels``):

- base: the chassis cylinder (``body_radius_m`` × ``body_height_m``), its underside
  ``CHASSIS_CLEARANCE_M`` above the floor;
- two wheel links (cylinders of ``wheel_radius_m``) on revolute joints about the axle,
  ``axle_length_m`` apart, driven by velocity control bounded by ``max_wheel_torque_Nm``;
- two ball casters front and back (fixed links, friction ``caster_friction``) whose
  lowest point sits ``CASTER_GAP_M`` above the floor: the robot stands on its wheels and
  a caster touches only when the chassis pitches (so the wheels carry the weight).

A static box below z = 0 is the floor (lateral friction ``wheels.lateral_friction``);
gravity is −9.81 m/s². PyBullet steps at every physics step, so this is slow (a few
hundred times real time): it exists to check that the planar model is faithful. Contacts
with the floor are not obstacle contacts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pybullet as pb

from hybridnav.core.kinematics import speed_response
from hybridnav.sim.world import yaw_quat

GRAVITY_M_S2 = 9.81
CHASSIS_CLEARANCE_M = 0.002  # underside of the chassis above the floor [m]
CASTER_RADIUS_M = 0.003  # ball caster radius [m]
CASTER_GAP_M = 2e-4  # caster bottom above the floor when level [m]
WHEEL_WIDTH_M = 0.003  # [m]
WHEEL_MASS_KG = 0.005  # each wheel [kg]; the chassis gets the rest of mass_kg
CASTER_MASS_KG = 0.001  # each caster [kg]
FLOOR_HALF_M = (100.0, 100.0, 0.05)  # the floor box's half extents [m]
TOUCH_M = 1e-4  # a contact point closer than this is a touch [m] (as robot.TOUCH_M)


@dataclass
class WheelsBody:
    """The multibody's ids and geometry."""

    body: int
    floor: int
    wheel_joints: tuple[int, int]  # (left, right)
    z_base: float  # chassis centre height when standing level [m]


def _quat_x90() -> tuple[float, float, float, float]:
    # rotates a cylinder's z axis onto y (the axle direction)
    s = math.sin(math.pi / 4.0)
    return (s, 0.0, 0.0, s)


def build(sim) -> WheelsBody:
    """Replace the planar body of ``sim`` by the wheeled multibody and add the floor."""
    r, c = sim.robot, sim.client
    wr, hw = r.wheel_radius_m, r.wheels
    pb.setGravity(0.0, 0.0, -GRAVITY_M_S2, physicsClientId=c)
    floor_shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=FLOOR_HALF_M, physicsClientId=c)
    floor = pb.createMultiBody(
        0.0, floor_shape, basePosition=(0.0, 0.0, -FLOOR_HALF_M[2]), physicsClientId=c
    )
    pb.changeDynamics(floor, -1, lateralFriction=1.0, restitution=0.0, physicsClientId=c)

    z_base = CHASSIS_CLEARANCE_M + 0.5 * r.body_height_m
    chassis = pb.createCollisionShape(
        pb.GEOM_CYLINDER, radius=r.body_radius_m, height=r.body_height_m, physicsClientId=c
    )
    wheel = pb.createCollisionShape(
        pb.GEOM_CYLINDER, radius=wr, height=WHEEL_WIDTH_M, physicsClientId=c
    )
    caster = pb.createCollisionShape(pb.GEOM_SPHERE, radius=CASTER_RADIUS_M, physicsClientId=c)
    half_axle = 0.5 * r.axle_length_m
    # Wheel centres sit on the axle at height wr; casters as far out as the body allows.
    wz = wr - z_base
    cx = r.body_radius_m - CASTER_RADIUS_M - 0.001
    cz = CASTER_RADIUS_M + CASTER_GAP_M - z_base
    base_mass = max(r.mass_kg - 2 * WHEEL_MASS_KG - 2 * CASTER_MASS_KG, 0.2 * r.mass_kg)
    q = _quat_x90()
    body = pb.createMultiBody(
        baseMass=base_mass,
        baseCollisionShapeIndex=chassis,
        basePosition=(sim.x, sim.y, z_base),
        baseOrientation=yaw_quat(sim.theta),
        linkMasses=[WHEEL_MASS_KG, WHEEL_MASS_KG, CASTER_MASS_KG, CASTER_MASS_KG],
        linkCollisionShapeIndices=[wheel, wheel, caster, caster],
        linkVisualShapeIndices=[-1, -1, -1, -1],
        linkPositions=[(0.0, half_axle, wz), (0.0, -half_axle, wz), (cx, 0.0, cz), (-cx, 0.0, cz)],
        linkOrientations=[q, q, (0, 0, 0, 1), (0, 0, 0, 1)],
        linkInertialFramePositions=[(0, 0, 0)] * 4,
        linkInertialFrameOrientations=[(0, 0, 0, 1)] * 4,
        linkParentIndices=[0, 0, 0, 0],
        linkJointTypes=[pb.JOINT_REVOLUTE, pb.JOINT_REVOLUTE, pb.JOINT_FIXED, pb.JOINT_FIXED],
        # The wheel frame is rotated so its z is the axle (+y of the body): a positive
        # joint speed then rolls the wheel backward; we drive with negated speeds.
        linkJointAxis=[(0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 0, 1)],
        physicsClientId=c,
    )
    for link in (-1, 0, 1, 2, 3):
        pb.changeDynamics(body, link, linearDamping=0.0, angularDamping=0.0, restitution=0.0,
                          physicsClientId=c)
    for link in (0, 1):
        pb.changeDynamics(body, link, lateralFriction=hw.lateral_friction, rollingFriction=0.0,
                          spinningFriction=0.0, physicsClientId=c)
    for link in (2, 3):
        pb.changeDynamics(body, link, lateralFriction=hw.caster_friction, rollingFriction=0.0,
                          spinningFriction=0.0, physicsClientId=c)
    pb.changeDynamics(body, -1, lateralFriction=0.3, physicsClientId=c)
    # disable the default joint motors (they act as brakes) until we drive them
    pb.setJointMotorControlArray(body, [0, 1], pb.VELOCITY_CONTROL, targetVelocities=[0.0, 0.0],
                                 forces=[0.0, 0.0], physicsClientId=c)
    pb.removeBody(sim.body, physicsClientId=c)
    sim.body = body
    sim.z0 = z_base
    sim.ir_z = z_base
    sim._touching = set()
    return WheelsBody(body, floor, (0, 1), z_base)


def _reset_pose(sim, wb: WheelsBody) -> None:
    c = sim.client
    pb.resetBasePositionAndOrientation(wb.body, (sim.x, sim.y, wb.z_base), yaw_quat(sim.theta),
                                       physicsClientId=c)
    pb.resetBaseVelocity(wb.body, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), physicsClientId=c)
    for j in wb.wheel_joints:
        pb.resetJointState(wb.body, j, 0.0, 0.0, physicsClientId=c)
    sim._synced = True


def step_wheels(sim, n: int = 1) -> None:
    """Advance ``sim`` by n physics steps with the wheeled multibody."""
    wb: WheelsBody | None = getattr(sim, "_wheels", None)
    if wb is None:
        wb = sim._wheels = build(sim)
        _reset_pose(sim, wb)
    elif not sim._synced:  # set_pose() since the last step
        _reset_pose(sim, wb)
    c, dt = sim.client, sim.dt
    gain, dv = sim._gain, sim._dv
    body, floor = wb.body, wb.floor
    joints = list(wb.wheel_joints)
    inv_r = 1.0 / sim.robot.wheel_radius_m
    torque = sim.robot.wheels.max_wheel_torque_Nm
    forces = [torque, torque]
    tl, tr = sim._target
    nl, nr = sim._noise
    vl, vr = sim.v_wheels
    watch = sim.watch
    wx, wy = watch if watch is not None else (0.0, 0.0)
    wmin = sim.watch_min
    movers = sim.arena.movers
    th = sim.theta
    x, y = sim.x, sim.y
    noise = sim.noise_factors(n)
    for i in range(n):
        # motor model: acceleration limit, then the noise (as the planar path)
        vl, vr = speed_response(vl, tl, gain, dv), speed_response(vr, tr, gain, dv)
        if noise is not None:
            nl, nr = noise[2 * i], noise[2 * i + 1]
        al, ar = vl * nl, vr * nr
        sim.t = sim.steps * dt
        if movers:
            if sim.arena.yielding:
                sim.arena.yield_movers(x, y, sim.robot.body_radius_m, sim.t, dt)
            sim.arena.place_movers(sim.t)
        pb.setJointMotorControlArray(
            body, joints, pb.VELOCITY_CONTROL, targetVelocities=[-al * inv_r, -ar * inv_r],
            forces=forces, physicsClientId=c,
        )
        pb.stepSimulation(physicsClientId=c)
        sim.physics_steps += 1
        pos, q = pb.getBasePositionAndOrientation(body, physicsClientId=c)
        yaw = math.atan2(2.0 * (q[3] * q[2] + q[0] * q[1]), 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2]))
        th = th + math.remainder(yaw - th, 2.0 * math.pi)  # keep theta continuous
        x, y = pos[0], pos[1]
        touching = {
            p[2] for p in pb.getContactPoints(bodyA=body, physicsClientId=c)
            if p[8] <= TOUCH_M and p[2] != floor
        }
        for b in touching - sim._touching:
            sim.contacts += 1
            sim.contact_events.append((sim.t + dt, sim._names.get(b, str(b))))
        sim._touching = touching
        if watch is not None:
            dw = math.hypot(x - wx, y - wy)
            if dw < wmin:
                wmin = dw
        sim.steps += 1
    sim.t = sim.steps * dt
    sim.x, sim.y, sim.theta = x, y, th
    sim.watch_min = wmin
    sim.v_wheels = [vl, vr]
    sim.wheel_speeds = (vl * nl, vr * nr)
    sim._synced = True
    # IR: cast rays whenever an obstacle exists (no clearance bookkeeping on this path)
    sim._clear_lb = 0.0 if sim.arena.has_obstacles else math.inf
