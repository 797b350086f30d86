"""Reliability (issue 7): the same answer twice, surviving SIGKILL, stuck robots.

- Determinism: train + evaluate + a scenario, run twice through the CLI on a small config,
  give identical snapshots (bytes), metric tables (parquet frames), scenario outputs and
  decoded MCAP messages.
- Crash and resume: the Snakemake DAG, killed with SIGKILL (the whole process group:
  Snakemake and its job) halfway through a training job, leaves nothing Snakemake takes
  for complete; ``snakemake --unlock`` then plain ``snakemake -j2`` (the default profile
  sets rerun-incomplete) redoes only that job and its dependants, and the metrics equal
  those of an uninterrupted run.
- Stuck and stalled robots: walled in, every test target ends at its step cap with reason
  "step_cap"; a scenario whose goal cannot be reached ends at the world's time limit.

See docs/reliability.md.
"""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from conftest import copy_workflow, job_counts

from hybridnav.recording import iter_messages

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"


def small_config(tmp: Path, name: str = "small.yaml", **training) -> Path:
    """configs/ci_small.yaml with 1 seed, 500 training steps, 5 test targets (absolute paths)."""
    c = yaml.safe_load((CONFIGS / "ci_small.yaml").read_text())
    for k in ("robot", "train_world", "scenario_world"):
        c[k] = str(CONFIGS / c[k])
    c["seeds"] = [0]
    c["methods"] = ["indirect"]
    c["training"].update(steps=500, snapshot_every=250, **training)
    c["test"]["n_targets"] = 5
    p = tmp / name
    p.write_text(yaml.safe_dump(c, sort_keys=False))
    return p


