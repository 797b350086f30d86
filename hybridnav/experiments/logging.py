"""MCAP logging of runs: what the architecture's modules did, for Foxglove and pandas.

A :class:`RunLogger` is the ``logger`` the :class:`~hybridnav.architecture.Architecture`
calls. Topics (see :mod:`hybridnav.recording`): ``/tf`` and ``/robot/pose`` (robot pose),
``/scene`` (walls, obstacles, doors as they open or close, checkpoints, the moving
obstacle), ``/sensors/ir`` (the 8 IR readings), ``/log`` (checkpoint reached, replan,
door, contact, target ended) and ``/controller`` (u_p, winner and its weights, c_p, c_o,
c, wheel speeds). All stamps are simulated time.

Training logs at the target-reaching rate only, every ``training.log_every``-th step
(no IR or avoidance messages), which keeps a 100,000-step log small. Evaluations log every
target-reaching tick the same lean way when their world has no obstacle (the 50-target
test in the free world: there every avoidance tick reads background noise and emits
c_o = 0, so its pose and IR scan would only repeat the arc of the tick's command at
8 times the rate and triple the job's cost); ``full=True`` (``hybridnav evaluate
--full-log``) logs every avoidance tick, as scenario logs always do. A scenario's seeded
*variants* each get a lean log (:func:`scenario_logger_factory` with ``variant``): ``/tf``,
``/sensors/ir`` and the moving obstacles every second avoidance tick (0.256 s), no
``/robot/pose`` (``/tf`` places the robot), and every ``/log`` event, ``/controller`` step
and ``/scene`` change, so that any failed variant can be opened in Foxglove without
rerunning it.
"""

from __future__ import annotations

import math

import numpy as np

from hybridnav.recording import Recorder, provenance
from hybridnav.recording.writer import KIND_C, KIND_M, KIND_W, as_python

WALL_RGBA = [0.35, 0.35, 0.38, 1.0]
OBSTACLE_RGBA = [0.1, 0.1, 0.1, 1.0]
DOOR_RGBA = [0.6, 0.3, 0.1, 1.0]
CHECKPOINT_RGBA = [0.1, 0.6, 0.1, 1.0]
MOVER_RGBA = [0.8, 0.2, 0.2, 1.0]


def world_entities(world, closed_doors=(), checkpoints=()) -> list[dict]:
    """Scene entities (hybridnav.recording.Recorder.scene format) for a world."""
    h = world.wall_height_m
    out = []
    for w in world.walls:
        (x0, y0), (x1, y1) = w.from_, w.to
        out.append({"id": f"wall/{w.name}", "kind": "cube", "x": 0.5 * (x0 + x1), "y": 0.5 * (y0 + y1),
                    "yaw": math.atan2(y1 - y0, x1 - x0),
                    "size": [math.hypot(x1 - x0, y1 - y0) + w.thickness_m, w.thickness_m, h],
                    "color": WALL_RGBA})
    for b in world.boxes:
        if world.is_enabled(b):
            out.append({"id": f"box/{b.name}", "kind": "cube", "x": b.center[0], "y": b.center[1],
                        "yaw": math.radians(b.yaw_deg), "size": [b.size[0], b.size[1], h],
                        "color": OBSTACLE_RGBA})
    for c in world.cylinders:
        if world.is_enabled(c):
            out.append({"id": f"cylinder/{c.name}", "kind": "cylinder", "x": c.center[0],
                        "y": c.center[1], "size": [2 * c.radius_m, 2 * c.radius_m, h],
                        "color": OBSTACLE_RGBA})
    for d in world.doors:
        if world.is_enabled(d) and d.name in closed_doors:
            (x0, y0), (x1, y1) = d.from_, d.to
            out.append({"id": f"door/{d.name}", "kind": "cube", "x": 0.5 * (x0 + x1),
                        "y": 0.5 * (y0 + y1), "yaw": math.atan2(y1 - y0, x1 - x0),
                        "size": [math.hypot(x1 - x0, y1 - y0), d.thickness_m, h], "color": DOOR_RGBA})
    for i, (x, y) in enumerate(checkpoints):
        out.append({"id": f"checkpoint/{i}", "kind": "sphere", "x": x, "y": y, "z": 0.005,
                    "size": [0.01, 0.01, 0.01], "color": CHECKPOINT_RGBA})
    return out


