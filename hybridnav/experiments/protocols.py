"""The protocols of §3.1: online training and the fixed 50-target test.

Both run through the same architecture (target reaching + avoidance + fusion) that the
scenarios use, in the free world, so beta and the motor path are the ones deployed.
"""

from __future__ import annotations

import math
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from hybridnav.architecture import Architecture, TargetSequence
from hybridnav.control.ekm import EKM
from hybridnav.experiments.config import ExperimentConfig, TestConfig
from hybridnav.sim import Simulation

if TYPE_CHECKING:  # pandas costs ~0.3 s of import: a training job never needs it
    import pandas as pd

# Sub-streams of one seed: each purpose gets its own generator, so that changing how
# much noise one consumes does not shift another (numpy SeedSequence spawning).
STREAM_INIT, STREAM_SIM, STREAM_TARGETS, STREAM_EXPLORE = 0, 1, 2, 3


def seed_streams(seed: int, n: int = 4) -> list[np.random.Generator]:
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(n)]


def uniform_targets(rng: np.random.Generator, region, n: int | None = None):
    """Targets uniform in region (xmin, ymin, xmax, ymax); endless when n is None."""
    xmin, ymin, xmax, ymax = region
    i = 0
    while n is None or i < n:
        block = rng.random((256, 2))
        for u, v in block:
            if n is not None and i >= n:
                return
            yield (xmin + u * (xmax - xmin), ymin + v * (ymax - ymin))
            i += 1


def around_targets(rng: np.random.Generator, distance_m, box: list, bearing_max_rad: float = math.pi,
                   start_theta: float = 0.0):
    """Endless checkpoints around the robot: distance uniform in ``distance_m`` [m], from
    the robot's position at the moment each one is drawn (``box[0]`` is the Simulation, or
    the start xy before it exists, heading ``start_theta``). Bearing uniform all round
    (``bearing_max_rad`` pi, the same draw in any frame), or uniform within
    ``bearing_max_rad`` of the robot's heading then (``training.around_bearing_max_rad``)."""
    lo, hi = distance_m
    ahead = bearing_max_rad < math.pi
    while True:
        for a, u in rng.random((256, 2)):
            src = box[0]
            x, y = (src.x, src.y) if hasattr(src, "x") else src
            if ahead:
                theta = src.theta if hasattr(src, "theta") else start_theta
                phi = theta + (2.0 * a - 1.0) * bearing_max_rad
            else:
                phi = (2.0 * a - 1.0) * math.pi
            r = lo + u * (hi - lo)
            yield (x + r * math.cos(phi), y + r * math.sin(phi))


def test_targets(test: TestConfig) -> list[tuple[float, float]]:
    """The fixed test targets: the same for every method, seed and snapshot."""
    return list(uniform_targets(np.random.default_rng(test.seed), test.region, test.n_targets))


def new_ekm(cfg: ExperimentConfig, method: str, seed: int) -> EKM:
    return EKM(cfg.ekm, method, cfg.c_star(), seed_streams(seed)[STREAM_INIT])


@contextmanager
def run_logger(logger_factory, sim):
    """The run's logger, ``logger_factory(sim)`` (None without a factory), closed when the
    run ends: complete if it ended normally, left ``.partial`` if it raised (as a killed
    run's is), so a failed run's log never passes for a complete one."""
    logger = logger_factory(sim) if logger_factory is not None else None
    try:
        yield logger
    except BaseException:
        if logger is not None:
            logger.close(success=False)
        raise
    if logger is not None:
        logger.close()


def progress(total: int, desc: str, unit: str = "step"):
    """A tqdm bar on a terminal (rate and ETA); silent in logs and pipes."""
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, disable=not sys.stderr.isatty(),
                smoothing=0.05, mininterval=0.5)


