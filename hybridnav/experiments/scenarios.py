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
- ``events.json``: checkpoint reached, door, replan, replan_failed, contact;
- ``summary.json``: the outcome (see :func:`summarise`);
- ``run.mcap`` when ``hybridnav.experiments.logging.scenario_logger_factory`` exists.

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

from hybridnav.analysis import metrics
from hybridnav.control.ekm import EKM
from hybridnav.core.config import to_dict
from hybridnav.core.errors import UserError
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
    "checkpoints_reached", "checkpoint_distances_m", "replaced_checkpoints",
    "stopped_at_goal", "stopped_pursuing_goal", "final_error_m", "contacts", "contacts_by_body", "contact_events",
    "time_to_goal_s", "path_length_m", "path_efficiency", "min_clearance_m", "smoothness_units",
    "replans", "end_reason", "sim_time_s", "wall_time_s", "success", "run_setup",
)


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
    """Fig. 9: the lower doorway (``lower_door``, open at the start) closes once checkpoint
    0 is reached, i.e. while the robot heads for checkpoint 1 in the lower doorway; the
    world model tells the planner, which after ``planner_delay_s`` hands out a new
    checkpoint in the upper doorway, and the robot turns en route. Variants: the noise
    seed only (the door rule is the scenario)."""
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


def make_planner(world: WorldConfig, robot_radius_m: float) -> Callable[[XY, frozenset], list[XY]]:
    """The planner the architecture calls: ``(start_xy, closed_doors) -> checkpoints``.

    Its world model is ``world`` without unknown obstacles (``known_to_planner: false``)
    and moving obstacles; the doors it knows are closed are those the world model says.
    """
    goal = world.goal
    if goal is None:
        raise UserError(f"world {world.name!r}: no goal (allowed: goal: [x, y] in the world file)")
    initially_closed = {d.name for d in world.doors if world.is_enabled(d) and not d.open}

    def planner(start_xy: XY, closed_doors: frozenset = frozenset()) -> list[XY]:
        closed = frozenset(closed_doors)
        p = plan(world, start_xy, goal, closed, robot_radius_m,
                 open_doors=frozenset(initially_closed - closed), prune=True)
        return [(float(x), float(y)) for x, y in p.checkpoints]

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
        from hybridnav.sim.world import mover_state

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
            mx, my, *_ = mover_state(m.spec, t)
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
    planner = make_planner(world, robot.body_radius_m) if arch_cfg.use_planner else None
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
                            probe.min_clearance, end_reason, wall)
    return ScenarioRun(summary, traj, all_events)


def summarise(name, world, seed, ekm, first_plan, mission, arch, sim, traj, min_clearance,
              end_reason, wall_s) -> dict[str, Any]:
    """The summary.json of a run. Distances in m, times in simulated s (except wall_time_s).

    ``checkpoints`` are those executed in order (the last is the goal); a checkpoint the
    planner replaced before it was reached is in ``replaced_checkpoints`` instead.
    ``stopped_at_goal``: the robot stopped while pursuing the goal and rests within
    ``checkpoint_reach_m`` of it (``stopped_pursuing_goal``: stopped, anywhere).
    ``success``: every checkpoint reached (within checkpoint_reach_m), stopped at the goal,
    no contact with walls or obstacles. ``contacts_by_body`` counts contacts by what was
    touched: ``walls`` (all walls together), and each box, cylinder, door and moving
    obstacle by its name in the world file.

    Navigation metrics (defined in :mod:`hybridnav.analysis.metrics`): ``path_length_m`` (the
    driven path through the 0.128 s samples), ``path_efficiency`` (the start-to-goal
    checkpoint polyline's length over the driven length; None unless the robot stopped at
    the goal), ``min_clearance_m``, ``contacts_by_body``, ``time_to_goal_s`` (None unless
    it stopped at the goal) and ``smoothness_units`` (mean |Δ command| per wheel and
    0.128 s sample, speed units). ``run_setup`` holds what a drawing of the run needs: the
    world as it was run (a variant's shifted obstacle included), the robot's body radius
    and the target-reaching period.
    """
    executed = mission.executed()
    gx, gy = world.goal
    final_err = math.hypot(sim.x - gx, sim.y - gy)
    by_body = metrics.contacts_by_body(body for _, body in sim.contact_events)
    path_len = metrics.path_length(traj["x"], traj["y"]) if len(traj) else 0.0
    reached = [bool(c.reached) for c in executed]
    # stopped while pursuing the goal, and at rest within the reach criterion of it
    stopped = bool(mission.stopped_at_goal) and final_err <= mission.reach_m
    at_goal = stopped and end_reason == "done"
    efficiency = (metrics.path_efficiency(world.start.xy, [(c.x, c.y) for c in executed], path_len)
                  if at_goal else None)
    smooth = metrics.smoothness(traj["c_l"], traj["c_r"]) if len(traj) else None
    return {
        "scenario": name,
        "world": world.name,
        "seed": int(seed),
        "enabled": list(world.enable),
        "model": model_info(ekm),
        "first_plan": [list(p) for p in first_plan],
        "checkpoints": [[c.x, c.y] for c in executed],
        "checkpoints_reached": reached,
        "checkpoint_distances_m": [_finite(c.closest_m) for c in executed],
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
        "contact_events": [{"t_s": round(t, 9), "body": b} for t, b in sim.contact_events],
        "time_to_goal_s": metrics.time_to_goal(at_goal, sim.t),
        "path_length_m": path_len,
        "path_efficiency": efficiency,
        "min_clearance_m": _finite(min_clearance),
        "smoothness_units": smooth,
        "replans": int(arch.replans),
        "end_reason": end_reason,
        "sim_time_s": round(sim.t, 9),
        "wall_time_s": round(wall_s, 3),
        "success": bool(reached and all(reached) and stopped and sim.contacts == 0),
        "run_setup": {"world": to_dict(world), "robot_body_radius_m": float(sim.robot.body_radius_m),
                      "target_reaching_period_s": float(arch.config.target_reaching_period_s)},
    }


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
                 out_dir: str | Path, world: WorldConfig | None = None, mcap: bool = False,
                 progress: Callable[[int, dict], None] | None = None,
                 avoidance=None) -> dict[str, Any]:
    """n seeded variants of scenario ``name`` (``world`` defaults to the scenario's world).

    Each runs into ``out_dir/variant_<i>/``; ``out_dir/variants.json`` gets
    ``success_rate``, ``n``, ``ranges`` and one summary per variant (with its ``params``
    and noise seed).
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
        s = run_scenario(cfg, w, ekm, seed=noise_seed, out_dir=out / f"variant_{i:03d}",
                         name=name, mcap=mcap, avoidance=avoidance)
        s = {"variant": i, "params": params, **s}
        summaries.append(s)
        if progress is not None:
            progress(i, s)
    rate = sum(s["success"] for s in summaries) / n
    result = {
        "scenario": name, "n": n, "seed": int(seed), "success_rate": rate,
        "ranges": {**ranges, "noise_seed": "np.random.default_rng([seed, i]).integers(2**31 - 1)"},
        "variants": summaries,
    }
    write_json(result, out / "variants.json")
    return result