# Sensors facing one way are drawn this far apart in /sensors/ir: the Khepera's rear pair
# sit at ±158° on the body and face 180°, so a hit 2-3 cm behind one is seen from the
# robot's centre at about 180° ∓ 10°.
SHARED_BEARING_FAN_DEG = 20.0


def scan_angles(directions_deg, positions_deg) -> list[float]:
    """The bearings [rad] at which ``/sensors/ir`` draws each IR sensor: its direction, except
    that sensors sharing a direction (the Khepera's two rear sensors both face 180°) are
    fanned ``SHARED_BEARING_FAN_DEG`` apart around it, each to the side of the body it sits
    on, so that every sensor keeps a bin of its own. (A ``foxglove.LaserScan`` has one ray
    per angle; two sensors on one bearing would share a bin and one reading would be lost.
    The fan also lets the scan's grid be coarse: 57 bins for the Khepera, not 721.)"""
    out = [float(d) for d in directions_deg]
    groups: dict[float, list[int]] = {}
    for i, d in enumerate(out):
        groups.setdefault(round(d % 360.0, 6), []).append(i)
    for members in groups.values():
        if len(members) > 1:  # order by where on the body each sits, relative to the bearing
            members.sort(key=lambda i: math.remainder(positions_deg[i] - out[i], 360.0))
            base = out[members[0]]
            for k, i in enumerate(members):
                out[i] = base + SHARED_BEARING_FAN_DEG * (k - 0.5 * (len(members) - 1))
    return [math.radians(a) for a in out]


