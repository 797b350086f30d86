"""The hybrid architecture (paper Fig. 1, §2.1, §2.5): modules at their own rates.

A deterministic discrete-event scheduler in simulated time, counted in physics steps:

- the motor model (the homeostatic level) at every physics step, inside the simulator;
- obstacle avoidance every ``avoidance_period_s`` (0.128 s): IR -> c_o (Eq. 9);
- target reaching every ``target_reaching_period_s`` (1.024 s): u_p -> c_p (Eq. 5), and
  when training, one EKM update from the move just made (Eqs. 6-8);
- the planner when the world model changes (after ``planner_delay_s``) and optionally
  every ``planner_period_s``; without a planner (decapitated) the robot heads for the goal.

Each module that emits a command updates the global motor state, which fuses
c = beta c_p + (1 - beta) c_o (Eq. 10) and sends c to the motors. When modules fire at the
same step the order is: world events, planner, avoidance, target reaching. A checkpoint
change reaches target reaching at its next tick, while the robot moves.

What target reaching pursues comes from a *mission*: a fixed target sequence (training
and the 50-target test) or the planner's checkpoints (scenarios).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from hybridnav.control.avoidance import Avoidance
from hybridnav.control.ekm import EKM
from hybridnav.control.fusion import MotorState
from hybridnav.core.config import rng
from hybridnav.core.errors import PlanningError
from hybridnav.core.kinematics import bearing_distance, quantize_command, wrap_angle


def _takes_seen(planner, key: str = "map_unknown_obstacles") -> None:
    """A planner for map_unknown_obstacles (or map_unknown_when_stuck, ``key``) takes
    (start_xy, closed_doors, seen); one that cannot is a one-line error now, not a TypeError
    at the first obstacle seen."""
    import inspect

    try:
        inspect.signature(planner).bind(None, None, None)
    except TypeError:
        raise ValueError(f"architecture.{key}: the planner must take a third argument, "
                         "the names of the unknown obstacles seen (start_xy, closed_doors, seen)") from None
    except ValueError:  # no signature to read (a builtin): assume it does
        pass


@dataclass(frozen=True)
class ArchitectureConfig:
    """Module rates and fusion (paper §2.1, §2.5)."""

    target_reaching_period_s: float = field(default=1.024, metadata=rng(gt=0))
    avoidance_period_s: float = field(default=0.128, metadata=rng(gt=0))
    planner_delay_s: float = field(default=0.256, metadata=rng(min=0))  # world change -> new plan
    planner_period_s: float = field(default=0.0, metadata=rng(min=0))  # 0: only on change
    beta: float = field(default=0.8, metadata=rng(min=0, max=1))  # Eq. 10
    use_planner: bool = True  # False: decapitated, straight for the goal
    # Beyond the paper (issue 28, benchmarks/studies/benchmark_validation/): an unknown static
    # obstacle (known_to_planner: false) that an IR ray has hit with a reading above the
    # avoidance threshold joins the planner's world model, which replans after
    # planner_delay_s, as for a door that closes. False (the paper's): the planner never
    # learns of it. Left out of the config's dict while false (fingerprints unchanged).
    map_unknown_obstacles: bool = field(default=False, metadata=rng(omit_default=True))
    # [m] with map_unknown_obstacles, each seen obstacle grown by this in the planner's model
    # (a gap narrower than the robot plus twice this is closed to it; less where the robot
    # stands nearer); 0: its outline. Without map_unknown_obstacles (or map_unknown_when_stuck)
    # it does nothing.
    map_unknown_margin_m: float = field(default=0.0, metadata=rng(min=0, omit_default=True))
    # Beyond the paper (issue 28, benchmarks/studies/benchmark_validation/ question 5): a
    # doorway in a horizontal wall is a cell of the planner's decomposition, as a doorway in a
    # vertical wall is, so it gets the same checkpoints (its centre, or two on its centre
    # line; hybridnav/planning/cells.py doorway_bands). False (as the planner was): the
    # vertical slabs run through such a gap, and it gets none. The three-room world has no
    # horizontal doorway, so its plans are the same either way. Left out of the config's dict
    # while false (fingerprints unchanged).
    horizontal_doorways: bool = field(default=False, metadata=rng(omit_default=True))
    # With horizontal_doorways (question 6 of the same study): such a doorway's checkpoints are
    # dropped where the straight line past them keeps the clearance from every known obstacle,
    # as a crossing's are (the planner's prune); they stay where it would graze a jamb. False:
    # they are always kept, as a vertical wall's doorway's are. Left out of the dict while false.
    horizontal_doorways_prunable: bool = field(default=False, metadata=rng(omit_default=True))
    # Beyond the paper (issue 28, benchmarks/studies/benchmark_validation/ question 7): the
    # unknown static obstacles an IR ray has hit (as for map_unknown_obstacles) are kept, and
    # told to the planner only when the robot is stuck: when the mission would give up an
    # intermediate checkpoint because avoidance holds the robot (stalled) or it gets no
    # nearer (no_progress), and one of them is not in the planner's model yet, they join it
    # (grown by map_unknown_margin_m) and the planner replans from the robot's position after
    # planner_delay_s, as for a door that closes; the checkpoint is replaced, not given up.
    # With nothing new to tell, a failed replan or the same checkpoints, it is given up as
    # before. False (the paper's): the planner never learns of them. Left out of the config's
    # dict while false (fingerprints unchanged).
    map_unknown_when_stuck: bool = field(default=False, metadata=rng(omit_default=True))
    # Beyond the paper (issue 27, benchmarks/studies/ekm_plus/ phase 6): the avoidance
    # module's command c_o times this before fusion (Eq. 10: beta c_p + (1 - beta) gain c_o),
    # the same gain at every tick and reading (Z scaled; not a switch on the situation).
    # 1 (the paper's): c_o as Eq. 9 gives it. Left out of the config's dict while 1.
    avoidance_gain: float = field(default=1.0, metadata=rng(gt=0, omit_default=True))
    # Beyond the paper (issue 27, benchmarks/studies/ekm_plus/ phase 9): the columns of Z of
    # the sensors that face backward (the Khepera's two at 180 deg) times this, before Eq. 9:
    # c_o = Z_front u_front + gain Z_rear u_rear. One fixed matrix at every tick, not a
    # switch on the direction of travel; c_o stays 0 in free space. It scales the robot
    # file's Braitenberg module; a module passed in its place (DWA, a policy) is untouched.
    # 1 (the paper's): the robot file's Z. Left out of the config's dict while 1.
    avoidance_rear_gain: float = field(default=1.0, metadata=rng(gt=0, omit_default=True))
    # Beyond the paper (issue 27, benchmarks/studies/ekm_plus/ phase 7) [speed units]: in
    # operation (target tests, scenarios, benchmark runs; not while training, so a map
    # trains on the same moves), a fused command whose backward speed, -(c_l + c_r) / 2, is
    # above this is scaled uniformly down to it before it is sent: the wheel ratio, and so
    # the arc, is kept, and nothing else is touched. The same limit at every tick (not a
    # switch on the situation): the Khepera's two rear sensors leave its rear quarters
    # unseen. 0 (the paper's): no limit. Left out of the config's dict while 0.
    reverse_speed_cap_units: float = field(default=0.0, metadata=rng(min=0, omit_default=True))
    checkpoint_reach_m: float = field(default=0.005, metadata=rng(gt=0))  # §3.2: within 5 mm


def run_parameters(architecture: ArchitectureConfig, robot=None) -> dict[str, float]:
    """The run's values that a target-reaching module may take by parameter name: ``beta``
    (Eq. 10's weight, ``architecture.beta``), ``period_s`` (the target-reaching period,
    ``architecture.target_reaching_period_s``) and, given the robot file, ``unit_m_s`` (one
    speed unit in m/s, ``robot.speed_unit_m_s``). ``Proportional(**run_parameters(...))``
    builds the baseline as the run fuses, times and scales; ``--controller`` hands them to a
    controller of one's own (hybridnav.commands.common.load_controller)."""
    params = {"beta": float(architecture.beta),
              "period_s": float(architecture.target_reaching_period_s)}
    if robot is not None:
        params["unit_m_s"] = float(robot.speed_unit_m_s)
    return params


