"""The scenarios of §3.2 (Figs. 7-9): a registry, a generic runner and seeded variants.

A scenario is a name, the optional elements of the scenario world
(``configs/worlds/three_rooms.yaml``) it enables, and a variant sampler. Door rules come
from the world file itself: a door's ``toggle_at_s`` becomes a timed door event, its
``toggle_after_checkpoint`` a trigger fired when that checkpoint is reached. Adding a
scenario takes a few lines::

    @scenario("two_boxes", enable=["static_box", "other_box"], ranges={...})
    def _two_boxes(world, rng):
        \"\"\"Docstring: what it shows and the variant ranges.\"\"\"
        return world, {}          # a variant of `world` and the sampled parameters

The runner (:func:`run_scenario`) is the same for every scenario and for any world file:
Simulation + Architecture (planner, avoidance, fusion, target reaching), the planner's
checkpoints as the mission, the world's simulated-time limit. It writes, into ``out_dir``:

- ``trajectory.parquet``: one row per avoidance tick (0.128 s): t_s, x, y, theta [m, rad],
  c_l, c_r (applied command, speed units), c_p_*, c_o_*, contacts (count so far),
  clearance_m, and ``<mover>_x``/``<mover>_y`` for each moving obstacle;
- ``events.json``: checkpoint reached or given up, door, replan, replan_failed, contact;
- ``summary.json``: the outcome (see :func:`summarise`), with ``failure`` and
  ``failure_causes`` (:func:`failure_analysis`: contact, checkpoint given up, circling at
  the goal, ...) and the planner's ``planner_warnings``;
- ``run.mcap`` (``hybridnav.experiments.logging``; a lean one for each seeded variant),
  whose ``/log`` ends with the outcome line.

The planner keeps its checkpoints where the robot's avoidance falls silent
(:func:`checkpoint_clearance_m`), so that avoidance never holds the robot off one.

Every file is written atomically (temporary name, then rename) and ``summary.json`` last,
so an existing result is never replaced by a half-written one.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from hybridnav.analysis import contacts, metrics
from hybridnav.control.ekm import EKM
from hybridnav.core.config import to_dict
from hybridnav.core.errors import UserError
from hybridnav.core.robot import RobotConfig
from hybridnav.core.world import WorldConfig
from hybridnav.experiments.config import ExperimentConfig
from hybridnav.experiments.protocols import (
    STREAM_EXPLORE,
    STREAM_SIM,
    reset_module,
    run_logger,
    seed_streams,
    write_parquet,
)
from hybridnav.planning import plan

if TYPE_CHECKING:  # the architecture imports PyBullet: only for the type hints
    from hybridnav.architecture import TargetReaching

XY = tuple[float, float]
Sampler = Callable[[WorldConfig, np.random.Generator], tuple[WorldConfig, dict[str, Any]]]

SUMMARY_KEYS = (
    "scenario", "world", "seed", "enabled", "model", "first_plan", "checkpoints",
    "checkpoints_reached", "checkpoint_distances_m", "checkpoint_ended_by", "replaced_checkpoints",
    "stopped_at_goal", "stopped_pursuing_goal", "final_error_m", "contacts", "contacts_at_fault",
    "contacts_by_class", "contacts_by_body", "contact_events",
    "time_to_goal_s", "path_length_m", "path_efficiency", "min_clearance_m", "smoothness_units",
    "replans", "end_reason", "sim_time_s", "wall_time_s", "success", "failure", "failure_causes",
    "planner_warnings", "run_setup",
)

#: why a run failed (``summary.json``'s ``failure``: the first in time; ``failure_causes``:
#: all of them, in time order); see :func:`failure_analysis`
FAILURES = ("contact", "gave_up_checkpoint", "stopped_short_of_goal", "circling_at_goal",
            "circling_at_checkpoint", "stuck", "time_limit", "replan_failed", "missed_checkpoint")
#: [s] the end of a run that decides between circling (moving) and stuck (standing)
END_WINDOW_S = 10.0
#: [m] driven in END_WINDOW_S below which a robot that never stopped counts as stuck
STUCK_PATH_M = 0.01
#: [m] a robot that moved all through END_WINDOW_S within this of what it pursued circled it
CIRCLING_RADIUS_M = 0.2
#: [m/s] the stationary threshold for a summary written before contacts had classes (and
#: so before ``run_setup`` named the robot's speed unit): the Khepera's one speed unit
STATIONARY_M_S = RobotConfig().speed_unit_m_s


# ---------------------------------------------------------------------- the registry


@dataclass(frozen=True)
class Scenario:
    """A registered scenario: optional elements to enable and a variant sampler."""

    name: str
    enable: tuple[str, ...]
    sample: Sampler
    ranges: dict[str, Any] = field(default_factory=dict)  # documented variant ranges
    doc: str = ""

    def world(self, base: WorldConfig) -> WorldConfig:
        """The scenario's world: ``base`` with this scenario's optional elements enabled."""
        return base.with_enabled(list(self.enable))


SCENARIOS: dict[str, Scenario] = {}


def scenario(name: str, *, enable: list[str] | tuple[str, ...] = (), ranges: dict | None = None):
    """Register a scenario; decorates its variant sampler ``(world, rng) -> (world, params)``."""

    def deco(fn: Sampler) -> Sampler:
        if name in SCENARIOS:
            raise ValueError(f"scenario {name!r} is registered twice")
        SCENARIOS[name] = Scenario(name, tuple(enable), fn, dict(ranges or {}),
                                   (fn.__doc__ or "").strip())
        return fn

    return deco


def get_scenario(name: str) -> Scenario:
    try:
        return SCENARIOS[name]
    except KeyError:
        raise UserError(
            f"unknown scenario {name!r} (allowed: {', '.join(sorted(SCENARIOS))}, or custom with --world)"
        ) from None


def noise_only(world: WorldConfig, rng: np.random.Generator) -> tuple[WorldConfig, dict]:
    """Variants differ only in the noise seed (motion and sensor noise)."""
    return world, {}


@scenario("static_obstacle", enable=["static_box"], ranges={"box_dx_m": [-0.02, 0.02], "box_dy_m": [-0.02, 0.02]})
def _static_obstacle(world: WorldConfig, rng: np.random.Generator):
    """Fig. 7: an unforeseen box (``static_box``, not known to the planner) in the middle
    room on the straight line between checkpoint 0 (the left doorway) and checkpoint 1
    (the lower doorway). Variants: box centre shifted by dx, dy ~ U[-2, 2] cm each, and
    the noise seed."""
    dx, dy = rng.uniform(-0.02, 0.02, 2)
    boxes = [
        dataclasses.replace(b, center=(b.center[0] + dx, b.center[1] + dy)) if b.name == "static_box" else b
        for b in world.boxes
    ]
    return dataclasses.replace(world, boxes=boxes), {"box_dx_m": float(dx), "box_dy_m": float(dy)}


@scenario("moving_obstacle", enable=["circler"], ranges={"phase_deg": [0.0, 360.0], "speed_factor": [0.75, 1.25]})
def _moving_obstacle(world: WorldConfig, rng: np.random.Generator):
    """Fig. 8: a second Khepera (``circler``) driving an anticlockwise circle in the middle
    room, across the robot's path from the left to the lower doorway. Variants: its start
    angle phase ~ U[0, 360) deg, its speed x U[0.75, 1.25] (±25 %), and the noise seed."""
    phase = float(rng.uniform(0.0, 360.0))
    factor = float(rng.uniform(0.75, 1.25))
    movers = [
        dataclasses.replace(m, phase_deg=phase, speed_m_s=m.speed_m_s * factor) if m.name == "circler" else m
        for m in world.moving_obstacles
    ]
    return dataclasses.replace(world, moving_obstacles=movers), {"phase_deg": phase, "speed_factor": factor}


@scenario("changed_environment", enable=["lower_door"], ranges={})
def _changed_environment(world: WorldConfig, rng: np.random.Generator):
    """Fig. 9: the lower doorway (``lower_door``, open at the start) closes once the robot
    has passed the left doorway (checkpoint 1, the one after it), i.e. while it heads for
    the lower doorway; the world model tells the planner, which after ``planner_delay_s``
    hands out new checkpoints at the upper doorway, and the robot turns en route.
    Variants: the noise seed only (the door rule is the scenario)."""
    return noise_only(world, rng)


# ---------------------------------------------------------------------- building a run


def scenario_world(cfg: ExperimentConfig, name: str) -> WorldConfig:
    """The world of a registered scenario (the config's scenario world, elements enabled)."""
    return get_scenario(name).world(cfg.load_scenario_world())


def door_rules(world: WorldConfig) -> tuple[list[tuple[float, str, bool]], dict[int, list[tuple[str, bool]]]]:
    """(door_events, door_triggers) for the Architecture from the enabled doors' toggles."""
    events: list[tuple[float, str, bool]] = []
    triggers: dict[int, list[tuple[str, bool]]] = {}
    for d in world.doors:
        if not world.is_enabled(d):
            continue
        if d.toggle_at_s is not None:
            events.append((float(d.toggle_at_s), d.name, not d.open))
        if d.toggle_after_checkpoint is not None:
            triggers.setdefault(int(d.toggle_after_checkpoint), []).append((d.name, not d.open))
    return events, triggers


def checkpoint_clearance_m(robot, reach_m: float) -> float:
    """[m] How far the planner keeps checkpoints from the obstacles it knows: where the
    robot's avoidance falls silent (:func:`hybridnav.control.avoidance.quiet_clearance_m`,
    73.9 mm for the Khepera) plus the reach ``reach_m`` (§3.2's 5 mm), so that c_o = 0
    wherever the robot counts as at the checkpoint and avoidance cannot hold it off."""
    from hybridnav.control.avoidance import quiet_clearance_m

    return quiet_clearance_m(robot) + float(reach_m)


def make_planner(world: WorldConfig, robot_radius_m: float,
                 clearance_m: float = 0.0, unknown_margin_m: float = 0.0,
                 horizontal_doorways: bool = False,
                 horizontal_doorways_prunable: bool = False) -> Callable[[XY, frozenset], list[XY]]:
    """The planner the architecture calls: ``(start_xy, closed_doors[, seen]) -> checkpoints``.

    Its world model is ``world`` without unknown obstacles (``known_to_planner: false``)
    and moving obstacles, except the unknown ones named in ``seen`` (those the robot has
    seen, ``architecture.map_unknown_obstacles``, grown by ``unknown_margin_m``, see
    :func:`hybridnav.planning.plan`); the doors
    it knows are closed are those the world model says.
    ``clearance_m``: keep checkpoints that far from the known obstacles where possible
    (:func:`hybridnav.planning.plan`); the planner's ``warnings`` attribute collects, in
    order and once each, the lines of the checkpoints it could not place so.
    """
    goal = world.goal
    if goal is None:
        raise UserError(f"world {world.name!r}: no goal (allowed: goal: [x, y] in the world file)")
    initially_closed = {d.name for d in world.doors if world.is_enabled(d) and not d.open}

    said: list[str] = []

    def planner(start_xy: XY, closed_doors: frozenset = frozenset(),
                seen: frozenset = frozenset()) -> list[XY]:
        closed = frozenset(closed_doors)
        p = plan(world, start_xy, goal, closed, robot_radius_m,
                 open_doors=frozenset(initially_closed - closed), prune=True,
                 clearance_m=clearance_m, include_unknown=frozenset(seen) if seen else False,
                 unknown_margin_m=unknown_margin_m, horizontal_doorways=horizontal_doorways,
                 horizontal_doorways_prunable=horizontal_doorways_prunable)
        said.extend(w for w in p.warnings if w not in said)
        return [(float(x), float(y)) for x, y in p.checkpoints]

    planner.warnings = said
    return planner


class _Probe:
    """The Architecture's logger hook: samples the trajectory and clearance at every
    avoidance tick and forwards every call to the real logger (if any)."""

    def __init__(self, sim, inner=None):
        self.sim = sim
        self.inner = inner
        self.rows: list[dict] = []
        self.min_clearance = math.inf
        self.mover_names = [m.spec.name for m in sim.arena.movers]

    def sample(self, t: float, arch) -> None:
        sim = self.sim
        d = sim.clearance()
        self.min_clearance = min(self.min_clearance, d)
        row = {
            "t_s": round(t, 9), "x": sim.x, "y": sim.y, "theta": sim.theta,
            "c_l": sim.cmd[0], "c_r": sim.cmd[1],
            "c_p_l": float(arch.c_p[0]), "c_p_r": float(arch.c_p[1]),
            "c_o_l": float(arch.c_o[0]), "c_o_r": float(arch.c_o[1]),
            "contacts": sim.contacts, "clearance_m": d,
        }
        for m in sim.arena.movers:
            mx, my, *_ = sim.arena.mover_pose(m, t)
            row[f"{m.spec.name}_x"], row[f"{m.spec.name}_y"] = mx, my
        self.rows.append(row)

    # the logger interface of Architecture
    def log_avoidance(self, t, arch, readings) -> None:
        self.sample(t, arch)
        if self.inner is not None:
            self.inner.log_avoidance(t, arch, readings)

    def log_event(self, t, level, kind, msg) -> None:
        if self.inner is not None:
            self.inner.log_event(t, level, kind, msg)

    def log_world(self, t, arch) -> None:
        if self.inner is not None:
            self.inner.log_world(t, arch)

    def log_target_reaching(self, t, arch, target, applied) -> None:
        if self.inner is not None:
            self.inner.log_target_reaching(t, arch, target, applied)


@dataclass
class ScenarioRun:
    """One finished run: the summary, the trajectory table and the events."""

    summary: dict[str, Any]
    trajectory: pd.DataFrame
    events: list[dict]


def default_logger_factory(path: Path, cfg: ExperimentConfig, world: WorldConfig, name: str, seed: int):
    """``scenario_logger_factory`` of hybridnav.experiments.logging, or None until it exists."""
    try:
        from hybridnav.experiments.logging import scenario_logger_factory
    except (ImportError, AttributeError):
        return None
    return scenario_logger_factory(path, cfg, world, name, seed)


def simulate(cfg: ExperimentConfig, world: WorldConfig, ekm: EKM | TargetReaching, *, seed: int,
             name: str | None = None, logger_factory=None, avoidance=None) -> ScenarioRun:
    """Run ``world`` (its enabled elements, start, goal and door rules) once; no files.

    ``ekm`` is the target-reaching module and ``avoidance`` an optional avoidance module
    (default: the robot's Braitenberg matrix); see Architecture and docs/extending.md."""
    from hybridnav.architecture import Architecture, CheckpointMission  # PyBullet: import late
    from hybridnav.sim import Simulation
    if not isinstance(seed, (int, np.integer)) or seed < 0:
        raise UserError(f"seed: {seed!r} (allowed: an integer >= 0)")
    name = name or world.name
    if world.goal is None:
        raise UserError(f"world {world.name!r}: no goal (allowed: goal: [x, y] in the world file)")
    robot = cfg.load_robot()
    arch_cfg = cfg.architecture
    streams = seed_streams(int(seed))
    clearance = checkpoint_clearance_m(robot, arch_cfg.checkpoint_reach_m)
    planner = (make_planner(world, robot.body_radius_m, clearance, arch_cfg.map_unknown_margin_m,
                            arch_cfg.horizontal_doorways, arch_cfg.horizontal_doorways_prunable)
               if arch_cfg.use_planner else None)
    first_plan = planner(world.start.xy, frozenset()) if planner else [tuple(map(float, world.goal))]
    mission = CheckpointMission(first_plan, arch_cfg.checkpoint_reach_m)
    events, triggers = door_rules(world)
    reset_module(ekm)
    if avoidance is not None and avoidance is not ekm:
        reset_module(avoidance)
    wall0 = time.perf_counter()
    with Simulation(world, robot, streams[STREAM_SIM]) as sim:
        with run_logger(logger_factory, sim) as inner:
            probe = _Probe(sim, inner)
            arch = Architecture(sim, ekm, arch_cfg, mission, rng=streams[STREAM_EXPLORE], train=False,
                                planner=planner, logger=probe, door_events=events, door_triggers=triggers,
                                avoidance=avoidance)
            end_reason = arch.run(time_limit_s=world.time_limit_s)
            mission.observe(arch)  # the approach while the robot came to rest counts too
            if not probe.rows or probe.rows[-1]["t_s"] < round(sim.t, 9):
                probe.sample(sim.t, arch)  # the final pose
            wall = time.perf_counter() - wall0
            traj = pd.DataFrame(probe.rows)
            all_events = list(arch.events) + [
                {"t_s": round(t, 9), "kind": "contact", "message": f"contact with {body}", "body": body}
                for t, body in sim.contact_events
            ]
            all_events.sort(key=lambda e: e["t_s"])
            summary = summarise(name, world, seed, ekm, first_plan, mission, arch, sim, traj,
                                probe.min_clearance, end_reason, wall, events=all_events,
                                planner_warnings=getattr(planner, "warnings", []))
            if inner is not None:  # the outcome in the log, for whoever opens it in Foxglove
                for w in summary["planner_warnings"]:
                    inner.log_event(sim.t, "WARNING", "planner_warning", w)
                for c in summary["contact_events"]:  # each contact's class and fault
                    inner.log_event(sim.t, "WARNING" if c["at_fault"] else "INFO",
                                    "contact_class", contacts.describe(c))
                inner.log_event(sim.t, "INFO" if summary["success"] else "WARNING", "outcome",
                                outcome_line(summary))
    return ScenarioRun(summary, traj, all_events)


def summarise(name, world, seed, ekm, first_plan, mission, arch, sim, traj, min_clearance,
              end_reason, wall_s, *, events: list[dict] | None = None,
              planner_warnings: list[str] | None = None) -> dict[str, Any]:
    """The summary.json of a run. Distances in m, times in simulated s (except wall_time_s).

    ``checkpoints`` are those executed in order (the last is the goal); a checkpoint the
    planner replaced before it was reached is in ``replaced_checkpoints`` instead;
    ``checkpoint_ended_by`` says how each ended (``reached``, or given up: ``stopped`` by
    target reaching, ``stalled`` by avoidance, ``no_progress`` while circling it; None
    while still pursued).
    ``stopped_at_goal``: the robot stopped while pursuing the goal and rests within
    ``checkpoint_reach_m`` of it (``stopped_pursuing_goal``: stopped, anywhere).
    ``success``: every checkpoint reached (within checkpoint_reach_m), stopped at the goal,
    and no contact at fault. Every contact is counted and kept: ``contacts`` (all of them),
    ``contacts_at_fault``, ``contacts_by_class`` (nuPlan's classes) and ``contact_events``
    (each one's time, body, class, fault, who closed the gap and the speeds:
    :mod:`hybridnav.analysis.contacts`). A contact with a wall, box or door is at fault; one
    with a moving obstacle is not when the robot stood (below one speed unit over the 0.128 s
    before) or the obstacle closed the gap faster. ``contacts_by_body`` counts contacts by
    what was touched: ``walls`` (all walls together), and each box, cylinder, door and
    moving obstacle by its name in the world file.

    Navigation metrics (defined in :mod:`hybridnav.analysis.metrics`): ``path_length_m`` (the
    driven path through the 0.128 s samples), ``path_efficiency`` (the start-to-goal
    checkpoint polyline's length over the driven length; None unless the robot stopped at
    the goal), ``min_clearance_m``, ``contacts_by_body``, ``time_to_goal_s`` (None unless
    it stopped at the goal) and ``smoothness_units`` (mean |Δ command| per wheel and
    0.128 s sample, speed units). ``run_setup`` holds what a drawing of the run needs: the
    world as it was run (a variant's shifted obstacle included), the robot's body radius
    and the target-reaching period. ``failure`` and ``failure_causes`` say why a run failed
    (:func:`failure_analysis`, from ``events``); ``planner_warnings`` lists the planner's
    lines about checkpoints it could not keep clear of obstacles.
    """
    executed = mission.executed()
    gx, gy = world.goal
    final_err = math.hypot(sim.x - gx, sim.y - gy)
    by_body = metrics.contacts_by_body(body for _, body in sim.contact_events)
    classified = contacts.classify_events(
        [{"t_s": round(t, 9), "body": b} for t, b in sim.contact_events], traj,
        [m.name for m in world.moving_obstacles], float(sim.robot.speed_unit_m_s))
    at_fault = sum(bool(c["at_fault"]) for c in classified)
    path_len = metrics.path_length(traj["x"], traj["y"]) if len(traj) else 0.0
    reached = [bool(c.reached) for c in executed]
    # stopped while pursuing the goal, and at rest within the reach criterion of it
    stopped = bool(mission.stopped_at_goal) and final_err <= mission.reach_m
    at_goal = stopped and end_reason == "done"
    efficiency = (metrics.path_efficiency(world.start.xy, [(c.x, c.y) for c in executed], path_len)
                  if at_goal else None)
    smooth = metrics.smoothness(traj["c_l"], traj["c_r"]) if len(traj) else None
    out = {
        "scenario": name,
        "world": world.name,
        "seed": int(seed),
        "enabled": list(world.enable),
        "model": model_info(ekm),
        "first_plan": [list(p) for p in first_plan],
        "checkpoints": [[c.x, c.y] for c in executed],
        "checkpoints_reached": reached,
        "checkpoint_distances_m": [_finite(c.closest_m) for c in executed],
        "checkpoint_ended_by": [c.ended_by or None for c in executed],
        "replaced_checkpoints": [
            {"xy": [c.x, c.y], "closest_m": _finite(c.closest_m), "reached": bool(c.reached),
             "handed_at_s": c.handed_at_s, "replaced_at_s": c.ended_at_s}
            for c in mission.history if c.replaced
        ],
        "stopped_at_goal": stopped,
        "stopped_pursuing_goal": bool(mission.stopped_at_goal),
        "final_error_m": final_err,
        "contacts": int(sim.contacts),
        "contacts_by_body": by_body,
        "contacts_at_fault": int(at_fault),
        "contacts_by_class": contacts.count_by_class(classified),
        "contact_events": classified,
        "time_to_goal_s": metrics.time_to_goal(at_goal, sim.t),
        "path_length_m": path_len,
        "path_efficiency": efficiency,
        "min_clearance_m": _finite(min_clearance),
        "smoothness_units": smooth,
        "replans": int(arch.replans),
        "end_reason": end_reason,
        "sim_time_s": round(sim.t, 9),
        "wall_time_s": round(wall_s, 3),
        "success": bool(reached and all(reached) and stopped and at_fault == 0),
        "failure": None,
        "failure_causes": [],
        "planner_warnings": list(planner_warnings or []),
        "run_setup": {"world": to_dict(world), "robot_body_radius_m": float(sim.robot.body_radius_m),
                      "speed_unit_m_s": float(sim.robot.speed_unit_m_s),
                      "target_reaching_period_s": float(arch.config.target_reaching_period_s)},
    }
    out.update(failure_analysis(out, list(events or []), traj))
    return out


def _travel(traj, t: float) -> str:
    """The robot's direction of travel at time t [s] from the applied command of the last
    trajectory sample before it: forward, backward, turning (on the spot) or standing."""
    if traj is None or not len(traj) or "c_l" not in traj.columns:
        return "unknown"
    k = max(0, int(np.searchsorted(traj["t_s"].to_numpy(float), t, side="right")) - 1)
    cl, cr = float(traj["c_l"].iloc[k]), float(traj["c_r"].iloc[k])
    if cl + cr > 0:
        return "forward"
    if cl + cr < 0:
        return "backward"
    return "turning" if cl != cr else "standing"


def _track(traj) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The trajectory table's t_s [s], x, y [m] columns (empty without a trajectory)."""
    if traj is None or not len(traj):
        return np.zeros(0), np.zeros(0), np.zeros(0)
    return traj["t_s"].to_numpy(float), traj["x"].to_numpy(float), traj["y"].to_numpy(float)


def contact_positions(summary: dict, traj) -> list[dict]:
    """The run's contacts (``contact_events`` of its summary), each ``{"t_s", "body",
    "x", "y", "class", "at_fault"}``: the time [s], the body touched, where the robot was [m],
    interpolated in the trajectory table (t_s, x, y) at that time (x, y None without a
    trajectory), and the contact's class and fault (:mod:`hybridnav.analysis.contacts`; a
    summary written before contacts had classes: as :func:`classified_contacts` finds them).
    :func:`failure_analysis` and the scenario plot both place the contacts so."""
    out = []
    for c in classified_contacts(summary, traj):
        tc = float(c.get("t_s", 0.0))
        px, py = contacts.position_at(traj, tc)
        out.append({"t_s": tc, "body": c.get("body"), "x": px, "y": py,
                    "class": c.get("class"), "at_fault": bool(c.get("at_fault", True))})
    return out


def classified_contacts(summary: dict, traj) -> list[dict]:
    """The summary's ``contact_events`` with their class and fault: as written (a summary of
    this version), or classified now from the trajectory and ``run_setup`` (an older run on
    disk; its robot's speed unit taken as the Khepera's 8 mm/s)."""
    events = list(summary.get("contact_events") or [])
    if all("class" in c for c in events):
        return events
    world = (summary.get("run_setup") or {}).get("world") or {}
    movers = [m.get("name") for m in world.get("moving_obstacles") or []]
    unit = (summary.get("run_setup") or {}).get("speed_unit_m_s", STATIONARY_M_S)
    return contacts.classify_events(events, traj, movers, unit)


def failure_analysis(summary: dict, events: list[dict], traj) -> dict[str, Any]:
    """Why a run failed: ``{"failure": the first cause in time or None, "failure_causes":
    [one dict per cause, in time order]}``, from a run's summary (its ``checkpoints``,
    ``checkpoints_reached``, ``checkpoint_distances_m``, ``contact_events``,
    ``stopped_pursuing_goal``, ``final_error_m``, ``end_reason``), its events and its
    trajectory table (t_s, x, y, c_l, c_r), so that it applies to any run on disk too.

    Causes (``kind``; positions in m, times in simulated s):

    - ``contact``: each contact at fault, where the robot was (interpolated in the
      trajectory), the body touched, its class and the direction of travel (``forward``,
      ``backward``, ...);
    - ``gave_up_checkpoint``: an intermediate checkpoint given up (its index in the
      executed order, its position, how close it came, ``why``: stopped, stalled or
      no_progress, where the robot was);
    - ``stopped_short_of_goal``: stopped while pursuing the goal, farther than the reach;
    - ``circling_at_goal`` (``circling_at_checkpoint``): the time limit ended the run while
      the robot pursued the goal (an intermediate checkpoint), still moving (more than
      ``STUCK_PATH_M`` in the last ``END_WINDOW_S``) and never farther than
      ``CIRCLING_RADIUS_M`` from it then: the nearest and farthest it was;
    - ``stuck``: the time limit while it stood (pressed against something) or barely
      moved, pursuing the goal or a checkpoint;
    - ``time_limit``: the time limit while it moved about, farther away;
    - ``replan_failed``: the planner found no route after a world change;
    - ``missed_checkpoint``: none of these, yet not a success (a checkpoint left unreached
      without being given up).
    A successful run has none.
    """
    causes: list[dict] = []
    track = _track(traj)
    t, x, y = track
    for c in contact_positions(summary, traj):
        if c["at_fault"]:  # a contact not at fault is counted and kept, but fails no run
            causes.append({"kind": "contact", **c, "travel": _travel(traj, c["t_s"])})
    cps = summary.get("checkpoints") or []
    dists = summary.get("checkpoint_distances_m") or []
    for e in events:
        if e.get("kind") == "checkpoint_given_up":
            i = int(e.get("index", -1))
            te = float(e.get("t_s", 0.0))
            px, py = contacts.position_at(traj, te)
            by = summary.get("checkpoint_ended_by") or []
            causes.append({"kind": "gave_up_checkpoint", "t_s": te, "index": i,
                           "checkpoint": [e.get("x"), e.get("y")],
                           "closest_m": dists[i] if 0 <= i < len(dists) else None,
                           "why": by[i] if 0 <= i < len(by) else None,
                           "robot_x": px, "robot_y": py})
        elif e.get("kind") == "replan_failed":
            causes.append({"kind": "replan_failed", "t_s": float(e.get("t_s", 0.0)),
                           "message": e.get("message")})
    t_end = float(summary.get("sim_time_s") or (t[-1] if t.size else 0.0))
    ended = sum(e.get("kind") in ("checkpoint_reached", "checkpoint_given_up") for e in events)
    pursuing_goal = bool(cps) and ended >= len(cps) - 1
    goal = cps[-1] if cps else None
    err = summary.get("final_error_m")
    if summary.get("stopped_pursuing_goal") and not summary.get("stopped_at_goal"):
        causes.append({"kind": "stopped_short_of_goal", "t_s": t_end, "final_error_m": err})
    elif summary.get("end_reason") == "time_limit":
        w = t >= t_end - END_WINDOW_S
        moved = (float(np.hypot(np.diff(x[w]), np.diff(y[w])).sum()) if w.sum() > 1 else 0.0)
        if moved < STUCK_PATH_M:
            px, py = contacts.position_at(traj, t_end)
            causes.append({"kind": "stuck", "t_s": t_end, "x": px, "y": py,
                           "pursuing": "goal" if pursuing_goal else f"checkpoint {ended}",
                           "moved_m": moved})
        else:
            target = goal if pursuing_goal else (cps[ended] if ended < len(cps) else None)
            d = np.hypot(x[w] - target[0], y[w] - target[1]) if target is not None else np.zeros(0)
            if d.size and float(d.max()) <= CIRCLING_RADIUS_M:
                causes.append({"kind": "circling_at_goal" if pursuing_goal else "circling_at_checkpoint",
                               "t_s": t_end - END_WINDOW_S, "index": None if pursuing_goal else ended,
                               "goal" if pursuing_goal else "checkpoint": list(target),
                               "distance_m": {"min": float(d.min()), "max": float(d.max())},
                               "moved_m": moved})
            else:
                causes.append({"kind": "time_limit", "t_s": t_end,
                               "pursuing": "goal" if pursuing_goal else f"checkpoint {ended}",
                               "moved_m": moved})
    causes.sort(key=lambda c: c["t_s"])
    if summary.get("success") or not causes:
        if not summary.get("success") and not causes:  # e.g. a checkpoint the planner dropped
            causes = [{"kind": "missed_checkpoint", "t_s": t_end}]
        else:
            return {"failure": None, "failure_causes": []}
    return {"failure": causes[0]["kind"], "failure_causes": causes}


def outcome_line(summary: dict) -> str:
    """One line: success, or the failure and its first cause's particulars (m, s)."""
    if summary.get("success"):
        return "outcome: success"
    causes = summary.get("failure_causes") or []
    if not causes:
        return "outcome: failed"
    c = causes[0]
    k = c["kind"]
    if k == "contact":
        what = f"contact with {c.get('body')} at t = {c['t_s']:.2f} s, driving {c.get('travel')}"
    elif k == "gave_up_checkpoint":
        cm = c.get("closest_m")
        why = {"stopped": "stopped", "stalled": "held by avoidance",
               "no_progress": "no nearer for 10 s"}.get(c.get("why") or "", "")
        what = (f"checkpoint {c.get('index')} ({_xy_text(c.get('checkpoint'))}) given up at "
                f"t = {c['t_s']:.2f} s, {'-' if cm is None else f'{cm * 1000:.1f}'} mm short"
                + (f" ({why})" if why else ""))
    elif k in ("circling_at_goal", "circling_at_checkpoint"):
        d = c.get("distance_m") or {}
        where = "the goal" if k == "circling_at_goal" else f"checkpoint {c.get('index')}"
        what = (f"circling {d.get('min', 0) * 1000:.0f}-{d.get('max', 0) * 1000:.0f} mm from "
                f"{where} until the time limit")
    elif k == "stopped_short_of_goal":
        what = f"stopped {(c.get('final_error_m') or 0) * 1000:.1f} mm from the goal"
    else:
        what = k.replace("_", " ") + (f" ({c['pursuing']})" if c.get("pursuing") else "")
    more = f" (+{len(causes) - 1} more)" if len(causes) > 1 else ""
    return f"outcome: failed, {k}: {what}{more}"


def _xy_text(p) -> str:
    try:
        return f"{float(p[0]):.3f}, {float(p[1]):.3f}"
    except (TypeError, ValueError, IndexError):
        return "?"


def model_info(ekm) -> dict[str, Any]:
    """``{"method", "step"}`` of the target-reaching module (an EKM, or a module of one's
    own: its class name, and step None, when it has no ``method`` or ``step``)."""
    step = getattr(ekm, "step", None)
    return {"method": str(getattr(ekm, "method", type(ekm).__name__)),
            "step": None if step is None else int(step)}


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


# ---------------------------------------------------------------------- writing


def write_json(obj: Any, path: str | Path) -> None:
    """Write JSON atomically (temporary file in the same directory, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(obj, indent=2, allow_nan=False) + "\n")
    tmp.replace(path)


def run_scenario(cfg: ExperimentConfig, world: WorldConfig, ekm: EKM | TargetReaching, *, seed: int,
                 out_dir: str | Path | None = None, logger_factory=None, name: str | None = None,
                 mcap: bool = True, avoidance=None) -> dict[str, Any]:
    """Run one scenario world and return its summary; with ``out_dir``, write
    trajectory.parquet, events.json, run.mcap (if logging exists and ``mcap``) and
    summary.json (last). ``logger_factory(sim) -> logger`` overrides the default logger;
    ``avoidance`` replaces the robot's avoidance module (see :func:`simulate`)."""
    name = name or world.name
    if logger_factory is None and out_dir is not None and mcap:
        Path(out_dir).mkdir(parents=True, exist_ok=True)
        logger_factory = default_logger_factory(Path(out_dir) / "run.mcap", cfg, world, name, int(seed))
    run = simulate(cfg, world, ekm, seed=seed, name=name, logger_factory=logger_factory,
                   avoidance=avoidance)
    if out_dir is not None:
        out = Path(out_dir)
        write_parquet(run.trajectory, out / "trajectory.parquet")
        write_json(run.events, out / "events.json")
        write_json(run.summary, out / "summary.json")
    return run.summary


def variant_worlds(world: WorldConfig, sampler: Sampler, n: int, seed: int):
    """n (world, params, noise_seed) variants, each from its own generator [seed, i]."""
    for i in range(n):
        rng = np.random.default_rng([int(seed), i])
        w, params = sampler(world, rng)
        w.validate(w.name)
        yield w, params, int(rng.integers(0, 2**31 - 1))


def run_variants(cfg: ExperimentConfig, name: str, ekm: EKM | TargetReaching, n: int, *, seed: int,
                 out_dir: str | Path, world: WorldConfig | None = None, mcap: bool = True,
                 progress: Callable[[int, dict], None] | None = None,
                 avoidance=None) -> dict[str, Any]:
    """n seeded variants of scenario ``name`` (``world`` defaults to the scenario's world).

    Each runs into ``out_dir/variant_<i>/`` (summary.json with its ``failure``,
    trajectory.parquet, events.json and, with ``mcap``, a lean ``run.mcap``:
    :func:`hybridnav.experiments.logging.scenario_logger_factory` with ``variant``, about
    35 kB for a 20 s run); ``out_dir/variants.json`` gets ``success_rate``, ``n``, ``ranges``, the
    ``failures`` counted by cause and one summary per variant (with its ``params`` and
    noise seed).
    """
    if n < 1:
        raise UserError(f"--variants: {n} (allowed: >= 1)")
    if name in SCENARIOS:
        sc = SCENARIOS[name]
        sampler, ranges = sc.sample, sc.ranges
        world = world if world is not None else scenario_world(cfg, name)
    else:
        if world is None:
            raise UserError(f"scenario {name!r} needs a world for its variants")
        sampler, ranges = noise_only, {}
    out = Path(out_dir)
    summaries = []
    for i, (w, params, noise_seed) in enumerate(variant_worlds(world, sampler, n, seed)):
        vdir = out / f"variant_{i:03d}"
        factory = None  # the variant's lean log, or none: never run_scenario's full one
        if mcap:
            from hybridnav.experiments.logging import scenario_logger_factory

            vdir.mkdir(parents=True, exist_ok=True)
            factory = scenario_logger_factory(vdir / "run.mcap", cfg, w, name, noise_seed, variant=i)
        s = run_scenario(cfg, w, ekm, seed=noise_seed, out_dir=vdir, name=name, mcap=False,
                         avoidance=avoidance, logger_factory=factory)
        s = {"variant": i, "params": params, **s}
        summaries.append(s)
        if progress is not None:
            progress(i, s)
    rate = sum(s["success"] for s in summaries) / n
    failures: dict[str, int] = {}
    for v in summaries:
        if v.get("failure"):
            failures[v["failure"]] = failures.get(v["failure"], 0) + 1
    result = {
        "scenario": name, "n": n, "seed": int(seed), "success_rate": rate,
        "contact_free": sum(v["contacts"] == 0 for v in summaries) / n,
        "failures": dict(sorted(failures.items())),
        "ranges": {**ranges, "noise_seed": "np.random.default_rng([seed, i]).integers(2**31 - 1)"},
        "variants": summaries,
    }
    write_json(result, out / "variants.json")
    return result