class RunLogger:
    """Logs an Architecture run to a Recorder. ``every`` decimates target-reaching logs;
    ``full`` also logs the avoidance ticks (pose, IR) and the moving obstacles, every
    ``avoidance_every``-th one (contacts are logged at every tick whatever it is);
    ``pose_topic`` False leaves out ``/robot/pose`` (the pose is in ``/tf`` as well)."""

    def __init__(self, recorder: Recorder, sim, *, every: int = 1, full: bool = True,
                 avoidance_every: int = 1, pose_topic: bool = True):
        self.rec = recorder
        self.sim = sim
        self.every = max(1, every)
        self.full = full
        self.avoidance_every = max(1, int(avoidance_every))
        self.pose_topic = bool(pose_topic)
        self._n_av = 0
        self._contacts = 0
        self._n_tr = 0
        self._scene_ids: set[str] = set()
        self._layout: tuple | None = None  # (the EKM, its step holder or None, output name)
        self.angles = scan_angles(sim.robot.ir.directions_deg, sim.robot.ir.positions_deg)
        self.rec.open()

    def close(self, success: bool = True) -> None:
        """Finish the log; a run that failed (``success`` False) leaves it as ``.partial``,
        as a killed run does, so it never passes for a complete one."""
        self._contacts_since()  # those after the last target-reaching tick of a training log
        self.rec.close(success=success)

    def log_event(self, t, level, kind, message) -> None:
        self.rec.log(t, level, message, name=kind)

    def log_world(self, t, arch) -> None:
        cps = [(c.x, c.y) for c in getattr(arch.mission, "pending", [])]
        ents = world_entities(self.sim.world, arch.closed_doors, cps)
        ids = {e["id"] for e in ents}
        self.rec.scene(t, ents, deletions=sorted(self._scene_ids - ids))
        self._scene_ids = ids

    takes_pose = True  # log_avoidance takes the tick's pose (Architecture's free stretches)

    def _pose(self, t, pose=None) -> None:
        self.rec.frame_transform_and_pose(t, *(self.sim.pose if pose is None else pose),
                                          pose=self.pose_topic)

    @property
    def logs_avoidance(self) -> bool:
        """Whether Architecture needs to call log_avoidance (not for a training log: contacts
        are then logged, with their own times, at the target-reaching ticks)."""
        return self.full

    def _contacts_since(self) -> None:
        sim = self.sim
        if sim.contacts > self._contacts:
            for tc, name in sim.contact_events[self._contacts:]:
                self.rec.log(tc, "WARNING", f"contact with {name}", name="contact")
            self._contacts = sim.contacts

    def log_avoidance(self, t, arch, readings, pose=None) -> None:
        """An avoidance tick at t [s]: its IR readings and the robot's pose (x, y, theta),
        by default the simulator's now. ``pose`` is given when the tick was one of a
        stretch the simulator ran in one call (``Simulation.advance_free``)."""
        sim = self.sim
        self._contacts_since()
        if not self.full:
            return
        self._n_av += 1
        if (self._n_av - 1) % self.avoidance_every:
            return
        self._pose(t, pose)
        ir = sim.robot.ir
        ranges = [ir.distance_m(r) if r > ir.background_max else math.inf for r in readings]
        self.rec.laser_scan(t, ranges, self.angles, readings)
        if sim.arena.movers:
            ents = []
            for m in sim.arena.movers:
                mx, my, myaw, _, _ = sim.arena.mover_pose(m, t)
                d = 2 * m.spec.body_radius_m
                ents.append({"id": f"mover/{m.spec.name}", "kind": "cylinder", "x": mx, "y": my,
                             "yaw": myaw, "size": [d, d, 0.03], "color": MOVER_RGBA})
            self.rec.scene(t, ents)

    def target_ended(self, t, r) -> None:
        """A target of a TargetSequence ended (training and the test): a /log event. The
        Architecture calls it through the mission's ``on_end``."""
        if not self.full and self.sim.contacts > self._contacts:
            self._contacts_since()  # earlier contacts first: the file stays in time order
        self.rec.log(t, "INFO", f"target {r.index} ended ({r.reason}): error "
                     f"{r.final_error_m * 1000:.1f} mm after {len(r.dist_min_m)} steps",
                     name="target_ended")

    def log_target_reaching(self, t, arch, target, applied) -> None:
        n = self._n_tr
        if n == 0:
            self.log_world(t, arch)
        self._n_tr = n + 1
        sim = self.sim
        if self.full:
            if n % self.every == 0:
                self._controller(t, arch, arch.ekm, arch.winner)
            return
        if sim.contacts > self._contacts:
            self._contacts_since()
        if n % self.every:
            return
        # a lean training log: /tf, no /robot/pose duplicate (docs/foxglove.md)
        ekm, layout = arch.ekm, self._layout
        if layout is None or layout[0] is not ekm:
            layout = self._layout = self._lean_layout(ekm)
        if layout[1] is None:  # a module whose neurons are not the EKM's shapes: the checked path
            self._controller(t, arch, ekm, arch.winner)
            return
        if layout[2]:
            w, out = ekm.w, getattr(ekm, layout[2])
        else:  # a module without neurons: a stand-in, never read
            w = out = _NO_NEURONS
        layout[1](t, sim.pose, arch.winner, arch.u_p, arch.c_p, arch.c_o, arch.c,
                  sim.wheel_speeds, w, out)

    def _lean_layout(self, ekm) -> tuple:
        """(ekm, the recorder's step holder of its layout or None, the name of its output
        array: "M", "c", "w" or "" for none)."""
        kind = _neuron_layout(ekm)
        if kind is None:
            return ekm, None, ""
        out = "M" if kind & KIND_M else "c" if kind & KIND_C else "w" if kind else ""
        return ekm, self.rec.step_holder(kind), out

    def _controller(self, t, arch, ekm, k) -> None:
        """A /controller message through the checked path (with its /tf in a lean log)."""
        if k >= 0 and hasattr(ekm, "w"):  # a neuron to show (a module of one's own may have none)
            w_k = ekm.w[k].tolist()
            out_M = ekm.M[k].tolist() if getattr(ekm, "M", None) is not None else None
            out_c = ekm.c[k].tolist() if out_M is None and getattr(ekm, "c", None) is not None else None
        else:
            w_k, out_M, out_c = None, None, None
            k = k if k >= 0 else None
        values = (arch.u_p, k, as_python(arch.c_p), as_python(arch.c_o), as_python(arch.c),
                  self.sim.wheel_speeds, w_k, out_M, out_c)
        if self.full:  # the pose is logged at every avoidance tick
            self.rec.controller_values(t, *values)
        else:  # a module whose neurons are not the EKM's shapes: the checked path
            self.rec.tf_and_controller(t, *self.sim.pose, *values)