def period_steps(period_s: float, dt: float) -> int:
    n = round(period_s / dt)
    if n < 1 or abs(n * dt - period_s) > 1e-9 * max(1.0, period_s):
        raise ValueError(f"period {period_s} s is not a whole number of {dt} s physics steps")
    return n


class Mission(Protocol):
    """What target reaching pursues; consulted at every target-reaching tick."""

    done: bool

    def target(self, arch: Architecture) -> tuple[float, float] | None: ...

    def after_command(self, arch: Architecture, applied: tuple[int, int]) -> None: ...


class TargetReaching(Protocol):
    """What the architecture needs of a target-reaching module (EKM is one; see
    docs/extending.md for another).

    ``control(alpha, d)`` gets the target's bearing [rad, (-pi, pi]] and distance [m]
    from the robot and returns ``(c_p, winner)``: the (left, right) command in speed units
    as a length-2 array (the motors receive beta c_p, fused with avoidance, rounded) and
    the index of the neuron that produced it, or -1. A module that is trained online
    (``Architecture(train=True)``) also needs ``train(v_alpha, v_d, c_p)``, called after
    every move with the displacement it produced, and ``skip()``, called for a move left
    out (``training.attributable_within_units``). ``method`` and ``step`` name it in
    summaries and logs when present; a winner >= 0 is logged with ``w[winner]`` and
    ``M[winner]`` (indirect) or ``c[winner]``, so return -1 if there are none.
    """

    def control(self, alpha: float, d: float) -> tuple[np.ndarray, int]: ...


# ---------------------------------------------------------------------- target sequences


@dataclass
class TargetRecord:
    """One target of a sequence: its trace and outcome (distances in m)."""

    index: int
    x: float
    y: float
    l_m: float  # straight-line distance from the previous target (or the start)
    dist_min_m: list[float] = field(default_factory=list)  # per step: closest approach
    dist_end_m: list[float] = field(default_factory=list)  # per step: distance at its end
    stopped: bool = False
    final_error_m: float = math.nan
    reason: str = ""
    final_x_m: float = math.nan  # where the robot was when the target ended [m]
    final_y_m: float = math.nan


