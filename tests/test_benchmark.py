"""The benchmark of generated worlds (issue 28): the generator (determinism, validation),
the difficulty metrics on hand-made worlds with known answers, the command line's bad
input, and the reduced DAG target end to end (configs/benchmark_ci.yaml)."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import subprocess
from pathlib import Path

import forked_cli
import numpy as np
import pytest
from conftest import copy_workflow

from hybridnav.analysis import world_metrics as WM
from hybridnav.core.world import Door, Pose2D, Wall, WorldConfig, load_world
from hybridnav.experiments import worldgen as G

ROOT = Path(__file__).resolve().parents[1]



@pytest.fixture(scope="module")
def robot(cfg):
    return cfg.load_robot()


def _box_walls(x0, y0, x1, y1, prefix="o"):
    return [Wall(f"{prefix}s", (x0, y0), (x1, y0)), Wall(f"{prefix}n", (x0, y1), (x1, y1)),
            Wall(f"{prefix}w", (x0, y0), (x0, y1)), Wall(f"{prefix}e", (x1, y0), (x1, y1))]


def corridor(**kw) -> WorldConfig:
    """A 1 m x 0.2 m corridor (walls 10 mm thick on its edges), start and goal on its axis."""
    return WorldConfig(name="corridor", bounds=(0.0, 0.0, 1.0, 0.2), walls=_box_walls(0, 0, 1, 0.2),
                       start=Pose2D((0.3, 0.1), 0.0), goal=(0.7, 0.1), **kw)


def two_rooms(gap: bool) -> WorldConfig:
    """Two 0.4 m x 0.4 m rooms; the wall between them has a 110 mm doorway, or none."""
    mid = ([Wall("mid_s", (0.0, -0.2), (0.0, -0.06)), Wall("mid_n", (0.0, 0.06), (0.0, 0.2))] if gap
           else [Wall("mid", (0.0, -0.2), (0.0, 0.2))])
    return WorldConfig(name="two", bounds=(-0.4, -0.2, 0.4, 0.2), walls=_box_walls(-0.4, -0.2, 0.4, 0.2) + mid,
                       start=Pose2D((-0.25, 0.0), 0.0), goal=(0.25, 0.0))


# ------------------------------------------------------------------ generation


def test_same_seed_same_bytes_and_one_stream_per_world(tmp_path, robot):
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    G.generate(3, 7, a, robot, 0.005)
    G.generate(3, 7, b, robot, 0.005)
    names = sorted(p.name for p in a.iterdir())
    assert names == sorted(p.name for p in b.iterdir())
    assert len([n for n in names if n.endswith(".yaml")]) == 3 and "suite.csv" in names
    for n in names:
        assert (a / n).read_bytes() == (b / n).read_bytes(), n
    G.generate(1, 8, c, robot, 0.005)  # another seed: another world
    assert (c / "world_000.yaml").read_bytes() != (a / "world_000.yaml").read_bytes()
    # world i comes from its own stream: the same whatever the count
    w1, _ = G.generate_one(7, 1, robot, 0.005)
    assert G.world_yaml(w1) in (a / "world_001.yaml").read_text()


def test_generated_worlds_load_validate_and_carry_their_metrics(tmp_path, robot):
    G.generate(4, 11, tmp_path, robot, 0.005)
    rows = list(csv.DictReader((tmp_path / "suite.csv").open()))
    assert [int(r["difficulty_rank"]) for r in rows] == [1, 2, 3, 4]
    assert [float(r["difficulty"]) for r in rows] == sorted(float(r["difficulty"]) for r in rows)
    for r in rows:
        w = load_world(tmp_path / f"{r['world']}.yaml")
        assert G.validate(w, robot, 0.005) == []
        m = json.loads((tmp_path / f"{r['world']}.metrics.json").read_text())
        assert 2 <= m["rooms"] <= 5 and m["layout"] in ("row", "L", "grid")
        lo, hi = G.FAMILY["doorway_width_m"]
        assert lo - 1e-3 <= m["narrowest_doorway_m"] <= hi + 1e-3
        assert m["optimal_path_m"] >= m["straight_m"] - 1e-6
        assert w.time_limit_s == G.time_limit_s(m["optimal_path_m"])
        assert all(not b.known_to_planner for b in w.boxes)


def test_validation_rejects_a_world_without_a_path(robot):
    assert G.validate(two_rooms(gap=True), robot, 0.005) == []
    problems = G.validate(two_rooms(gap=False), robot, 0.005)
    assert problems and "unreachable" in problems[0]
    # a door that closes with no other way round: no path with the doors as they end up
    shut = dataclasses.replace(two_rooms(gap=True), doors=[
        Door("d", "mid_s", (0.0, -0.06), (0.0, 0.06), open=True, toggle_at_s=3.0)])
    assert G.end_closed(shut) == {"d"}
    problems = G.validate(shut, robot, 0.005)
    assert problems and "unreachable" in problems[0] and "d" in problems[0]


def test_a_world_with_no_path_is_redrawn_never_kept(monkeypatch, robot):
    real = G.draw
    calls = []

    def draw(rng, robot_, reach, name):
        calls.append(name)
        w, info = real(rng, robot_, reach, name)
        if len(calls) == 1:  # the first draw: its doorways walled up
            return dataclasses.replace(two_rooms(gap=False), name=name), info
        return w, info

    monkeypatch.setattr(G, "draw", draw)
    w, m = G.generate_one(0, 0, robot, 0.005)
    assert len(calls) == 2 and m["draws"] == 2 and m["rejected"] == {"planner": 1}
    assert G.validate(w, robot, 0.005) == []


# ------------------------------------------------------------------ metrics


def test_metrics_of_a_straight_corridor(robot):
    m = WM.world_metrics(corridor(), robot)
    res = WM.RESOLUTION_M
    inner = 0.2 - 0.01  # between the wall faces
    assert m["optimal_path_m"] == pytest.approx(0.4, abs=1e-6)
    assert m["tortuosity"] == pytest.approx(1.0, abs=1e-6)
    assert m["dco_m"] == pytest.approx(inner / 2, abs=res)
    assert m["characteristic_dimension_m"] == pytest.approx(inner, abs=2 * res)
    # 16 rays within 148 mm: the 45-135 deg ones meet a wall on either side, the others do not
    assert m["dispersion"] == pytest.approx(4.0)
    # 8 rays: along the axis 0.99 m together, across 2 x 0.095 m, diagonals 4 x 0.134 m
    expect = (0.99 + inner + 4 * math.sqrt(2) * inner / 2) / 8
    assert m["visibility_m"] == pytest.approx(expect, abs=2 * res)
    assert m["narrowest_doorway_m"] is None and m["unknown_obstacles"] == 0 and m["movers"] == 0
    assert m["optimal_time_s"] == pytest.approx(0.4 / robot.v_max_m_s, rel=1e-5)


def test_metrics_of_two_rooms_with_a_doorway(robot):
    w = two_rooms(gap=True)
    m = WM.world_metrics(w, robot)
    assert m["narrowest_doorway_m"] == pytest.approx(0.11)  # 120 mm between the centre lines
    assert m["narrowest_on_path_m"] == pytest.approx(0.11, abs=2 * WM.RESOLUTION_M)
    assert m["optimal_path_m"] == pytest.approx(0.5, abs=1e-6)  # straight through the doorway
    assert m["planner_path_m"] >= m["optimal_path_m"] - 1e-6


def test_difficulty_rank_orders_by_the_oriented_metrics():
    base = {k: 1.0 for k, _ in WM.DIFFICULTY_PARTS}
    easy = {**base, "world": "a", "dco_m": 0.2, "movers": 0}
    hard = {**base, "world": "b", "dco_m": 0.05, "movers": 2}
    out = WM.rank([hard, easy])
    assert [r["world"] for r in out] == ["a", "b"] and [r["difficulty_rank"] for r in out] == [1, 2]
    assert out[0]["difficulty"] < out[1]["difficulty"]
    # a metric a world lacks (a world without doorways) counts as the middle, neither end
    none = {**base, "world": "c", "dco_m": 0.1, "movers": 1, "narrowest_doorway_m": None}
    three = {r["world"]: r for r in WM.rank([hard, easy, none])}
    assert three["c"]["difficulty"] == pytest.approx(0.5)


def test_the_score_is_barn_style():
    from hybridnav.analysis.benchmark import score

    assert score(False, 10.0, 5.0) == 0.0
    assert score(True, 9.0, 5.0) == 1.0            # within 2 OT
    assert score(True, 20.0, 5.0) == pytest.approx(0.5)
    assert score(True, 100.0, 5.0) == pytest.approx(0.25)  # clipped at 8 OT


# ------------------------------------------------------------------ command line


@pytest.mark.parametrize("argv, says", [
    (["generate", "--count", "0", "--seed", "0"], "--count: 0"),
    (["generate", "--count", "2", "--seed", "-1"], "--seed: -1"),
    (["run", "--suite", "nowhere", "--baseline", "proportional"], "suite directory not found"),
    (["run", "--suite", "SUITE", "--baseline", "nosuch"], "unknown baseline"),
    (["run", "--suite", "SUITE", "--baseline", "proportional", "--shard", "3/2"], "--shard"),
    (["leaderboard", "--suite", "SUITE", "--runs", "nowhere", "--controllers", "proportional"],
     "run not found"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, robot, argv, says):
    suite = tmp_path / "suite"
    if "SUITE" in argv:
        G.generate(1, 0, suite, robot, 0.005)
    argv = [str(suite) if a == "SUITE" else a for a in argv]
    r = forked_cli.run(["worlds", *argv, "--out", str(tmp_path / "out")], ROOT)
    assert r.returncode == 2, r.stderr
    lines = [x for x in r.stderr.splitlines() if x.strip() and not x.startswith("pybullet build")]
    assert len(lines) == 1 and lines[0].startswith("hybridnav: error:") and says in lines[0], r.stderr


# ------------------------------------------------------------------ the DAG target, reduced


def test_the_ci_benchmark_end_to_end(tmp_path):
    """`benchmark`'s outputs on configs/benchmark_ci.yaml (3 worlds, every controller, runs
    capped at 20 s) and configs/ci_small.yaml (its EKMs trained for 3000 steps)."""
    wd = copy_workflow(tmp_path / "wf", reference=True)
    targets = ["results/benchmark/leaderboard.csv", "results/benchmark/benchmark_success.png"]
    r = subprocess.run(["snakemake", "-j2", *targets, "--configfile", "configs/ci_small.yaml",
                        "--config", "benchmark=configs/benchmark_ci.yaml"],
                       cwd=wd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-4000:]
    B = wd / "results/benchmark"
    board = list(csv.DictReader((B / "leaderboard.csv").open()))
    assert sorted(b["controller"] for b in board) == ["direct", "dwa", "indirect", "oracle", "proportional"]
    assert all(int(b["worlds"]) == 3 for b in board)
    runs = list(csv.DictReader((B / "runs.csv").open()))
    assert len(runs) == 15
    for row in runs:  # every failure has its cause, counted on the leaderboard
        assert (row["success"] == "True") == (row["failure"] == ""), row
    for b in board:
        counted = sum(int(x.rsplit(" ", 1)[1]) for x in b["failures"].split("; ") if x)
        mine = [x for x in runs if x["controller"] == b["controller"]]
        assert counted == sum(x["success"] != "True" for x in mine)
        assert float(b["success"]) == pytest.approx(np.mean([x["success"] == "True" for x in mine]))
    # every run draws with `hybridnav plot`, its failure cause with it
    failed = next((x for x in runs if x["success"] != "True"), runs[0])
    run_dir = B / "runs" / failed["controller"] / failed["world"]
    p = forked_cli.run(["plot", str(run_dir), "--config", "configs/ci_small.yaml"], wd)
    assert p.returncode == 0, p.stderr
    plotted = json.loads((run_dir / "plot.json").read_text())
    assert plotted.get("failure") == (failed["failure"] or None)
    from hybridnav.analysis.benchmark import benchmark_section

    text = benchmark_section(B, wd / "results/REPORT.md")
    assert "## The benchmark" in text and "proportional" in text and "benchmark_success.png" in text


def test_the_benchmarks_architecture_keys_reach_every_controllers_run_config(tmp_path):
    """configs/benchmark.yaml `architecture` (here horizontal_doorways) is laid over each
    controller's run config by benchmark_config, and every benchmark_run reads that file;
    without the key the runs read the experiment's run config, as before."""
    wd = copy_workflow(tmp_path / "wf", reference=True)
    spec = (ROOT / "configs/benchmark_ci.yaml").read_text()
    # a small float too: JSON would write 1e-05, which YAML reads back as a string
    (wd / "configs/bench_arch.yaml").write_text(
        spec + "architecture: {horizontal_doorways: true, map_unknown_margin_m: 0.00001}\n")
    target = ["results/benchmark/leaderboard.csv", "--configfile", "configs/ci_small.yaml"]

    def dry(spec_file):
        r = subprocess.run(["snakemake", "-n", "-p", *target, "--config", f"benchmark={spec_file}"],
                           cwd=wd, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr[-3000:]
        return r.stdout + r.stderr

    with_keys = dry("configs/bench_arch.yaml")
    runs = [ln for ln in with_keys.splitlines() if ln.startswith("Shell command: hybridnav worlds run")]
    assert len(runs) == 5 and all("--config results/benchmark/config_faithful.yaml" in ln for ln in runs)
    sets = "--set architecture.horizontal_doorways=true --set architecture.map_unknown_margin_m=1.0e-05"
    assert (f"hybridnav sweep config --base results/config_run.yaml {sets} "
            "--out results/benchmark/config_faithful.yaml") in with_keys
    made = forked_cli.run(["sweep", "config", "--base", "configs/ci_small.yaml", *sets.split(),
                           "--out", str(tmp_path / "point.yaml")], ROOT)
    assert made.returncode == 0, made.stderr
    from hybridnav.experiments.config import load_experiment

    arch = load_experiment(tmp_path / "point.yaml").architecture
    assert arch.horizontal_doorways is True and arch.map_unknown_margin_m == 1e-05
    plain = dry("configs/benchmark_ci.yaml")
    assert "benchmark_config" not in plain and "config_faithful" not in plain
    assert sum(ln.startswith("Shell command: hybridnav worlds run --config results/config_run.yaml ")
               for ln in plain.splitlines()) == 5