def _neuron_layout(ekm) -> int | None:
    """The /controller layout bits of ``ekm``'s winner (KIND_W, with KIND_M or KIND_C for
    its outputs) where its neurons have the EKM's shapes (``w`` (n, 2), ``M`` (n, 2, 2) or
    else ``c`` (n, 2)); 0 where it has no ``w``; None for other shapes, which take the
    checked path."""
    w = getattr(ekm, "w", None)
    if w is None:
        return 0
    if getattr(w, "shape", None) is None or w.shape[1:] != (2,):
        return None
    M, c = getattr(ekm, "M", None), getattr(ekm, "c", None)
    if M is not None:
        return KIND_W | KIND_M if getattr(M, "shape", (0,))[1:] == (2, 2) else None
    if c is not None:
        return KIND_W | KIND_C if getattr(c, "shape", (0,))[1:] == (2,) else None
    return KIND_W


_NO_NEURONS = np.zeros((0, 2))


_PROVENANCE: dict[str, str] = {}  # this process's code and versions (two git calls, once)


def _metadata(cfg, **extra) -> dict:
    if not _PROVENANCE:  # an evaluation job writes 11 logs: one look is enough
        _PROVENANCE.update(provenance())
    return {"config": cfg.as_dict(), **{k: v for k, v in extra.items()}, **_PROVENANCE}


def training_logger_factory(path, cfg, method, seed, live=None):
    """Factories of RunLoggers; ``live``: a hybridnav.recording.live.LiveServer to serve on."""
    every = cfg.training.log_every

    def make(sim):
        if every <= 0:
            return None
        return RunLogger(Recorder(path, _metadata(cfg, method=method, seed=seed, run="train"),
                                  live=live), sim, every=every, full=False)

    return make


def evaluation_logger_factory(path, cfg, header, snapshot, live=None, full: bool | None = None):
    """``full`` None: every avoidance tick only where the world has obstacles (see the
    module docstring); True / False: always / never."""
    def make(sim):
        meta = _metadata(cfg, run="evaluate", snapshot=str(snapshot),
                         method=header.get("method"), seed=header.get("meta", {}).get("seed"),
                         snapshot_step=header.get("step"))
        every_tick = sim.arena.has_obstacles if full is None else full  # movers included
        return RunLogger(Recorder(path, meta, live=live), sim, every=1, full=every_tick)

    return make


def read_poses(path):
    """The robot's poses in a run's log as a DataFrame (t_s, x, y [m]): ``/robot/pose``
    where the log has it (every avoidance tick), else ``/tf`` (a lean log's target-reaching
    ticks)."""
    from hybridnav.recording import read_topic, summarize

    if "/robot/pose" in summarize(path)["message_counts"]:
        df = read_topic(path, "/robot/pose")
        x, y = "pose.position.x", "pose.position.y"
    else:
        df = read_topic(path, "/tf")
        x, y = "translation.x", "translation.y"
    out = df[["t_s", "timestamp.sec", "timestamp.nsec", x, y]].rename(columns={x: "x", y: "y"})
    return out.reset_index(drop=True)


#: a variant's log keeps every this-many avoidance ticks of pose, IR and movers (0.256 s)
VARIANT_AVOIDANCE_EVERY = 2


def scenario_logger_factory(path, cfg, world, name, seed, live=None, *, variant: int | None = None):
    """The log of a scenario run: the full log of the nominal run, or with ``variant`` (its
    index) the lean log of one seeded variant (see the module docstring). Measured: a
    variant's is 35 kB for a 20 s run of the three-room world (48 kB at most over 60
    variants; 11 kB of any file are the message schemas), against 49 kB for the nominal
    run's full log; it adds about 7 % to a variant's CPU time (docs/foxglove.md)."""
    lean = variant is not None
    extra = {"variant": variant} if lean else {}

    def make(sim):
        meta = _metadata(cfg, run="scenario_variant" if lean else "scenario", scenario=name,
                         seed=seed, world=world.name, **extra)
        return RunLogger(Recorder(path, meta, live=live), sim, every=1, full=True,
                         avoidance_every=VARIANT_AVOIDANCE_EVERY if lean else 1, pose_topic=not lean)

    return make