class TargetSequence:
    """Targets one after another (§3.1). A target ends when the commanded wheel speeds
    are both zero ("stopped") or after ``step_cap`` steps ("step_cap").

    With ``settle`` (the test) the robot then stands one more step with c = 0 before the
    next target, and the final error is its distance once it has come to rest. Without
    (training), the next target follows at once.

    ``keep_records=False`` (a training trial) counts the ended targets (``n_ended``) but
    keeps no records: memory stays flat however long the trial (~100 B a step otherwise).

    ``reach_m`` > 0 (training only, ``training.checkpoint_reach_m``): a target also ends
    ("reached") once the robot has come within this distance of it, as a checkpoint of
    §3.2 is reached within 5 mm, and the next one follows at once.
    """

    def __init__(self, targets, step_cap: int, settle: bool, start_xy: tuple[float, float],
                 keep_records: bool = True, reach_m: float = 0.0):
        self._targets = iter(targets)
        self.reach_m = reach_m
        self.step_cap = step_cap
        self.settle = settle
        self.keep_records = keep_records
        self.n_ended = 0
        self.records: list[TargetRecord] = []
        self.current: TargetRecord | None = None
        self._prev_xy = start_xy
        self._ending = False
        self.done = False
        self.on_end = None  # callback(record) for logging
        self._next()

    def _next(self) -> None:
        try:
            tx, ty = next(self._targets)
        except StopIteration:
            self.current, self.done = None, True
            return
        l = math.dist(self._prev_xy, (tx, ty))
        self.current = TargetRecord(self.n_ended, float(tx), float(ty), l)
        self._prev_xy = (tx, ty)
        self._ending = False

    def _finish(self, stopped: bool, error: float, reason: str, xy=(math.nan, math.nan)) -> None:
        rec = self.current
        rec.stopped, rec.final_error_m, rec.reason = stopped, error, reason
        rec.final_x_m, rec.final_y_m = float(xy[0]), float(xy[1])
        self.n_ended += 1
        if self.keep_records:
            self.records.append(rec)
        if self.on_end is not None:
            self.on_end(rec)
        self._next()

    def target(self, arch: Architecture):
        rec = self.current
        if rec is None:
            return None
        d_now = math.hypot(arch.sim.x - rec.x, arch.sim.y - rec.y)
        if arch.tr_ticks > 0 and arch.watch_started:
            if self._ending and self.settle:
                self._finish(True, d_now, "stopped", (arch.sim.x, arch.sim.y))  # at rest after a step with c = 0
                return self._xy()
            rec.dist_min_m.append(arch.sim.watch_min)
            rec.dist_end_m.append(d_now)
            if self.reach_m > 0 and arch.sim.watch_min <= self.reach_m:
                self._finish(True, d_now, "reached")
                return self._xy()
            if len(rec.dist_min_m) >= self.step_cap:
                self._finish(False, d_now, "step_cap", (arch.sim.x, arch.sim.y))
                return self._xy()
        return (rec.x, rec.y)

    def _xy(self):
        rec = self.current
        return None if rec is None else (rec.x, rec.y)

    def after_command(self, arch: Architecture, applied: tuple[int, int]) -> None:
        rec = self.current
        if rec is None or applied != (0, 0):
            return
        if self.settle:
            self._ending = True
        else:
            self._finish(True, math.hypot(arch.sim.x - rec.x, arch.sim.y - rec.y), "stopped",
                         (arch.sim.x, arch.sim.y))


# ---------------------------------------------------------------------- checkpoints


@dataclass
class CheckpointRecord:
    x: float
    y: float
    is_goal: bool
    reached: bool = False
    closest_m: float = math.inf
    replaced: bool = False
    handed_at_s: float = 0.0
    ended_at_s: float | None = None
    ended_by: str = ""  # reached, or given up: stopped, stalled (avoidance), no_progress


