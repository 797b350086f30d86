"""Baseline controllers on the paper's protocols: pure numpy, no PyBullet.

Each plugs in where the EKM does (``hybridnav.architecture.TargetReaching``: the same
scheduler, fusion c = β c_p + (1 − β) c_o (Eq. 10), integer motor commands, robot,
planner, test and scenarios); ``hybridnav.experiments.baselines`` registers them by name.

- :class:`Proportional`: turn toward the target, drive at a speed proportional to its
  distance (the worked example of docs/extending.md, promoted into the package).
- :class:`KinematicOracle`: knows the robot's kinematics, motor response and limits
  exactly (:class:`~hybridnav.control.motion_model.MotionModel`) and commands, each
  target-reaching step, the integer wheel speeds whose predicted arc ends nearest the
  target, or two steps ahead with ``lookahead=2``. No training: the reference for what a
  Khepera can do at this control period, the physical limit of E and T.
- :class:`DynamicWindow`: the dynamic window approach (Fox, Burgard & Thrun 1997), the
  classical local planner, with the IR ranges as its obstacle map. It replaces both
  reactive modules (Braitenberg avoidance and the EKM).

Every one is deterministic: no random draws (the motion noise is the simulator's).
"""

from __future__ import annotations

import math

import numpy as np

from hybridnav.control.motion_model import MotionModel


class Proportional:
    """c_p = (v − w, v + w) in speed units: v covers ``speed_gain`` of the distance in one
    target-reaching step (``period_s``, slower when misaligned), w = ``turn_gain`` [units/rad]
    × the heading error turns toward the target (backward when it is behind), and the larger
    wheel command is capped at ``c_max`` [units] (the motors get β c_p: 12 → 9.6 units,
    0.077 m/s, slow enough to brake within the IR range). Inside ``stop_m`` [m] it commands
    0, which ends a target (the robot stops). Farther out, a command whose larger wheel
    would reach the motors below ``min_units`` (β c_p, ``beta`` the architecture's Eq. 10
    weight) is scaled up, direction kept, to exactly that: the proportional speed falls
    under the motors' half-unit dead zone 5.7 mm from the target, where the command would
    round to zero and end a checkpoint short of its 5 mm reach (issue 21: a checkpoint
    given up 6 mm short). Within half the distance that smallest command covers in a step
    (4.1 mm for 1 unit) it stops instead, as that move would end no nearer (scaled up
    there, it circles the goal); 0 turns both off. The defaults were picked on validation
    variants (docs/extending.md). ``unit_m_s`` [m/s] is one speed unit. ``beta`` has no
    default: it is the run's (``architecture.beta`` of the config), which the baseline
    registry and ``--controller`` hand it (hybridnav.commands.common.load_controller).
    ``reverse`` False (the default): a target behind (|alpha| > pi/2) is turned to on the
    spot and driven to forward, never backward (the Khepera's rear quarters are blind,
    benchmarks/studies/forward_only/); True drives to it backward, the controller shipped
    until the benchmark's validation suite chose never reversing by its rule
    (benchmarks/studies/benchmark_validation/; the baseline ``proportional_reverse``)."""

    method = "proportional"  # names the module in summaries and logs
    step = 0

    def __init__(self, speed_gain: float = 0.9, turn_gain: float = 6.0, stop_m: float = 0.003,
                 period_s: float = 1.024, unit_m_s: float = 0.008, c_max: float = 12.0,
                 min_units: float = 1.0, reverse: bool = False, *, beta: float):
        if not 0.0 < beta <= 1.0:
            raise ValueError(f"beta must be in (0, 1], got {beta!r}")
        self.speed_gain, self.turn_gain, self.stop_m = speed_gain, turn_gain, stop_m
        self.period_s, self.unit_m_s, self.c_max = period_s, unit_m_s, c_max
        self.min_units, self.beta, self.reverse = min_units, beta, bool(reverse)
        if self.reverse:  # names the module in summaries and logs
            self.method = "proportional_reverse"

    def control(self, alpha: float, d: float) -> tuple[np.ndarray, int]:
        """alpha [rad], d [m] of the target -> ((left, right) [units], -1)."""
        if d < self.stop_m:
            return np.zeros(2), -1
        backward = self.reverse and abs(alpha) > math.pi / 2
        a = alpha - math.copysign(math.pi, alpha) if backward else alpha  # error of the facing end
        v = self.speed_gain * d / (self.period_s * self.unit_m_s) * max(0.0, math.cos(a))
        w = self.turn_gain * a * min(1.0, d / 0.02)  # no spinning on the spot near the target
        c = np.array([-v - w, -v + w]) if backward else np.array([v - w, v + w])
        peak = float(np.max(np.abs(c)))
        if peak > self.c_max:
            c *= self.c_max / peak
        elif 0.0 < self.beta * peak < self.min_units:  # would round to (near) zero short of the target
            if d < 0.5 * self.min_units * self.unit_m_s * self.period_s:
                return np.zeros(2), -1  # the smallest move would end no nearer: stop here
            c *= self.min_units / (self.beta * peak)
        return c, -1  # -1: no neuron to log