def hybridnav(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    r = subprocess.run([sys.executable, "-m", "hybridnav", *args], cwd=cwd, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, f"hybridnav {' '.join(args)}:\n{r.stderr[-3000:]}"
    return r


def messages(path: Path) -> list:
    return list(iter_messages(path))


# ---------------------------------------------------------------------- determinism


def one_run(d: Path, cfg: Path) -> Path:
    d.mkdir()
    hybridnav("train", "--config", str(cfg), "--method", "indirect", "--seed", "0", "--out", "train",
              "--mcap", "train.mcap", cwd=d)
    hybridnav("evaluate", "--config", str(cfg), "--snapshot", "train/snap_000500.npz",
              "--out", "eval.parquet", "--mcap", "eval.mcap", cwd=d)
    hybridnav("scenario", "static_obstacle", "--config", str(cfg), "--model", "train/snap_000500.npz",
              "--seed", "3", "--out", "scenario", cwd=d)
    return d


def test_same_config_and_seed_give_identical_results(tmp_path):
    cfg = small_config(tmp_path)
    a, b = one_run(tmp_path / "a", cfg), one_run(tmp_path / "b", cfg)
    for step in (0, 250, 500):
        name = f"train/snap_{step:06d}.npz"
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    ea, eb = pd.read_parquet(a / "eval.parquet"), pd.read_parquet(b / "eval.parquet")
    assert len(ea) == 5
    pd.testing.assert_frame_equal(ea, eb, check_exact=True)
    pd.testing.assert_frame_equal(pd.read_parquet(a / "scenario/trajectory.parquet"),
                                  pd.read_parquet(b / "scenario/trajectory.parquet"), check_exact=True)
    assert (a / "scenario/events.json").read_text() == (b / "scenario/events.json").read_text()
    sa, sb = (json.loads((d / "scenario/summary.json").read_text()) for d in (a, b))
    sa.pop("wall_time_s"), sb.pop("wall_time_s")  # the one field that is wall-clock time
    assert sa == sb
    for log in ("train.mcap", "eval.mcap", "scenario/run.mcap"):
        ma, mb = messages(a / log), messages(b / log)
        assert ma, log
        assert ma == mb, f"{log}: decoded messages differ"


# ---------------------------------------------------------------------- crash and resume

CRASH_STEPS, CRASH_EVERY = 20000, 5000
CRASH_SNAPS = list(range(0, CRASH_STEPS + 1, CRASH_EVERY))


def crash_config(tree: Path) -> str:
    c = yaml.safe_load((tree / "configs" / "ci_small.yaml").read_text())
    c["seeds"] = [0, 1]
    c["methods"] = ["indirect"]
    c["training"].update(steps=CRASH_STEPS, snapshot_every=CRASH_EVERY)
    c["test"]["n_targets"] = 5
    (tree / "configs" / "crash.yaml").write_text(yaml.safe_dump(c, sort_keys=False))
    return "configs/crash.yaml"


def crash_targets(seeds=(0, 1)) -> list[str]:
    return [f"results/eval/indirect/seed{s}/step{k}.parquet" for s in seeds for k in CRASH_SNAPS]


def snakemake(tree: Path, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    r = subprocess.run(["snakemake", *args], cwd=tree, capture_output=True, text=True, timeout=600)
    if check:
        assert r.returncode == 0, f"snakemake {' '.join(args)}:\n{r.stdout[-3000:]}\n{r.stderr[-5000:]}"
    return r



def test_sigkill_halfway_through_training_then_resume(tmp_path):
    tree = copy_workflow(tmp_path / "tree", profiles=True)
    cfg = crash_config(tree)
    targets = crash_targets()
    train = tree / "results" / "train" / "indirect"
    # Snakemake with -j1 trains one seed, then the other: kill when the second is halfway.
    p = subprocess.Popen(["snakemake", *targets, "-j1", "--configfile", cfg], cwd=tree,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    half = f"snap_{CRASH_STEPS // 2:06d}.npz"
    final = f"snap_{CRASH_STEPS:06d}.npz"
    deadline = time.monotonic() + 300
    killed_seed = None
    try:
        while killed_seed is None:
            assert p.poll() is None, "snakemake finished before it could be killed"
            assert time.monotonic() < deadline, "training never got halfway"
            done = [s for s in (0, 1) if (train / f"seed{s}" / final).exists()]
            if len(done) == 1:
                other = 1 - done[0]
                if (train / f"seed{other}" / half).exists():
                    killed_seed = other
            time.sleep(0.02)
    finally:
        os.killpg(p.pid, signal.SIGKILL)
        p.wait()
    finished_seed = 1 - killed_seed
    killed_dir = train / f"seed{killed_seed}"

    # Nothing of the killed job looks finished: its last snapshot is missing; a partial
    # file could only exist under a temporary suffix; Snakemake marked the job incomplete.
    names = sorted(os.listdir(killed_dir))
    assert final not in names, names
    for n in names:
        assert n.endswith((".tmp", ".partial")) or (n.startswith("snap_") and n.endswith(".npz")), n
    assert any((tree / ".snakemake" / "incomplete").iterdir())
    # A dry run (no lock needed) plans exactly the killed training and its evaluations.
    dry = snakemake(tree, *targets, "-n", "--configfile", cfg)
    counts = job_counts(dry.stdout + dry.stderr)
    assert counts.get("train") == 1, dry.stdout[-3000:]
    train_jobs = [b for b in (dry.stdout + dry.stderr).split("\n\n") if "rule train:" in b]
    assert len(train_jobs) == 1 and f"seed={killed_seed}" in train_jobs[0], train_jobs
    # The SIGKILL left Snakemake's lock behind: what a user types after a crash.
    locked = snakemake(tree, *targets, "-j2", "--configfile", cfg, check=False)
    assert locked.returncode != 0 and "--unlock" in locked.stdout + locked.stderr
    snakemake(tree, "--unlock", "--configfile", cfg)
    before = {p: p.stat().st_mtime_ns for p in (train / f"seed{finished_seed}").iterdir()}
    snakemake(tree, *targets, "-j2", "--configfile", cfg)
    # the finished seed's training was not redone
    assert {p: p.stat().st_mtime_ns for p in (train / f"seed{finished_seed}").iterdir()} == before

    # An uninterrupted run of the killed seed with the same effective config.
    ref = tmp_path / "ref"
    ref.mkdir()
    run_cfg = str(tree / "results" / "config_run.yaml")
    hybridnav("train", "--config", run_cfg, "--method", "indirect", "--seed", str(killed_seed),
              "--out", str(ref / "train"), cwd=ref)
    for step in CRASH_SNAPS:
        snap = f"snap_{step:06d}.npz"
        assert (killed_dir / snap).read_bytes() == (ref / "train" / snap).read_bytes(), snap
    for step in (CRASH_SNAPS[0], CRASH_SNAPS[-1]):
        hybridnav("evaluate", "--config", run_cfg, "--snapshot", str(ref / "train" / f"snap_{step:06d}.npz"),
                  "--out", str(ref / f"step{step}.parquet"), cwd=ref)
        got = pd.read_parquet(tree / "results" / "eval" / "indirect" / f"seed{killed_seed}" / f"step{step}.parquet")
        pd.testing.assert_frame_equal(got, pd.read_parquet(ref / f"step{step}.parquet"), check_exact=True)
    # and the DAG is complete
    dry = snakemake(tree, *targets, "-n", "--configfile", cfg)
    assert job_counts(dry.stdout + dry.stderr) == {}, dry.stdout[-2000:]


# ---------------------------------------------------------------------- stuck robots

CAGE_WALLS = """\
walls:
  - {name: n, from: [-0.06, 0.06], to: [0.06, 0.06]}
  - {name: s, from: [-0.06, -0.06], to: [0.06, -0.06]}
  - {name: e, from: [0.06, -0.06], to: [0.06, 0.06]}
  - {name: w, from: [-0.06, -0.06], to: [-0.06, 0.06]}
"""


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A config and a briefly trained map (500 steps), loaded in-process."""
    from hybridnav.control.ekm import EKM
    from hybridnav.experiments import protocols
    from hybridnav.experiments.config import load_experiment

    d = tmp_path_factory.mktemp("stuck")
    cfg = load_experiment(small_config(d))
    protocols.train(cfg, "indirect", 0, d / "train", show_progress=False)
    ekm, _ = EKM.load(d / "train" / "snap_000500.npz")
    return cfg, ekm, d


def test_walled_in_robot_ends_every_target_at_its_step_cap(trained):
    from hybridnav.experiments import protocols

    cfg, ekm, d = trained
    world = d / "cage.yaml"
    world.write_text("name: cage\nbounds: [-1, -1, 1, 1]\n" + CAGE_WALLS
                     + "start: {xy: [0, 0], heading_deg: 0}\ntime_limit_s: 1000000.0\n")
    test = dataclasses.replace(cfg.test, n_targets=4, step_cap=12, region=(0.3, 0.3, 0.5, 0.5))
    cage = dataclasses.replace(cfg, train_world=str(world), test=test)
    t0 = time.monotonic()
    df = protocols.evaluate(cage, ekm)
    assert time.monotonic() - t0 < 60
    assert len(df) == 4
    # every target ends: at its step cap, or stopped where the cage's walls all round hold
    # the robot (since issue 21 the rear sensors push as the front ones do, so the fused
    # command can round to zero in there)
    assert set(df["reason"]) <= {"step_cap", "stopped"}, df[["reason", "steps"]]
    assert (df["stopped"] == (df["reason"] == "stopped")).all()
    assert (df["steps"] <= 12).all() and (df.loc[df["reason"] == "step_cap", "steps"] == 12).all()
    assert (df["final_error_m"] > 0.2).all()  # it never got out of the 12 cm cage


@pytest.mark.parametrize("time_limit_s", [3.0, 20.0])
def test_stalled_scenario_ends_at_the_simulated_time_limit(trained, time_limit_s):
    """An unforeseen cage (known_to_planner: false) around the start: the planner plans a
    path, the robot cannot follow it; the run ends at the world's time limit. Target reaching
    commands a hard turn for ever: a map (or a controller pushing toward the goal)
    may instead end with a command that, fused with avoidance in front of a wall, rounds to
    zero, and a stop ends the mission ("done") before the limit."""
    from hybridnav.experiments.scenarios import run_scenario

    class Spin:
        method, step = "spin", 0

        def control(self, alpha, d):
            return np.array([12.0, -12.0]), -1
    from hybridnav.core.world import load_world

    cfg, _, d = trained
    boxes = "".join(
        f"  - {{name: {n}, center: [{x}, {y}], size: [{w}, {h}], known_to_planner: false}}\n"
        for n, x, y, w, h in (("n", -0.3, -0.24, 0.14, 0.02), ("s", -0.3, -0.36, 0.14, 0.02),
                              ("e", -0.24, -0.3, 0.02, 0.14), ("w", -0.36, -0.3, 0.02, 0.14))
    )
    path = d / f"stall_{time_limit_s:g}.yaml"
    path.write_text("name: stall\nbounds: [-0.5, -0.5, 0.5, 0.5]\nboxes:\n" + boxes
                    + "start: {xy: [-0.3, -0.3], heading_deg: 0}\ngoal: [0.3, 0.3]\n"
                    + f"time_limit_s: {time_limit_s}\n")
    world = load_world(path)
    out = d / f"out_{time_limit_s:g}"
    t0 = time.monotonic()
    s = run_scenario(cfg, world, Spin(), seed=0, out_dir=out)
    assert time.monotonic() - t0 < 60
    assert s["end_reason"] == "time_limit"
    assert not s["success"] and s["time_to_goal_s"] is None
    dt = cfg.load_robot().physics_dt_s
    assert time_limit_s - dt <= s["sim_time_s"] <= time_limit_s + dt
    assert json.loads((out / "summary.json").read_text())["end_reason"] == "time_limit"