class CheckpointMission:
    """The planner's checkpoints, then the goal (§3.2). A checkpoint is reached within
    ``reach_m``; the robot must stop at the goal.

    When the fused command rounds to zero at a target-reaching tick short of the
    current checkpoint, the robot has stopped. Whose doing it is decides what follows:

    - target reaching commanded the stop (beta c_p itself rounds to zero): the module
      will not move the robot toward this checkpoint, so an intermediate checkpoint is
      given up at once (recorded as not reached) and the goal ends the mission;
    - avoidance holds the robot (beta c_p would move it; c_o cancels it, e.g. a moving
      obstacle in the way): a stall, which may pass. Only ``stall_ticks`` stalled ticks
      in a row give the checkpoint up (or end the mission at the goal), so that an
      obstacle that moves away does not cost a checkpoint the robot would have reached.

    A robot that never stops but gets no nearer an intermediate checkpoint (its closest
    approach better by less than ``progress_m`` over ``progress_ticks`` target-reaching
    ticks: circling it, the stopping problem of docs/findings.md) gives it up too, and
    moves on; at the goal it circles until the time limit (a failure either way).
    """

    def __init__(self, checkpoints, reach_m: float, stall_ticks: int = 3,
                 progress_ticks: int = 10, progress_m: float = 0.001):
        self.reach_m = reach_m
        self.stall_ticks = int(stall_ticks)
        self.progress_ticks = int(progress_ticks)
        self.progress_m = float(progress_m)
        self._best = math.inf  # the current checkpoint's closest approach at the last progress
        self._idle = 0  # target-reaching ticks since then
        self.history: list[CheckpointRecord] = []
        self.pending: list[CheckpointRecord] = []
        self.done = False
        self.stopped_at_goal = False
        self.stalled = 0  # target-reaching ticks in a row that avoidance held the robot
        self.on_reached = None  # callback(index_in_executed_order, record): reached or given up
        # callback(why) -> bool, asked before an intermediate checkpoint is given up because
        # avoidance holds the robot ("stalled") or it gets no nearer ("no_progress"): True
        # (the planner will replan; architecture.map_unknown_when_stuck) keeps it pursued
        self.on_stuck = None
        self.set_checkpoints(checkpoints, 0.0)

    @property
    def current(self) -> CheckpointRecord | None:
        return self.pending[0] if self.pending else None

    def set_checkpoints(self, checkpoints, t: float) -> None:
        for c in self.pending:
            c.replaced = True
            c.ended_at_s = t
        self.pending = [
            CheckpointRecord(float(x), float(y), i == len(checkpoints) - 1, handed_at_s=t)
            for i, (x, y) in enumerate(checkpoints)
        ]
        self.history.extend(self.pending)
        self.stalled = 0
        self._best, self._idle = math.inf, 0

    def executed(self) -> list[CheckpointRecord]:
        return [c for c in self.history if not c.replaced]

    def observe(self, arch: Architecture) -> None:
        cur, sim = self.current, arch.sim
        if cur is not None and arch.watch_started:
            # the watch measures the checkpoint handed out at the last tick (or replan); if
            # the checkpoints changed since by another path, only the distance now counts
            d = (sim.watch_min if sim.watch == (cur.x, cur.y)
                 else math.hypot(sim.x - cur.x, sim.y - cur.y))
            cur.closest_m = min(cur.closest_m, d)
            if cur.closest_m <= self.reach_m:
                cur.reached = True

    def target(self, arch: Architecture):
        self.observe(arch)
        cur = self.current
        if cur is not None and not cur.reached and not cur.is_goal and arch.watch_started:
            if cur.closest_m < self._best - self.progress_m:
                self._best, self._idle = cur.closest_m, 0
            else:
                self._idle += 1
                if self._idle >= self.progress_ticks:  # no nearer for a while: give it up
                    if self._stuck("no_progress"):
                        self._best, self._idle = cur.closest_m, 0
                    else:
                        self._end_current(arch, "no_progress")
                        cur = self.current
        while cur is not None and cur.reached and not cur.is_goal:
            self._end_current(arch, "reached")
            cur = self.current
        return None if cur is None else (cur.x, cur.y)

    def _end_current(self, arch: Architecture, by: str) -> None:
        """The robot moves on from the current checkpoint (reached, or given up ``by``)."""
        cur = self.pending.pop(0)
        cur.ended_at_s, cur.ended_by = arch.sim.t, by
        self.stalled = 0
        self._best, self._idle = math.inf, 0
        if self.on_reached is not None:
            self.on_reached(len([c for c in self.executed() if c.ended_at_s is not None]) - 1, cur)

    def after_command(self, arch: Architecture, applied: tuple[int, int]) -> None:
        cur = self.current
        if cur is None or applied != (0, 0):
            self.stalled = 0
            return
        lim = arch.sim.robot.speed_limit_units
        b = arch.config.beta
        held = bool(quantize_command(b * arch.c_p[0], lim) or quantize_command(b * arch.c_p[1], lim))
        if held:
            self.stalled += 1  # avoidance holds the robot: wait, it may pass
            if self.stalled < self.stall_ticks:
                return
        by = "stalled" if self.stalled else "stopped"
        self.stalled = 0
        if cur.is_goal:
            self.stopped_at_goal = True
            cur.ended_at_s, cur.ended_by = arch.sim.t, by
            self.done = True
        elif arch.tr_ticks > 1:  # stuck short of an intermediate checkpoint: give it up
            # the hook only where avoidance holds the robot at this very tick (a stop that
            # target reaching commands after a stalled tick is labelled as before, not asked)
            if held and self._stuck(by):
                return
            self._end_current(arch, by)

    def _stuck(self, why: str) -> bool:
        """Whether the hook keeps the current checkpoint pursued (a replan is coming)."""
        return self.on_stuck is not None and bool(self.on_stuck(why))


# ---------------------------------------------------------------------- the architecture


def attributable(start_units, applied, within_units: float) -> bool:
    """Whether a training move is the command's doing: each wheel started within
    ``within_units`` speed units of the command it was sent (always, for 0).

    With the acceleration limit, a move that starts far from its command (coasting down
    from speed under a small command, or reversing) has a displacement set mostly by the
    previous speed, which the EKM cannot see (docs/findings.md item 1)."""
    if within_units <= 0:
        return True
    return (abs(applied[0] - start_units[0]) <= within_units
            and abs(applied[1] - start_units[1]) <= within_units)


@dataclass
class Clock:
    """The physics step at which each module ticks next (``planner``: None without a
    periodic planner). Kept between ``run`` calls, so that a second call resumes the
    schedule instead of ticking target reaching again at the step the first returned on."""

    target_reaching: int
    avoidance: int
    planner: int | None