def _best(cost: np.ndarray, cmds: np.ndarray) -> int:
    """Index of the lowest cost; ties go to the smaller command (|l| + |r|, then l, r), so
    the choice never depends on the candidates' order."""
    effort = np.abs(cmds).sum(axis=1)
    return int(np.lexsort((cmds[:, 1], cmds[:, 0], effort, cost))[0])


_TABLES: dict = {}  # (MotionModel, period steps, noise_aware) -> the two-step oracle's table


class KinematicOracle:
    """The greedy (``lookahead=1``) or two-step (``lookahead=2``) kinematic oracle.

    At each target-reaching tick it predicts, for every integer command within ±c*, where
    the robot ends after one period (``period_steps`` physics steps), from the wheel speeds
    it predicts for now (the end speeds of its previous command: avoidance's share of the
    command is not seen, so in the scenarios the start of a step can differ by the motor's
    transient, tens of ms). Greedy: the command whose arc ends nearest the target; zero
    when none ends nearer than the zero command does (for a robot at rest, where it stands),
    which ends a test target. Two-step: each first command is scored by the best end
    reachable with a second one (zero included), as the sum of the two distances (so that
    getting near sooner counts, as T does), and zero is chosen when no plan beats stopping
    now. A plan's second distance is taken where the robot comes to rest after its second step
    and a zero command, as a test target's error is measured at rest (scored at the second
    arc's end instead, each arrival's coasting makes "back off and return" beat stopping,
    and the robot shuttles around the target without end). The second step starts from the
    first command's speed (exact when the motor settles within one period, as in speed
    mode; otherwise approximate).

    "Nearest" is in expectation under the robot's motion noise, which the oracle knows
    too: a command's cost is √(d² + s²), d the noise-free end's distance from the target
    and s :meth:`MotionModel.end_spread` (two steps: both spreads in quadrature). Without
    s (``noise_aware=False``), sub-millimetre spins with a drift always promise a little
    better than stopping, the noise undoes it, and many targets never stop.

    The motors receive β c_p (Eq. 10, avoidance adds its share), so c_p = command / β,
    which β c_p and the motor's rounding give back exactly.
    """

    step = 0

    def __init__(self, model: MotionModel, period_steps: int, beta: float, lookahead: int = 1,
                 noise_aware: bool = True):
        if lookahead not in (1, 2):
            raise ValueError(f"lookahead must be 1 or 2, got {lookahead!r}")
        if not 0.0 < beta <= 1.0:
            raise ValueError(f"beta must be in (0, 1], got {beta!r}")
        self.model, self.period_steps, self.beta, self.lookahead = model, int(period_steps), beta, lookahead
        self.noise_aware = noise_aware
        self.method = "oracle" if lookahead == 1 else "oracle_2step"
        self.cmds = model.commands()
        self._target = self.cmds * model.unit_m_s  # [m/s]
        self._zero = int(np.flatnonzero((self.cmds == 0).all(axis=1))[0])
        self._v = np.zeros(2)  # predicted wheel speeds now [m/s]
        self.settles = model.settles_within(self.period_steps)
        self.stop_steps = model.stop_steps()
        self._table = None
        if lookahead == 2:
            key = (model, self.period_steps, noise_aware)
            if key not in _TABLES:  # the same robot's table once per process (~10 s)
                _TABLES[key] = self._second_step_table()
            self._table = _TABLES[key]

    def reset(self) -> None:
        """Forget the predicted wheel speeds (a new run from rest)."""
        self._v = np.zeros(2)

    def _spread(self, r) -> np.ndarray:
        return self.model.end_spread(r, self.period_steps) if self.noise_aware else np.zeros(len(r.x))

    def _second_step_table(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, y, spread²) (float32, K × K) of where the robot comes to rest after a step
        with command j begun at wheel speeds = command i and a zero command, in the frame of
        the pose where the step begins [m, m, m²]."""
        k = len(self.cmds)
        xs, ys, ss = (np.empty((k, k), dtype=np.float32) for _ in range(3))
        coast = self.model.rollout(self._target, np.zeros_like(self._target), self.stop_steps)
        chunk = 64
        for i0 in range(0, k, chunk):
            rows = np.arange(i0, min(k, i0 + chunk))
            v0 = np.repeat(self._target[rows], k, axis=0)
            tgt = np.tile(self._target, (len(rows), 1))
            r = self.model.rollout(v0, tgt, self.period_steps)
            # then stop: the coast from speed j (the step ends at it when the motor
            # settles), turned into the frame where the step ends
            cx, cy = np.tile(coast.x, len(rows)), np.tile(coast.y, len(rows))
            c, s = np.cos(r.theta), np.sin(r.theta)
            xs[rows] = (r.x + c * cx - s * cy).reshape(len(rows), k)
            ys[rows] = (r.y + s * cx + c * cy).reshape(len(rows), k)
            ss[rows] = (self._spread(r) ** 2).reshape(len(rows), k)
        return xs, ys, ss

    def plan(self, alpha: float, d: float) -> tuple[int, np.ndarray, np.ndarray]:
        """(chosen candidate index, cost per candidate [m], predicted end speeds (K, 2))."""
        tx, ty = d * math.cos(alpha), d * math.sin(alpha)
        r = self.model.rollout(self._v, self._target, self.period_steps)
        s1 = self._spread(r) ** 2
        cost = np.sqrt((tx - r.x) ** 2 + (ty - r.y) ** 2 + s1)
        if self._table is not None:
            dx, dy = tx - r.x, ty - r.y
            c, s = np.cos(r.theta), np.sin(r.theta)
            lx = (c * dx + s * dy).astype(np.float32)[:, None]
            ly = (-s * dx + c * dy).astype(np.float32)[:, None]
            xs, ys, ss = self._table
            two = np.sqrt(((lx - xs) ** 2 + (ly - ys) ** 2 + ss).min(axis=1) + s1).astype(float)
            # a zero command ends the target: no second step, the robot comes to rest
            rest = self.model.rollout(self._v[None, :], np.zeros((1, 2)), self.period_steps + self.stop_steps)
            two[self._zero] = math.hypot(tx - rest.x[0], ty - rest.y[0])
            cost = cost + two  # near soon and at rest near: the distance after each step
        k = _best(cost, self.cmds)
        if cost[k] >= cost[self._zero]:
            k = self._zero
        return k, cost, r.v

    def control(self, alpha: float, d: float) -> tuple[np.ndarray, int]:
        """alpha [rad], d [m] of the target -> ((left, right) [units], -1)."""
        k, _, v_end = self.plan(alpha, d)
        self._v = v_end[k].copy()
        return self.cmds[k] / self.beta, -1


class DynamicWindow:
    """The dynamic window approach (Fox, Burgard & Thrun 1997) for a differential drive.

    One object fills both reactive slots of the architecture: its ``control(alpha, d)`` is
    the target-reaching module (each 1.024 s it gets the checkpoint's bearing and distance)
    and the object itself is the avoidance module (each 0.128 s, ``__call__(readings)`` with
    the 8 IR readings). At every avoidance tick and target-reaching tick it chooses one
    integer command; it owns the motors through the unchanged Eq. 10 by emitting the c_o
    (avoidance ticks) or c_p (target-reaching ticks) that makes β c_p + (1 − β) c_o that
    command. Between target-reaching ticks it carries the goal along by dead reckoning
    with its motion model (odometry from its own commands).

    The search, per tick (Fox et al.'s steps, with this robot's integer commands as the
    velocity space):

    1. *Dynamic window*: the commands whose wheel speeds are reachable within one
       decision interval (``interval_steps`` physics steps). In speed mode (a first-order
       lag) every command is; with an acceleration limit, those within a·Δt.
    2. *Admissible*: the robot can still stop without touching an obstacle: the trajectory
       that follows the command for one interval and then brakes (command 0, the exact
       motor response) keeps ``margin_m`` [m] clearance (or, when already closer, does not
       get closer) from every obstacle point.
    3. *Objective*, each term normalised to [0, 1] over the admissible commands:
       ``w_heading`` × heading (1 − |goal bearing|/π at the pose after the interval and
       braking; faded out within ``heading_fade_m`` of the goal, where a bearing means
       little) + ``w_clearance`` × the smallest clearance [m] along the command held for
       ``horizon_s`` (capped at the IR range) + ``w_progress`` × the progress toward the
       goal at the pose after the interval and braking. Fox et al.'s velocity term
       rewards forward speed; measured as progress toward the goal it also brakes for a
       goal that must be stopped at.
    4. Within ``near_m`` of the goal: the admissible command that ends nearest it; zero
       when none ends nearer than stopping now, or within ``stop_m``.

    Obstacle points come from the IR ranges: each reading above the background is turned
    back into a distance (the inverse of the sensor's response) and placed along the
    sensor's axis and at the two edges of its cone (``aperture_deg``), since the reflecting
    surface can be anywhere in it. The weights are controller parameters, not from the
    paper: ``benchmarks/studies/dwa_tuning/tune_dwa.py`` tried five settings on held-out
    variants (noise seed 1000, 5 per scenario; the DAG's are seed 0) and the validation
    targets, and the default (0.8, 0.1, 1.0) tied (0.3, 0.3, 1.0) on successes (9 of 15) with
    fewer contacts (benchmarks/studies/dwa_tuning/tune_dwa_results.csv). Its weakness is the static obstacle (0 of 5): with
    the heading weighted, it stops in front of the box, the local minimum of a DWA.
    """

    method = "dwa"
    step = 0

    def __init__(self, model: MotionModel, robot, beta: float, interval_steps: int, *,
                 w_heading: float = 0.8, w_clearance: float = 0.1, w_progress: float = 1.0,
                 horizon_s: float = 0.512, margin_m: float = 0.004, near_m: float = 0.02,
                 stop_m: float = 0.002, heading_fade_m: float = 0.05, sample_every: int = 2):
        if not 0.0 < beta < 1.0:
            raise ValueError(f"the DWA emits through both shares of Eq. 10: beta must be in (0, 1), got {beta!r}")
        self.model, self.beta, self.interval_steps = model, float(beta), int(interval_steps)
        self.w_heading, self.w_clearance, self.w_progress = w_heading, w_clearance, w_progress
        self.margin_m, self.near_m, self.stop_m, self.heading_fade_m = margin_m, near_m, stop_m, heading_fade_m
        self.sample_every = max(1, int(sample_every))
        self.horizon_steps = max(1, round(horizon_s / model.dt))
        self.body_radius_m = robot.body_radius_m
        ir = robot.ir
        self._ir = ir
        half = 0.5 * math.radians(ir.aperture_deg)
        self._fan = [0.0] if half == 0 else [-half, 0.0, half]
        self._sensors = [
            (robot.body_radius_m * math.cos(math.radians(p)), robot.body_radius_m * math.sin(math.radians(p)),
             math.radians(dd))
            for p, dd in zip(ir.positions_deg, ir.directions_deg, strict=True)
        ]
        self.cmds = model.commands()
        self._target = self.cmds * model.unit_m_s
        self._zero = int(np.flatnonzero((self.cmds == 0).all(axis=1))[0])
        self.brake_steps = model.stop_steps()  # the motor stops from top speed within these
        self.reset()

    def reset(self) -> None:
        """Forget the goal, the speeds and the command (a new run from rest)."""
        self._goal: np.ndarray | None = None  # goal in the robot frame [m]
        self._v = np.zeros(2)  # predicted wheel speeds [m/s]
        self._cmd = np.zeros(2, dtype=int)  # the command in force [units]
        self._readings: list[float] | None = None
        self._c_p = np.zeros(2)
        self._c_o = np.zeros(2)

    # ---------------------------------------------------------------- sensing
    def obstacle_points(self, readings) -> np.ndarray:
        """Obstacle points (M, 2) [m] in the robot frame from the IR readings."""
        ir = self._ir
        pts = []
        for (px, py, da), r in zip(self._sensors, readings, strict=True):
            if r <= ir.background_max:
                continue
            dist = 5e-4 + ir.distance_m(r)  # the rays start 0.5 mm outside the body (hybridnav.sim)
            for o in self._fan:
                pts.append((px + dist * math.cos(da + o), py + dist * math.sin(da + o)))
        return np.array(pts, dtype=float).reshape(-1, 2)

    # ---------------------------------------------------------------- choosing
    def _window(self) -> np.ndarray:
        md = self.model.max_delta
        if not math.isfinite(md):
            return np.arange(len(self.cmds))
        reach = md * self.interval_steps + 1e-12
        ok = np.all(np.abs(self._target - self._v) <= reach, axis=1)
        ok[self._zero] = True  # braking is always in the window
        return np.flatnonzero(ok)

    def _clearance(self, samples: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """Smallest clearance [m] of the body along trajectories (S, N, 2) from points (M, 2)."""
        d = np.hypot(samples[:, :, None, 0] - obs[None, None, :, 0], samples[:, :, None, 1] - obs[None, None, :, 1])
        return d.min(axis=(0, 2)) - self.body_radius_m

    def choose(self, readings) -> int:
        """The index (into ``cmds``) of the command for now."""
        if self._goal is None:
            return self._zero
        gx, gy = self._goal
        d_now = math.hypot(gx, gy)
        if d_now < self.stop_m:
            return self._zero
        idx = self._window()
        tgt = self._target[idx]
        m = self.model
        obs = self.obstacle_points(readings) if readings is not None else np.zeros((0, 2))
        # the trajectories are sampled only when there is something to keep clear of
        every = self.sample_every if len(obs) else 0
        r1 = m.rollout(self._v, tgt, self.interval_steps, sample_every=every)
        r2 = m.rollout(r1.v, np.zeros_like(tgt), self.brake_steps, pose0=(r1.x, r1.y, r1.theta),
                       sample_every=every)
        s1, s2, xe, ye, the = r1.samples, r2.samples, r2.x, r2.y, r2.theta
        d_end = np.hypot(gx - xe, gy - ye)
        admissible = np.ones(len(idx), dtype=bool)
        clear = np.zeros(len(idx))
        if len(obs):
            now = float(np.hypot(obs[:, 0], obs[:, 1]).min()) - self.body_radius_m
            safe = np.concatenate([np.zeros((1, len(idx), 2)), s1, s2], axis=0)
            admissible = self._clearance(safe, obs) >= min(self.margin_m, now) - 1e-9
            s3 = m.rollout(self._v, tgt, self.horizon_steps, sample_every=self.sample_every * 2).samples
            clear = np.minimum(self._clearance(s3, obs), self._ir.range_m)
        zero = int(np.flatnonzero(idx == self._zero)[0])
        if not admissible.any():  # boxed in: the command that keeps the most room
            return int(idx[_best(-clear, self.cmds[idx])])
        cand = np.flatnonzero(admissible)
        if d_now < self.near_m:
            k = cand[_best(d_end[cand], self.cmds[idx[cand]])]
            if d_end[k] >= d_end[zero]:
                return self._zero
            return int(idx[k])

        def norm(a: np.ndarray) -> np.ndarray:
            a = a[cand]
            span = float(a.max() - a.min())
            return (a - a.min()) / span if span > 0 else np.zeros_like(a)

        off = np.arctan2(gy - ye, gx - xe) - the
        heading = 1.0 - np.abs((off + math.pi) % (2.0 * math.pi) - math.pi) / math.pi
        fade = min(1.0, d_now / self.heading_fade_m)
        score = (self.w_heading * fade * norm(heading) + self.w_clearance * norm(clear)
                 + self.w_progress * norm(d_now - d_end))
        return int(idx[cand[_best(-score, self.cmds[idx[cand]])]])

    def _advance(self) -> None:
        """Carry the goal and the speeds over the interval just driven (dead reckoning)."""
        r = self.model.rollout(self._v, (self._cmd * self.model.unit_m_s)[None, :], self.interval_steps)
        self._v = r.v[0]
        if self._goal is not None:
            dx, dy = self._goal[0] - r.x[0], self._goal[1] - r.y[0]
            c, s = math.cos(r.theta[0]), math.sin(r.theta[0])
            self._goal = np.array([c * dx + s * dy, -s * dx + c * dy])

    # ---------------------------------------------------------------- the two slots
    def __call__(self, readings) -> np.ndarray:
        """The avoidance slot (every 0.128 s): the c_o that makes the fused command ours."""
        if self._readings is not None:
            self._advance()
        self._readings = list(readings)
        self._cmd = self.cmds[self.choose(self._readings)].copy()
        self._c_o = (self._cmd - self.beta * self._c_p) / (1.0 - self.beta)
        return self._c_o.copy()

    def control(self, alpha: float, d: float) -> tuple[np.ndarray, int]:
        """The target-reaching slot (every 1.024 s): a fresh goal, and the c_p that makes
        the fused command ours (with the c_o emitted at this instant's avoidance tick)."""
        self._goal = np.array([d * math.cos(alpha), d * math.sin(alpha)])
        self._cmd = self.cmds[self.choose(self._readings)].copy()
        self._c_p = (self._cmd - (1.0 - self.beta) * self._c_o) / self.beta
        return self._c_p.copy(), -1
