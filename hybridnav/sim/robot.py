"""The simulated Khepera: body, motor model, IR sensors, contacts, and the stepping loop.

``Simulation`` owns one PyBullet client (DIRECT mode), always disconnected on ``close``
or on leaving its ``with`` block. Per physics step (``robot.physics_dt_s``, 16 ms):

1. the motor model moves each wheel's speed toward its command (speed mode: a first-order
   lag of ``motor_time_constant_s``; or the position-mode ramp of ``accel_limit_m_s2``,
   :func:`hybridnav.core.kinematics.speed_response`) and multiplies it by a noise factor;
2. the body moves along the exact arc of those wheel speeds.

Where the robot is provably far from every obstacle (its clearance, measured with one
``getClosestPoints`` per obstacle body, exceeds the distance it and the moving obstacles
can cover before the next check), step 2 is computed here without calling PyBullet. Near
obstacles, PyBullet steps the body at every physics step: the arc's displacement is set
as the body's velocity, ``stepSimulation`` resolves contacts, and the pose is read back.
Both paths give the same pose in free space (tested), so the shortcut is exact; only the
cost differs. IR rays are always cast with one ``rayTestBatch`` when an obstacle can be
in range, otherwise the readings are the sensors' background noise.

The ``wheels`` dynamics (robot config ``dynamics: wheels``) instead drives two wheel
joints on a floor with friction and steps PyBullet every physics step (slow; for checking
that the planar model is faithful): see :mod:`hybridnav.sim.wheels`.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as pb

from hybridnav.core.kinematics import SPEED_SNAP_M_S, arc_step, quantize_command
from hybridnav.core.robot import RobotConfig
from hybridnav.core.world import WorldConfig
from hybridnav.sim import _kernels as _K
from hybridnav.sim.world import Arena, mover_state, yaw_quat

CLEARANCE_HORIZON_M = 0.25  # how far one clearance query looks [m]
CONTACT_MARGIN_M = 0.002  # keep this far from obstacles before trusting the shortcut [m]
TOUCH_M = 1e-4  # a contact point closer than this is a touch [m]
PHYSICS_BATCH = 8  # physics steps near obstacles between two clearance queries
_NO_DRAWS = np.empty(0)  # for the kernel: no per-step noise draws


class UniformBuffer:
    """Uniform [0, 1) draws from a Generator, fetched in blocks (cheap per draw, seeded).

    ``take(k, view)`` hands out the next k draws u (one stream, one position) as they are
    (``view`` None) or through a named elementwise transform given at construction, e.g.
    the noise factors 1 + a (2u - 1). A view is computed a block at a time, when it is
    first asked for; it holds the same doubles as transforming each draw in Python (the
    same operations, in order). ``reserve(k)`` shows a compiled kernel the raw draws, which
    it transforms itself (the same operations again), and ``advance(k)`` hands them out.
    """

    def __init__(self, rng: np.random.Generator, block: int = 4096, views=None):
        self.rng = rng
        self.block = block
        self._f = dict(views or {})
        self._raw = np.empty(0)  # the draws not yet handed out start at self._i
        self._lists: dict[str | None, list[float]] = {}  # the block as floats, by view
        self._i = 0

    def _refill(self, k: int) -> None:
        new = self.rng.random(max(self.block, k))
        self._raw = np.concatenate([self._raw[self._i:], new])
        self._lists = {}
        self._i = 0

    def _list(self, view: str | None) -> list[float]:
        out = self._lists.get(view)
        if out is None:
            out = self._lists[view] = (self._raw if view is None
                                       else self._f[view](self._raw)).tolist()
        return out

    def take(self, k: int, view: str | None = None) -> list[float]:
        """The next k draws as a list (through transform ``view``)."""
        if self._i + k > len(self._raw):
            self._refill(k)
        out = self._list(view)[self._i:self._i + k]
        self._i += k
        return out

    def next(self, view: str | None = None) -> float:
        """The next draw (through transform ``view``)."""
        if self._i >= len(self._raw):
            self._refill(1)
        u = self._list(view)[self._i]
        self._i += 1
        return u

    def reserve(self, k: int) -> tuple[np.ndarray, int]:
        """(array, j): the next k raw draws are ``array[j:j + k]``, not yet handed out
        (fetched as ``take(k)`` would, so the stream does not depend on who reads it)."""
        if self._i + k > len(self._raw):
            self._refill(k)
        return self._raw, self._i

    def advance(self, k: int) -> None:
        """Hand out the k draws ``reserve(k)`` showed."""
        self._i += k

    def view(self, name: str) -> list[float]:
        """The current block through transform ``name`` (indexed as ``reserve``'s j)."""
        return self._list(name)


class Simulation:
    """A robot in an arena, stepped in simulated time.

    Args:
        world: the arena.
        robot: the robot parameters.
        rng: the only source of randomness (motion and sensor noise).
        pose: start pose (x [m], y [m], heading [rad]); default the world's start.
    """

    def __init__(
        self,
        world: WorldConfig,
        robot: RobotConfig,
        rng: np.random.Generator,
        pose: tuple[float, float, float] | None = None,
    ):
        if not isinstance(rng, np.random.Generator):
            raise TypeError("rng must be a numpy.random.Generator")
        self.world = world
        self.robot = robot
        self.rng = rng
        a, bg = robot.motion_noise, robot.ir.background_max + 1.0
        self._ir_levels = bg  # a background reading is floor(u · this)
        self._u = UniformBuffer(rng, views={
            "wheel_noise": lambda u: 1.0 + a * (2.0 * u - 1.0),  # noise_factors
            "ir_background": lambda u: np.floor(u * bg),  # read_ir: float(int(u * bg)), u >= 0
        })
        self.client = pb.connect(pb.DIRECT)
        try:
            self._setup(pose)
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ set-up
    def _setup(self, pose) -> None:
        r, c = self.robot, self.client
        pb.setGravity(0.0, 0.0, 0.0, physicsClientId=c)
        pb.setTimeStep(r.physics_dt_s, physicsClientId=c)
        self.dt = r.physics_dt_s
        self.arena = Arena(self.world, c)
        if pose is None:
            pose = (*self.world.start.xy, math.radians(self.world.start.heading_deg))
        self.x, self.y, self.theta = (float(v) for v in pose)
        self.z0 = 0.5 * r.body_height_m
        shape = pb.createCollisionShape(
            pb.GEOM_CYLINDER, radius=r.body_radius_m, height=r.body_height_m, physicsClientId=c
        )
        self.body = pb.createMultiBody(
            r.mass_kg, shape, basePosition=(self.x, self.y, self.z0),
            baseOrientation=yaw_quat(self.theta), physicsClientId=c,
        )
        pb.changeDynamics(
            self.body, -1, linearDamping=0.0, angularDamping=0.0, lateralFriction=0.3,
            restitution=0.0, physicsClientId=c,
        )
        self.t = 0.0  # simulated time [s]
        self.steps = 0  # physics steps taken
        self.cmd = (0, 0)  # last command [speed units]
        self._target = (0.0, 0.0)  # commanded wheel speeds [m/s]
        self._noise = (1.0, 1.0)  # the current noise factors
        self._noise_per_step = r.motion_noise > 0.0 and r.motion_noise_per == "physics_step"
        self._draws_noise = r.motion_noise > 0.0 and not self._noise_per_step  # by command
        self.v_wheels = [0.0, 0.0]  # wheel speeds before noise (the motor response) [m/s]
        self.wheel_speeds = (0.0, 0.0)  # actual wheel speeds [m/s]
        self._gain, self._dv = r.motor_gains()  # per physics step (speed_response)
        self._kpar = np.array([self._gain, self._dv, SPEED_SNAP_M_S, r.axle_length_m, self.dt,
                               r.motion_noise, self._ir_levels])  # for _kernels.free_ticks
        self._step_max = (
            (r.v_max_m_s * (1.0 + r.motion_noise) + self.arena.mover_speed_max) * self.dt
        )
        self._free_steps = 0 if self.arena.has_obstacles else 1 << 62
        self._free_world = r.dynamics != "wheels" and not self.arena.has_obstacles
        self._phys_steps = 0
        self._clear_lb = 0.0 if self.arena.has_obstacles else math.inf  # lower bound [m]
        self._synced = True
        self._touching: set[int] = set()
        self.contacts = 0
        self.contact_events: list[tuple[float, str]] = []
        self._names = self.arena.body_names()
        self.physics_steps = 0  # steps PyBullet stepped (diagnostics, benchmark)
        self.watch: tuple[float, float] | None = None  # a point whose closest approach ...
        self.watch_min = math.inf  # ... is tracked at every physics step [m]
        ir = r.ir
        self._ir = [
            (
                r.body_radius_m * math.cos(math.radians(p)),
                r.body_radius_m * math.sin(math.radians(p)),
                math.radians(p),
                math.radians(d),
            )
            for p, d in zip(ir.positions_deg, ir.directions_deg, strict=True)
        ]
        self.ir_readings = [0.0] * len(self._ir)
        # the unknown obstacles to watch for ({body: name}; architecture.map_unknown_obstacles):
        # read_ir moves one to seen_new once a sensor's nearest ray hits it with a reading
        # above seen_threshold; empty (the default) leaves read_ir as it was
        self.seen_watch: dict[int, str] = {}
        self.seen_threshold = math.inf
        self.seen_new: list[str] = []
        # each sensor casts a fan of rays over its cone; the nearest hit sets its reading
        n_rays = ir.rays_per_sensor
        half = 0.5 * math.radians(ir.aperture_deg)
        self._ray_offsets = (
            [0.0] if n_rays == 1 else [-half + 2.0 * half * i / (n_rays - 1) for i in range(n_rays)]
        )
        self.ir_offset_m = 5e-4  # rays start this far outside the body (no self-hit) [m]
        self.ir_z = 0.5 * r.body_height_m

    def close(self) -> None:
        if getattr(self, "client", None) is not None and self.client >= 0:
            try:
                pb.disconnect(physicsClientId=self.client)
            finally:
                self.client = -1

    def __enter__(self) -> Simulation:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):  # a last resort; use close() or `with`
        try:
            self.close()
        except Exception:
            pass

    # ------------------------------------------------------------------ state
    @property
    def pose(self) -> tuple[float, float, float]:
        return self.x, self.y, self.theta

    def set_pose(self, x: float, y: float, theta: float) -> None:
        self.x, self.y, self.theta = float(x), float(y), float(theta)
        self._synced = False
        self._invalidate()

    def _invalidate(self) -> None:
        if self.arena.has_obstacles:
            self._free_steps = 0
            self._phys_steps = 0
            self._clear_lb = 0.0

    def set_door(self, name: str, open_: bool) -> None:
        self.arena.set_door(name, open_)
        self._invalidate()

    # ------------------------------------------------------------------ motors
    def command(self, left: float, right: float) -> tuple[int, int]:
        """Send a wheel-speed command in Khepera units; rounded to integers and clipped.

        Draws this command's noise factors (each wheel × U[1-n, 1+n]). Returns the
        integer command actually applied.
        """
        lim = self.robot.speed_limit_units
        cl, cr = quantize_command(left, lim), quantize_command(right, lim)
        unit = self.robot.speed_unit_m_s
        self.cmd = (cl, cr)
        self._target = (cl * unit, cr * unit)
        if self._draws_noise:
            self._noise = (self._u.next("wheel_noise"), self._u.next("wheel_noise"))
        return self.cmd

    @property
    def command_draws_noise(self) -> bool:
        """Whether ``command`` draws noise factors (noise held per command), so that
        sending the same command again is not a no-op."""
        return self._draws_noise

    def noise_factors(self, n: int) -> list[float] | None:
        """2n per-step noise factors (left, right, left, ...) or None when held per command."""
        if not self._noise_per_step:
            return None
        return self._u.take(2 * n, "wheel_noise")

    @property
    def stopped(self) -> bool:
        """True when both wheels stand still."""
        return self.v_wheels[0] == 0.0 and self.v_wheels[1] == 0.0

    # ------------------------------------------------------------------ stepping
    def step(self, n: int = 1) -> None:
        """Advance n physics steps.

        A stretch of free steps (``_free_steps``: no obstacle can be reached) runs as one
        compiled kernel (:func:`hybridnav.sim._kernels.free_steps`); a step near obstacles
        runs here, with PyBullet. Both do the same arithmetic, so where a step runs does
        not change its result."""
        if self.robot.dynamics == "wheels":
            from hybridnav.sim.wheels import step_wheels

            step_wheels(self, n)
            return
        dt, gain, dv = self.dt, self._gain, self._dv
        axle = self.robot.axle_length_m
        tl, tr = self._target
        nl, nr = self._noise
        vl, vr = self.v_wheels
        x, y, th = self.x, self.y, self.theta
        watch = self.watch
        wx, wy = watch if watch is not None else (0.0, 0.0)
        wmin = self.watch_min
        # the 2n per-step noise factors (left, right, left, ...) are drawn now, as one take
        if self._noise_per_step:
            draws, j0 = self._u.reserve(2 * n)
            noise = self._u.view("wheel_noise")
            self._u.advance(2 * n)
        else:
            draws, j0, noise = _NO_DRAWS, -1, None
        free, phys, synced = self._free_steps, self._phys_steps, self._synced
        i = 0
        while i < n:
            if free > 0:  # no obstacle within reach: the stretch in one kernel call
                k = min(n - i, free)
                x, y, th, vl, vr, nl, nr, wmin, moved = _K.free_steps(
                    k, x, y, th, vl, vr, tl, tr, nl, nr, gain, dv, SPEED_SNAP_M_S, axle, dt,
                    draws, j0 + 2 * i if j0 >= 0 else -1, self.robot.motion_noise,
                    watch is not None, wx, wy, wmin)
                if moved and synced:
                    self._synced = synced = False
                free -= k
                self.steps += k
                i += k
                continue
            # near obstacles: one step, PyBullet's. The motor model (the homeostatic level,
            # kinematics.speed_response inlined), then the noise, as _kernels.free_steps
            if vl != tl:
                st = gain * (tl - vl)
                vl += dv if st > dv else (-dv if st < -dv else st)
                if -SPEED_SNAP_M_S < tl - vl < SPEED_SNAP_M_S:
                    vl = tl
            if vr != tr:
                st = gain * (tr - vr)
                vr += dv if st > dv else (-dv if st < -dv else st)
                if -SPEED_SNAP_M_S < tr - vr < SPEED_SNAP_M_S:
                    vr = tr
            if noise is not None:
                nl, nr = noise[j0 + 2 * i], noise[j0 + 2 * i + 1]
            al, ar = vl * nl, vr * nr
            v = 0.5 * (al + ar)
            w = (ar - al) / axle
            if phys <= 0:
                self.x, self.y, self.theta = x, y, th
                self._free_steps, self._phys_steps = free, phys
                self._refresh_clearance()
                free, phys, synced = self._free_steps, self._phys_steps, self._synced
            if free > 0:  # the clearance allows free steps from this one on
                free -= 1
                if v != 0.0 or w != 0.0:
                    if synced:
                        self._synced = synced = False
                    x, y, th = arc_step(x, y, th, v, w, dt)
            else:
                phys -= 1
                self.t = self.steps * dt
                x, y, th = self._physics_step(x, y, th, v, w)
                synced = self._synced
            if watch is not None:
                dw = math.hypot(x - wx, y - wy)
                if dw < wmin:
                    wmin = dw
            self.steps += 1
            i += 1
        self._free_steps, self._phys_steps = free, phys
        self.t = self.steps * dt
        self.watch_min = wmin
        self.v_wheels = [vl, vr]
        self.wheel_speeds = (vl * nl, vr * nr)
        self.x, self.y, self.theta = x, y, th
        if self.arena.has_obstacles:
            self._clear_lb = max(0.0, self._clear_lb - n * self._step_max)

    @property
    def can_advance_free(self) -> bool:
        """Whether :meth:`advance_free` applies: the planar body in a world without
        obstacles, where every physics step is free and every IR reading background."""
        return self._free_world

    def advance_free(self, ticks: int, per: int, tail: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """``ticks`` times ``step(per)`` then ``read_ir()``, then ``step(tail)``, as one
        kernel call (:func:`hybridnav.sim._kernels.free_ticks`), where ``can_advance_free``.

        The same draws in the same order, the same state and readings as that loop.
        Returns each tick's readings, shape (ticks, n_sensors), and the pose (x [m],
        y [m], theta [rad]) at its reading, shape (ticks, 3)."""
        if not self._free_world:
            raise RuntimeError("advance_free needs the planar body in a world without obstacles")
        n_ir, per_step = len(self._ir), self._noise_per_step
        need = ticks * n_ir + (2 * (ticks * per + tail) if per_step else 0)
        draws, j0 = self._u.reserve(need)
        readings, poses = np.empty((ticks, n_ir)), np.empty((ticks, 3))
        watch = self.watch
        wx, wy = watch if watch is not None else (0.0, 0.0)
        (vl, vr), (tl, tr), (nl, nr) = self.v_wheels, self._target, self._noise
        (self.x, self.y, self.theta, vl, vr, nl, nr, self.watch_min, moved, j) = _K.free_ticks(
            ticks, tail, per, self.x, self.y, self.theta, vl, vr, tl, tr, nl, nr, self._kpar,
            draws, j0, per_step, watch is not None, wx, wy, self.watch_min, readings, poses)
        self._u.advance(need)
        self.v_wheels = [vl, vr]
        self.wheel_speeds = (vl * nl, vr * nr)
        if moved:
            self._synced = False
        n = ticks * per + tail
        self._free_steps -= n
        self.steps += n
        self.t = self.steps * self.dt
        if ticks:
            self.ir_readings = readings[-1].tolist()
        return readings, poses

    def _sync(self) -> None:
        if not self._synced:
            pb.resetBasePositionAndOrientation(
                self.body, (self.x, self.y, self.z0), yaw_quat(self.theta),
                physicsClientId=self.client,
            )
            self._synced = True

    def clearance(self, horizon_m: float = CLEARANCE_HORIZON_M) -> float:
        """Smallest surface distance [m] from the robot, at its current pose, to any
        obstacle (walls, boxes, cylinders, closed doors, movers at time t), capped at
        ``horizon_m``; negative while penetrating. Syncs the PyBullet body first (it is
        left stale while the free-space shortcut runs)."""
        self._sync()
        self.arena.place_movers(self.t)
        return self.arena.clearance(self.body, horizon_m)

    def _refresh_clearance(self) -> None:
        """Measure clearance and grant the steps that cannot reach any obstacle. Called
        inside a step(n) call: the clock is set to this step first, so that the movers
        stand where they are now, not where they were when the call began."""
        self.t = self.steps * self.dt
        self._sync()
        self.arena.place_movers(self.t)
        d = self.arena.clearance(self.body, CLEARANCE_HORIZON_M)
        self._clear_lb = d
        # a yielding mover decides at physics steps only: none is granted within its yield_m
        k = int((d - CONTACT_MARGIN_M - self.arena.yield_max_m) / self._step_max)
        if k >= 2:
            self._free_steps = k
            self._touching = set()
        else:  # near an obstacle: let PyBullet step for a while before asking again
            self._phys_steps = PHYSICS_BATCH

    def _physics_step(self, x, y, th, v, w):
        c = self.client
        self._sync()
        if self.arena.yielding:
            self.arena.yield_movers(x, y, self.robot.body_radius_m, self.t, self.dt)
        for m in self.arena.movers:
            # movers follow their circle: placed at t (on their own clocks) each step
            mx, my, myaw, vx, vy = mover_state(m.spec, m.clock(self.t))
            pb.resetBasePositionAndOrientation(m.body, (mx, my, 0.015), yaw_quat(myaw), physicsClientId=c)
        x2, y2, th2 = arc_step(x, y, th, v, w, self.dt)
        pb.resetBaseVelocity(
            self.body, ((x2 - x) / self.dt, (y2 - y) / self.dt, 0.0), (0.0, 0.0, w),
            physicsClientId=c,
        )
        pb.stepSimulation(physicsClientId=c)
        self.physics_steps += 1
        pos, q = pb.getBasePositionAndOrientation(self.body, physicsClientId=c)
        yaw = math.atan2(2.0 * (q[3] * q[2] + q[0] * q[1]), 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2]))
        # keep the body planar (contacts can tip a free cylinder)
        if abs(pos[2] - self.z0) > 1e-7 or abs(q[0]) > 1e-7 or abs(q[1]) > 1e-7:
            pb.resetBasePositionAndOrientation(
                self.body, (pos[0], pos[1], self.z0), yaw_quat(yaw), physicsClientId=c
            )
        # unwrap yaw near the integrated heading so theta stays continuous
        yaw = th2 + math.remainder(yaw - th2, 2.0 * math.pi)
        touching = {
            p[2] for p in pb.getContactPoints(bodyA=self.body, physicsClientId=c) if p[8] <= TOUCH_M
        }
        for b in touching - self._touching:
            self.contacts += 1
            self.contact_events.append((self.t + self.dt, self._names.get(b, str(b))))
        self._touching = touching
        return pos[0], pos[1], yaw

    # ------------------------------------------------------------------ sensors
    def read_ir(self) -> list[float]:
        """The 8 IR readings (0…max_reading), one rayTestBatch when anything can be in range."""
        ir = self.robot.ir
        u = self._u
        if self._clear_lb > ir.range_m + 2 * self.ir_offset_m:
            out = u.take(len(self._ir), "ir_background")
        else:
            self.arena.place_movers(self.t)
            x, y, th, z = self.x, self.y, self.theta, self.ir_z
            c, s = math.cos(th), math.sin(th)
            frm, to = [], []
            off, rng_m = self.ir_offset_m, ir.range_m
            offsets = self._ray_offsets
            for px, py, _pa, da in self._ir:
                wx, wy = x + c * px - s * py, y + s * px + c * py
                for o in offsets:
                    a = th + da + o
                    ca, sa = math.cos(a), math.sin(a)
                    frm.append((wx + off * ca, wy + off * sa, z))
                    to.append((wx + (off + rng_m) * ca, wy + (off + rng_m) * sa, z))
            hits = pb.rayTestBatch(frm, to, physicsClientId=self.client)
            out = []
            mx, nz = ir.max_reading, ir.noise
            n_rays = len(offsets)
            watch = self.seen_watch
            for i in range(len(self._ir)):
                frac = min(
                    (h[2] for h in hits[i * n_rays:(i + 1) * n_rays] if h[0] >= 0 and h[0] != self.body),
                    default=None,
                )
                if frac is None:
                    out.append(u.next("ir_background"))
                else:
                    dist = off + frac * rng_m
                    r = self.ir_response(dist) * (1.0 + nz * (2.0 * u.next() - 1.0))
                    out.append(min(mx, max(r, 0.0)))
                    if watch and out[-1] > self.seen_threshold:  # map_unknown_obstacles only
                        self._saw(hits[i * n_rays:(i + 1) * n_rays], frac)
        self.ir_readings = out
        return out

    def _saw(self, rays, frac: float) -> None:
        """A sensor's reading is above seen_threshold: the body its nearest ray hit (the
        lowest id among equally near ones) moves to seen_new if it is watched."""
        body = min(h[0] for h in rays if h[2] == frac and h[0] >= 0 and h[0] != self.body)
        if body in self.seen_watch:
            self.seen_new.append(self.seen_watch.pop(body))

    def ir_response(self, dist_m: float) -> float:
        """Noise-free reading for an obstacle at dist_m from the sensor."""
        ir = self.robot.ir
        x = max(0.0, min(1.0, dist_m / ir.range_m))
        return ir.max_reading * (1.0 - x) ** ir.response_exponent