class Architecture:
    """Fig. 1: the planner and the reactive modules on a Simulation, each at its own rate.

    ====================  ===============================================  =========================
    module (Fig. 1)       when it ticks (``config``, simulated time)        its tick
    ====================  ===============================================  =========================
    the world             doors open or close at given times               :meth:`world_tick`
    planning              a world change + ``planner_delay_s``, and every  :meth:`planner_tick`
                          ``planner_period_s`` (0: never periodically)
    obstacle avoidance    every ``avoidance_period_s`` (0.128 s)            :meth:`avoidance_tick`
    target reaching       every ``target_reaching_period_s`` (1.024 s)      :meth:`target_reaching_tick`
    command fusion        whenever a reactive module emits (Eq. 10)        :meth:`send`
    homeostatic control   every physics step (the motor model)             ``Simulation.step``
    ====================  ===============================================  =========================

    Modules due at the same physics step tick in the table's order (:meth:`run`). Runs until
    the mission is done or a limit is hit.

    Args:
        sim: the simulator (hybridnav.sim.Simulation).
        ekm: the target-reaching module: an EKM, or anything with its ``control``
            (see TargetReaching).
        config: module rates, beta, planner switches.
        mission: TargetSequence or CheckpointMission.
        rng: generator for exploration noise (training only).
        train: apply Eqs. 6-8 after every target-reaching step.
        exploration_units: std of Gaussian noise added to c_p while training.
        attributable_within_units: 0 trains on every move; > 0 only on moves whose
            wheels started within this many speed units of their command (see
            ``attributable``); the others are counted in ``moves_skipped``.
        planner: callable(start_xy, closed_doors) -> checkpoints, or None (decapitated);
            with ``config.map_unknown_obstacles`` it must also take a third argument, the
            names of the unknown obstacles seen so far (as ``scenarios.make_planner``'s does).
        logger: optional run logger (hybridnav.experiments.logging.RunLogger or one with
            its methods); log_avoidance is skipped if its ``logs_avoidance`` is False, and
            its ``target_ended(t, record)``, if it has one, hears of every TargetSequence
            target that ends.
        avoidance: the obstacle-avoidance module, a callable from the 8 IR readings to the
            (left, right) command c_o in speed units (length-2 array); default the
            robot's Braitenberg matrix, ``Avoidance.from_robot(sim.robot,
            rear_gain=config.avoidance_rear_gain)`` (Eq. 9). A module passed here is used
            as it is (``avoidance_rear_gain`` does not touch it).
    """

    def __init__(
        self,
        sim,
        ekm: EKM | TargetReaching,
        config: ArchitectureConfig,
        mission,
        *,
        rng: np.random.Generator,
        train: bool = False,
        exploration_units: float = 0.0,
        train_target: str = "c_p",
        v_definition: str = "displacement",
        attributable_within_units: float = 0.0,
        planner=None,
        logger=None,
        door_events: list[tuple[float, str, bool]] | None = None,
        door_triggers: dict[int, list[tuple[str, bool]]] | None = None,
        avoidance=None,
    ):
        self.sim = sim
        self.config = config
        self.mission = mission
        self.logger = logger
        dt = sim.dt
        # the modules of Fig. 1 and their periods [physics steps]
        self.planner = planner
        self.plan_period = (
            period_steps(config.planner_period_s, dt) if config.planner_period_s > 0 else 0
        )
        self.plan_delay = round(config.planner_delay_s / dt)
        self.avoid = (avoidance if avoidance is not None
                      else Avoidance.from_robot(sim.robot, rear_gain=config.avoidance_rear_gain))
        self._avoidance_gain = float(config.avoidance_gain)
        self._reverse_cap = float(config.reverse_speed_cap_units) if not train else 0.0
        self.av_period = period_steps(config.avoidance_period_s, dt)
        self.ekm = ekm
        self.tr_period = period_steps(config.target_reaching_period_s, dt)
        self.motor = MotorState(config.beta)  # the global motor state (Eq. 10)
        self._clock: Clock | None = None
        # online training (Eqs. 6-8) and its switches
        self.rng = rng
        self.train = train
        self.exploration_units = exploration_units
        self.train_target = train_target
        self.v_definition = v_definition
        self.attributable_within_units = attributable_within_units
        self.moves_skipped = 0  # training moves left out by attributable_within_units
        self._prev_start_units = (0.0, 0.0)  # wheel speeds when the last move began [units]
        self._prev_applied = (0, 0)
        self._prev_pose = None
        self._prev_c_p = None
        # what the modules last emitted (read by the loggers)
        self.c_p = np.zeros(2)
        self.c_o = np.zeros(2)
        self.c = np.zeros(2)
        self.winner = -1
        self.u_p = (0.0, 0.0)
        # the world and the planner's model of it
        self.closed_doors: set[str] = {n for n, d in sim.arena.doors.items() if not d.open}
        self._door_events = sorted(
            (round(t / dt), name, open_) for t, name, open_ in (door_events or [])
        )
        self._door_triggers = door_triggers or {}
        self._pending_plan: int | None = None
        # the unknown obstacles the robot has seen, told to the planner (map_unknown_obstacles)
        self.seen_obstacles: set[str] = set()
        # seen but not told yet (map_unknown_when_stuck: told when the robot is stuck)
        self._seen_untold: set[str] = set()
        self._tell_when_stuck = (config.map_unknown_when_stuck and not config.map_unknown_obstacles
                                 and self.planner is not None)
        if (config.map_unknown_obstacles or config.map_unknown_when_stuck) and self.planner is not None:
            _takes_seen(planner, "map_unknown_obstacles" if config.map_unknown_obstacles else "map_unknown_when_stuck")
            unknown = sim.arena.world.unknown_obstacle_names()
            sim.seen_watch = {body: name for name, body in sim.arena.obstacles if name in unknown}
            sim.seen_threshold = getattr(self.avoid, "threshold", sim.robot.ir.background_max)
        # counters and records
        self.tr_ticks = 0
        self.av_ticks = 0
        self.replans = 0
        self.events: list[dict] = []
        self.watch_started = False
        self.tick_log: list[float] = []  # target-reaching tick times (tests)
        self.av_tick_log: list[float] = []
        # a logger may say it has no use for the avoidance ticks (8 calls per step saved)
        self._log_avoidance = (logger.log_avoidance if logger is not None
                               and getattr(logger, "logs_avoidance", True) else None)
        # free stretches (_free_stretch): a world without obstacles, the avoidance module
        # provably silent on its background readings, no noise drawn by a resend, and a
        # logger (if it logs the ticks) that takes each tick's pose
        self._silent_in_free_space = (
            type(self.avoid).__call__ is Avoidance.__call__
            and self.avoid.n_sensors == len(sim.robot.ir.positions_deg)
            and self.avoid.silent_up_to(sim.robot.ir.background_max)
            and (self._log_avoidance is None or getattr(logger, "takes_pose", False))
            and getattr(sim, "can_advance_free", False) and not sim.command_draws_noise)
        self._hook_mission(mission, logger)

    def _hook_mission(self, mission, logger) -> None:
        """Hear of the mission's checkpoints (door triggers, events) and ended targets (logs)."""
        if isinstance(mission, CheckpointMission):
            mission.on_reached = self._on_checkpoint
            if self._tell_when_stuck:
                mission.on_stuck = self._on_stuck
            self.checkpoints_reached = 0
        target_ended = getattr(logger, "target_ended", None)
        if isinstance(mission, TargetSequence) and target_ended is not None:
            before = mission.on_end  # a caller's own hook still runs

            def on_end(rec, before=before):
                if before is not None:
                    before(rec)
                target_ended(self.sim.t, rec)

            mission.on_end = on_end

    # ------------------------------------------------------------------ the loop (Fig. 1)
    def run(self, max_steps: int | None = None, time_limit_s: float | None = None,
            stop_when_done: bool = True) -> str:
        """Run until the mission is done (and the robot stands still), or a limit.

        Returns the reason: "done", "max_steps" (target-reaching ticks) or "time_limit".
        """
        sim = self.sim
        start = sim.steps
        limit = None if time_limit_s is None else round(time_limit_s / sim.dt)
        if self.planner is not None and self.tr_ticks == 0:
            self.replan()
        if self._clock is None:
            self._clock = Clock(sim.steps, sim.steps,
                                sim.steps + self.plan_period if self.plan_period else None)
        clock = self._clock
        end = None if limit is None else start + limit  # the physics step of the time limit
        while True:
            now = sim.steps
            self.world_tick(now)  # the environment: doors due now
            self.planner_tick(now)  # deliberative: a replan due now
            if clock.avoidance <= now:  # reactive, every 0.128 s: Eq. 9
                self.avoidance_tick()
                clock.avoidance += self.av_period
            if clock.target_reaching <= now:  # reactive, every 1.024 s: Eqs. 2-5 (6-8)
                self.target_reaching_tick()
                clock.target_reaching += self.tr_period
            if stop_when_done and self.mission.done and sim.stopped:
                return "done"
            if (max_steps is not None and self.tr_ticks >= max_steps
                    and clock.target_reaching - self.tr_period == now):
                return "max_steps"
            if limit is not None and now - start >= limit:
                return "time_limit"
            # homeostatic control: the motor model, every physics step until the next tick
            if not self._free_stretch(clock, now, end, stop_when_done):
                sim.step(max(1, self._next_tick(clock, end) - now))

    def _next_tick(self, clock: Clock, end: int | None) -> int:
        """The physics step at which anything happens next (a module, a door, the limit)."""
        nxt = min(clock.target_reaching, clock.avoidance)
        for s in (self._next_world_event(clock), end):
            if s is not None:
                nxt = min(nxt, s)
        return nxt

    def _next_world_event(self, clock: Clock) -> int | None:
        """The physics step of the next door event or replan, or None."""
        nxt = None
        for s in (self._door_events[0][0] if self._door_events else None, self._pending_plan,
                  clock.planner):
            if s is not None and (nxt is None or s < nxt):
                nxt = s
        return nxt

    def _free_stretch(self, clock: Clock, now: int, end: int | None, stop_when_done: bool) -> bool:
        """Run the avoidance ticks up to the next other event in one simulator call, where
        each would only read the background and emit c_o = 0 again (a world without
        obstacles, the Braitenberg module silent on background readings, c_o now 0, no
        noise drawn by a resend), with the steps between them. A tick due with target
        reaching or at the run's end is run too, as it comes first then; one due with a
        door or a replan is not. The same draws, states and logs as ticking one by one
        (``Simulation.advance_free``); False (and nothing done) where it does not apply."""
        sim, per = self.sim, self.av_period
        if not (self._silent_in_free_space and clock.avoidance == now + per
                and not (self.c_o[0] or self.c_o[1]) and not (stop_when_done and self.mission.done)):
            return False
        world = self._next_world_event(clock)
        other = clock.target_reaching if end is None else min(clock.target_reaching, end)
        if world is not None and world <= other:
            other, last = world, world - 1  # the world ticks first: stop before it
        else:
            last = other
        k = (last - now) // per  # the avoidance ticks at now + per, now + 2 per, ... <= last
        if k < 1:
            return False
        readings, poses = sim.advance_free(k, per, other - (now + k * per))
        n_log = min(k, max(0, 4096 - self.av_ticks))  # the ticks' bookkeeping (avoidance_tick)
        self.av_ticks += k
        self.av_tick_log += [(now + (i + 1) * per) * sim.dt for i in range(n_log)]  # sim.t then
        if self._log_avoidance is not None:
            for i, (r, pose) in enumerate(zip(readings.tolist(), poses.tolist(), strict=True)):
                self._log_avoidance((now + (i + 1) * per) * sim.dt, self, r, tuple(pose))
        clock.avoidance += k * per
        return True

    # ------------------------------------------------------------------ the world
    def world_tick(self, now: int) -> None:
        """Doors that open or close at this physics step (``door_events``)."""
        while self._door_events and self._door_events[0][0] <= now:
            _, name, open_ = self._door_events.pop(0)
            self._set_door(name, open_)

    def _set_door(self, name: str, open_: bool) -> None:
        self.sim.set_door(name, open_)
        (self.closed_doors.discard if open_ else self.closed_doors.add)(name)
        self.event("door", f"door {name} {'opens' if open_ else 'closes'}", door=name, open=open_)
        if self.logger is not None:
            self.logger.log_world(self.sim.t, self)
        if self.planner is not None:  # the world model tells the planner
            self._pending_plan = self.sim.steps + self.plan_delay

    # ------------------------------------------------------------------ planning (§2.1)
    def planner_tick(self, now: int) -> None:
        """Replan if a world change's planning delay has run out, or the period is due."""
        if self._pending_plan is not None and self._pending_plan <= now:
            self._pending_plan = None
            self.replan()
        clock = self._clock
        if clock.planner is not None and clock.planner <= now:
            clock.planner += self.plan_period
            self.replan()

    def replan(self) -> None:
        """New checkpoints from the robot's position and the closed doors; they reach target
        reaching at its next tick, while the robot moves."""
        try:
            if self.seen_obstacles:  # map_unknown_obstacles: the planner takes a third argument
                cps = self.planner((self.sim.x, self.sim.y), frozenset(self.closed_doors),
                                   frozenset(self.seen_obstacles))
            else:
                cps = self.planner((self.sim.x, self.sim.y), frozenset(self.closed_doors))
        except PlanningError as e:
            self.event("replan_failed", str(e), level="WARNING")
            return
        if isinstance(self.mission, CheckpointMission):
            old = [(c.x, c.y) for c in self.mission.pending]
            if [tuple(map(float, c)) for c in cps] == old:
                return
            self.mission.set_checkpoints(cps, self.sim.t)
            if self.watch_started:  # the old target's closest approach must not carry over
                self._watch_current()
        self.replans += 1
        self.event("replan", "new checkpoints " + ", ".join(f"({x:.3f}, {y:.3f})" for x, y in cps),
                   checkpoints=[list(map(float, c)) for c in cps])

    def _on_checkpoint(self, i: int, rec: CheckpointRecord) -> None:
        """The robot moves on from checkpoint i (reached, or given up when it stopped short):
        door triggers "after checkpoint i" fire now, while it heads for the next one."""
        if rec.reached:
            self.event("checkpoint_reached", f"checkpoint {i} reached at ({rec.x:.3f}, {rec.y:.3f})",
                       index=i, x=rec.x, y=rec.y)
        else:
            self.event("checkpoint_given_up", f"checkpoint {i} at ({rec.x:.3f}, {rec.y:.3f}) given up: "
                       f"stopped {rec.closest_m * 1000:.1f} mm short", level="WARNING",
                       index=i, x=rec.x, y=rec.y)
        for name, open_ in self._door_triggers.get(i, []):
            self._set_door(name, open_)

    # ------------------------------------------------------------------ obstacle avoidance (§2.4)
    def avoidance_tick(self) -> None:
        """IR readings -> c_o = Z u_o (Eq. 9) -> the fused command, when c_o changed."""
        sim = self.sim
        readings = sim.read_ir()
        c_o = self.avoid(readings)
        if self._avoidance_gain != 1.0:  # EKM+ phase 6 (architecture.avoidance_gain)
            c_o = c_o * self._avoidance_gain
        # In free space c_o is 0 at most ticks. When it was 0 before as well, the fused
        # command is unchanged, and so is the motor command unless sending one draws noise
        # (motion_noise_per: command): skip the resend (a third of a trial's time).
        # (the two values' truth tested one by one, as any() would: 0.1 us against any()'s
        # 0.6 over a numpy pair and a numpy reduction's 3)
        if sim.command_draws_noise or c_o[0] or c_o[1] or self.c_o[0] or self.c_o[1]:
            self.c_o = c_o
            self.send(self.motor.update_o(c_o))
        self.av_ticks += 1
        self.av_tick_log.append(self.sim.t) if self.av_ticks <= 4096 else None
        if sim.seen_new:  # map_unknown_obstacles: the world model tells the planner
            self._saw_obstacles()
        if self._log_avoidance is not None:
            self._log_avoidance(self.sim.t, self, readings)

    def _saw_obstacles(self) -> None:
        """Unknown obstacles an IR ray has just seen join the planner's world model, which
        replans after the planning delay, as for a door that closes (map_unknown_obstacles)."""
        keep = self._tell_when_stuck  # kept until the robot is stuck (map_unknown_when_stuck)
        into, what = ((self._seen_untold, "kept for when the robot is stuck") if keep
                      else (self.seen_obstacles, "the planner is told"))
        for name in self.sim.seen_new:
            into.add(name)
            self.event("obstacle_seen", f"unknown obstacle {name} seen: {what}", obstacle=name)
        self.sim.seen_new.clear()
        if not keep:
            self._plan_after_delay()

    def _plan_after_delay(self) -> None:
        due = self.sim.steps + self.plan_delay
        if self._pending_plan is None or due < self._pending_plan:
            self._pending_plan = due

    def _on_stuck(self, why: str) -> bool:
        """The mission would give up its checkpoint (``why``: stalled, no_progress): the
        obstacles seen and not told yet join the planner's model, which replans after the
        planning delay (or at a replan already due sooner), and the checkpoint stays pursued
        until then (map_unknown_when_stuck). False (give it up) with nothing new to tell."""
        if not self._seen_untold:
            return False
        told = sorted(self._seen_untold)
        self.seen_obstacles |= self._seen_untold
        self._seen_untold.clear()
        self.event("planner_told", f"stuck ({why}): the planner is told of {', '.join(told)}",
                   obstacles=told, why=why)
        self._plan_after_delay()
        return True

    # ------------------------------------------------------------------ command fusion (§2.5)
    def send(self, c: np.ndarray) -> tuple[int, int]:
        """The global motor state's new fused command c (Eq. 10) to the motors; returns
        the integer command applied (with reverse_speed_cap_units, c's backward speed
        limited first)."""
        if self._reverse_cap:  # EKM+ phase 7 (architecture.reverse_speed_cap_units)
            back = -0.5 * (c[0] + c[1])
            if back > self._reverse_cap:
                c = c * (self._reverse_cap / back)
        self.c = c
        return self.sim.command(c[0], c[1])

    # ------------------------------------------------------------------ target reaching (§2.2-2.3)
    def target_reaching_tick(self) -> None:
        """When training, learn from the move just made (Eqs. 6-8); then the mission's
        target -> u_p -> c_p (Eqs. 2-5) -> the fused command (Eq. 10) -> the motors."""
        sim = self.sim
        pose = sim.pose
        if self.train and self._prev_pose is not None:
            self._learn_from_last_move(pose)
        if self.train and self.attributable_within_units > 0:  # the wheels as this move starts
            unit = sim.robot.speed_unit_m_s
            self._prev_start_units = (sim.v_wheels[0] / unit, sim.v_wheels[1] / unit)
        target, c_p, applied = self._pursue(pose)
        if self.train_target == "executed":
            c_p = np.array(applied, dtype=float) / self.config.beta
        self._prev_pose, self._prev_c_p = pose, c_p
        self._prev_applied = applied
        self._prev_target, self._prev_u = target, self.u_p
        self.tr_ticks += 1
        if len(self.tick_log) < 4096:
            self.tick_log.append(sim.t)
        if self.logger is not None:
            self.logger.log_target_reaching(sim.t, self, target, applied)
        self._watch_current()

    def _learn_from_last_move(self, pose) -> None:
        """Eqs. 6-8 on the move since the last tick: v, the displacement it produced, and
        c_p, the command that produced it (or skip it: ``attributable_within_units``)."""
        if not attributable(self._prev_start_units, self._prev_applied,
                            self.attributable_within_units):
            self.moves_skipped += 1
            self.ekm.skip()
            return
        if self.v_definition == "displacement":
            v_alpha, v_d = bearing_distance(*self._prev_pose, pose[0], pose[1])
        else:  # u_p - u'_p for the checkpoint pursued during the move
            a1, d1 = bearing_distance(*pose, *self._prev_target)
            v_alpha, v_d = wrap_angle(self._prev_u[0] - a1), self._prev_u[1] - d1
        self.ekm.train(v_alpha, v_d, self._prev_c_p)  # Eqs. 6-8

    def _pursue(self, pose):
        """u_p of the mission's target -> c_p (Eqs. 2-5) -> fused c (Eq. 10) -> the motors.

        Returns (target, c_p, applied). When a training target ends on this command (it
        rounded to zero), the next target's command is sent in the same tick instead."""
        target = self.mission.target(self)
        for _ in range(2):  # a second pass when a training target ends: pursue the next now
            if target is None:
                c_p, k = np.zeros(2), -1
                self.u_p = (0.0, 0.0)
            else:
                self.u_p = bearing_distance(*pose, *target)
                c_p, k = self.ekm.control(*self.u_p)
                if self.exploration_units > 0:
                    c_p = c_p + self.rng.normal(0.0, self.exploration_units, 2)
            self.c_p, self.winner = c_p, k
            applied = self.send(self.motor.update_p(c_p))
            if target is None:
                break
            before = self.mission.current
            self.mission.after_command(self, applied)
            cur = self.mission.current
            if cur is before or cur is None or not self.train:
                break
            target = (cur.x, cur.y)
        return target, c_p, applied

    def _watch_current(self) -> None:
        """Track the current target's closest approach from now on (at every physics step)."""
        sim, cur = self.sim, self.mission.current
        if cur is None:
            sim.watch, sim.watch_min, self.watch_started = None, math.inf, False
        else:
            sim.watch = (cur.x, cur.y)
            sim.watch_min = math.hypot(sim.x - cur.x, sim.y - cur.y)
            self.watch_started = True

    # ------------------------------------------------------------------ events
    def event(self, kind: str, message: str, level: str = "INFO", **data) -> None:
        ev = {"t_s": round(self.sim.t, 9), "kind": kind, "message": message, **data}
        self.events.append(ev)
        if self.logger is not None:
            self.logger.log_event(self.sim.t, level, kind, message)