def train(cfg: ExperimentConfig, method: str, seed: int, out_dir: str | Path,
          logger_factory=None, show_progress: bool = True, initial: EKM | None = None) -> list[Path]:
    """The training trial: ``training.steps`` target-reaching steps from the origin,
    random checkpoints in sequence, an EKM update after every step, snapshots at 0,
    ``snapshot_every``, ... Returns the snapshot paths (``snap_<step>.npz``).

    ``initial``: train this map (of ``method``, with the config's ``ekm`` settings)
    instead of a fresh one from the seed, e.g. a map with hand-set weights
    (benchmarks/studies/prior_init/prior_init.py). It is trained in place, and its own
    ``step`` (hence the learning-rate schedule and the snapshot headers) carries on from
    where it is; the snapshot file names count this trial's steps from 0. The seed still
    draws the targets and the noise."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    robot, world = cfg.load_robot(), cfg.load_train_world()
    streams = seed_streams(seed)
    if initial is not None and initial.method != method:
        raise ValueError(f"initial map is {initial.method}, not {method}")
    if initial is not None and initial.config != cfg.ekm:
        raise ValueError("initial map's EKM settings differ from the config's ekm section")
    ekm = new_ekm(cfg, method, seed) if initial is None else initial
    t = cfg.training
    pose_box: list = [world.start.xy]  # the robot's position, read when a checkpoint ends
    if t.checkpoints == "region":
        targets = uniform_targets(streams[STREAM_TARGETS], t.region)
    else:
        targets = around_targets(streams[STREAM_TARGETS], t.around_distance_m, pose_box,
                                 t.around_bearing_max_rad, math.radians(world.start.heading_deg))
    # zero_step "execute": a checkpoint's zero command is carried out (and trained) before
    # the next checkpoint, as the test's settle step does
    mission = TargetSequence(targets, t.step_cap, settle=t.zero_step == "execute",
                             start_xy=world.start.xy, keep_records=False,
                             reach_m=t.checkpoint_reach_m)
    meta = {"method": method, "seed": seed, "config": cfg.as_dict()}
    paths = []
    snaps = cfg.snapshot_steps()
    with Simulation(world, robot, streams[STREAM_SIM]) as sim, run_logger(logger_factory, sim) as logger:
        pose_box[0] = sim  # around_targets reads sim.x, sim.y lazily
        arch = Architecture(sim, ekm, cfg.architecture, mission, rng=streams[STREAM_EXPLORE],
                            train=True, exploration_units=t.exploration_noise_units,
                            train_target=t.train_target, v_definition=t.v_definition,
                            attributable_within_units=t.attributable_within_units,
                            logger=logger)
        bar = progress(t.steps, f"train {method} seed {seed}") if show_progress else None
        done = 0
        try:
            for target_step in snaps:
                if target_step > done:
                    arch.run(max_steps=target_step, stop_when_done=False)
                    if bar is not None:
                        bar.update(target_step - done)
                    done = target_step
                p = out_dir / f"snap_{target_step:06d}.npz"
                ekm.save(p, {**meta, "targets_done": mission.n_ended,
                               "moves_skipped": arch.moves_skipped})
                paths.append(p)
        finally:
            if bar is not None:
                bar.close()
    return paths


def evaluate(cfg: ExperimentConfig, ekm, test: TestConfig | None = None, seed: int = 0,
             logger_factory=None, avoidance=None) -> pd.DataFrame:
    """The fixed test: from the origin, the test targets in sequence, no learning.
    ``ekm``: an EKM, or any target-reaching module (hybridnav.architecture.TargetReaching);
    one with a ``reset()`` method has it called first (a new run from rest).
    ``avoidance``: the avoidance module (default: the robot's Braitenberg matrix).

    Returns one row per target: index, x, y, l_m, stopped, reason, final_error_m, steps,
    dist_min_m (list: closest approach during each step), dist_end_m (list), final_x_m,
    final_y_m (where the robot was when the target ended).
    """
    test = test or cfg.test
    robot, world = cfg.load_robot(), cfg.load_train_world()
    targets = test_targets(test)
    mission = TargetSequence(targets, test.step_cap, settle=True, start_xy=world.start.xy)
    sim_rng = seed_streams(test.seed + 7919 * seed)[STREAM_SIM]
    reset_module(ekm)
    with Simulation(world, robot, sim_rng) as sim, run_logger(logger_factory, sim) as logger:
        arch = Architecture(sim, ekm, cfg.architecture, mission, rng=np.random.default_rng(0),
                            train=False, logger=logger, avoidance=avoidance)
        arch.run(max_steps=test.n_targets * (test.step_cap + 2) + 2)
    return records_frame(mission.records)


def reset_module(module) -> None:
    """Call ``module.reset()`` if it has one: a stateful controller (a baseline that
    predicts its own wheel speeds) starts every run from rest."""
    reset = getattr(module, "reset", None)
    if callable(reset):
        reset()


def records_frame(records) -> pd.DataFrame:
    rows = [
        {
            "target": r.index, "x": r.x, "y": r.y, "l_m": r.l_m, "stopped": r.stopped,
            "reason": r.reason, "final_error_m": r.final_error_m, "steps": len(r.dist_min_m),
            "dist_min_m": list(map(float, r.dist_min_m)),
            "dist_end_m": list(map(float, r.dist_end_m)),
            "final_x_m": r.final_x_m, "final_y_m": r.final_y_m,
        }
        for r in records
    ]
    import pandas as pd

    return pd.DataFrame(rows)


def write_parquet(df: pd.DataFrame, path: str | Path) -> None:
    """Write atomically: a finished path is always a complete table."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    df.to_parquet(tmp, index=False)
    tmp.replace(path)


def finite(x: float) -> float | None:
    return x if math.isfinite(x) else None
