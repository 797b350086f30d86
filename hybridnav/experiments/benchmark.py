"""The benchmark's runs (issue 28): one controller on a generated suite of worlds.

:func:`run_suite` runs one controller (a baseline of :mod:`hybridnav.experiments.baselines`
or an EKM snapshot) on the worlds of a suite (``hybridnav worlds generate``), or on one
shard of them, in one process, each world once with its own noise seed
(:func:`noise_seed`: the same for every controller, so that the controllers meet the same
noise on the same world). Each run is the scenario runner's
(:func:`hybridnav.experiments.scenarios.run_scenario`) with the at-fault success rule, into
``out/<world>/`` (summary.json with its ``failure`` and ``failure_causes``,
trajectory.parquet, events.json and a lean run.mcap, as a scenario variant's), so that
``hybridnav plot out/<world>`` draws it with its failure cause. ``out/shard<k>.json``
lists the shard's worlds with their outcome, last.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from hybridnav.core.errors import UserError
from hybridnav.core.world import load_world


def suite_worlds(suite: str | Path) -> list[Path]:
    """The world files of a suite directory, in generation order."""
    d = Path(suite)
    if not d.is_dir():
        raise UserError(f"{d}: suite directory not found (hybridnav worlds generate --out DIR)")
    files = sorted(p for p in d.glob("world_*.yaml"))
    if not files:
        raise UserError(f"{d}: no world_*.yaml in it (hybridnav worlds generate --out DIR)")
    return files


def shard_of(files: list, shard: str | None) -> tuple[int, int, list]:
    """(k, K, the files of shard k of K): every K-th file from the k-th (``"k/K"``, 0-based;
    None: the whole suite, 0/1)."""
    if shard is None:
        return 0, 1, list(files)
    try:
        k, n = (int(v) for v in str(shard).split("/"))
    except ValueError:
        raise UserError(f"--shard {shard!r} (allowed: k/K with 0 <= k < K)") from None
    if not (n >= 1 and 0 <= k < n):
        raise UserError(f"--shard {shard!r} (allowed: k/K with 0 <= k < K)")
    return k, n, list(files[k::n])


def noise_seed(seed: int, index: int) -> int:
    """The noise seed of world ``index`` for benchmark noise seed ``seed``."""
    return int(np.random.default_rng([int(seed), int(index)]).integers(0, 2**31 - 1))


def run_suite(cfg, files: list[Path], module, avoidance, out: str | Path, *, controller: str,
              seed: int = 0, max_time_s: float | None = None, mcap: bool = True,
              shard: tuple[int, int] = (0, 1), progress=None) -> dict[str, Any]:
    """Run ``module`` (with ``avoidance``, None: the robot's Braitenberg matrix) on each
    world file of ``files``; ``max_time_s`` caps every world's time limit. Writes
    ``out/<world>/`` per world and ``out/shard<k>.json``; returns that record."""
    import dataclasses

    from hybridnav.experiments.logging import scenario_logger_factory
    from hybridnav.experiments.scenarios import run_scenario, write_json

    if max_time_s is not None and not max_time_s > 0:
        raise UserError(f"--max-time {max_time_s} (allowed: > 0)")
    out = Path(out)
    rows = []
    for f in files:
        world = load_world(f)
        index = int(f.stem.rsplit("_", 1)[-1])
        if max_time_s is not None and world.time_limit_s > max_time_s:
            world = dataclasses.replace(world, time_limit_s=float(max_time_s))
        s_noise = noise_seed(seed, index)
        wdir = out / world.name
        factory = None
        if mcap:
            wdir.mkdir(parents=True, exist_ok=True)
            factory = scenario_logger_factory(wdir / "run.mcap", cfg, world, world.name, s_noise,
                                              variant=index)
        t0 = time.perf_counter()
        s = run_scenario(cfg, world, module, seed=s_noise, out_dir=wdir, name=world.name, mcap=False,
                         avoidance=avoidance, logger_factory=factory)
        row = {"world": world.name, "success": bool(s["success"]), "failure": s.get("failure"),
               "contacts": s["contacts"], "contacts_at_fault": s["contacts_at_fault"],
               "time_to_goal_s": s["time_to_goal_s"], "path_length_m": s["path_length_m"],
               "sim_time_s": s["sim_time_s"], "wall_s": round(time.perf_counter() - t0, 3)}
        rows.append(row)
        if progress is not None:
            progress(row)
    k, n = shard
    record = {"controller": controller, "shard": k, "shards": n, "seed": int(seed),
              "max_time_s": max_time_s, "runs": rows}
    write_json(record, out / f"shard{k}.json")
    return record
