"""`hybridnav plot DIR`: a picture of any scenario run (any world file) or evaluation, the
same bytes on a rerun, and the usual one-line error for a bad directory."""

from __future__ import annotations

import dataclasses
import json
import subprocess
from pathlib import Path

import forked_cli
import pytest
from conftest import proportional

from hybridnav.core.world import load_world
from hybridnav.experiments import protocols
from hybridnav.experiments import scenarios as S

ROOT = Path(__file__).resolve().parents[1]



def _plot(d: Path, *extra: str) -> subprocess.CompletedProcess:
    return forked_cli.run(["plot", str(d), "--config", str(ROOT / "configs" / "paper.yaml"), *extra])


def _errors(r) -> list[str]:
    return [ln for ln in r.stderr.splitlines() if not ln.startswith("pybullet build time")]


def test_a_hand_written_world_run_gets_its_picture(cfg, tmp_path):
    """configs/worlds/custom_example.yaml, run with the proportional controller: the plot
    draws that world (from the run's summary, not the config's), its path and footprints."""
    world = load_world(ROOT / "configs" / "worlds" / "custom_example.yaml")
    world = dataclasses.replace(world, time_limit_s=min(world.time_limit_s, 40.0))
    run = tmp_path / "custom"
    S.run_scenario(cfg, world, proportional(cfg), seed=0, out_dir=run, mcap=False)
    r = _plot(run)
    assert r.returncode == 0, r.stderr
    for ext in ("png", "pdf", "json"):
        assert (run / f"plot.{ext}").stat().st_size > 0
    numbers = json.loads((run / "plot.json").read_text())
    assert numbers["kind"] == "scenario" and numbers["world_name"] == world.name
    assert len(numbers["world"]["walls"]) == len(world.walls)
    assert len(numbers["outlines"]["t_s"]) >= 2
    png, pdf = (run / "plot.png").read_bytes(), (run / "plot.pdf").read_bytes()
    assert _plot(run).returncode == 0
    assert (run / "plot.png").read_bytes() == png and (run / "plot.pdf").read_bytes() == pdf


def test_a_scenario_variant_is_drawn_as_it_was_run(cfg, tmp_path):
    """A variant's shifted box is in its summary's run_setup, and the plot draws it there."""
    world = S.scenario_world(cfg, "static_obstacle")
    (w, params, noise) = next(S.variant_worlds(world, S.get_scenario("static_obstacle").sample, 1, 7))
    w = dataclasses.replace(w, time_limit_s=4.0)
    run = tmp_path / "v"
    S.run_scenario(cfg, w, proportional(cfg), seed=noise, out_dir=run, mcap=False, name="static_obstacle")
    assert _plot(run).returncode == 0
    numbers = json.loads((run / "plot.json").read_text())
    box = next(b for b in numbers["world"]["boxes"] if b["name"] == "static_box")
    assert box["center"][0] == pytest.approx(0.0 + params["box_dx_m"], abs=1e-9)


def test_an_evaluation_gets_its_picture(cfg, tmp_path):
    test = dataclasses.replace(cfg.test, n_targets=4)
    df = protocols.evaluate(cfg, proportional(cfg), test)
    d = tmp_path / "eval"
    protocols.write_parquet(df, d / "test.parquet")
    r = _plot(d)
    assert r.returncode == 0, r.stderr
    numbers = json.loads((d / "plot.json").read_text())
    assert numbers["kind"] == "evaluation" and len(numbers["targets"]["x"]) == 4
    assert numbers["path_source"] == "target ends (no log)"  # no MCAP beside it
    assert numbers["ends"]["x"][0] == pytest.approx(df["final_x_m"][0], abs=1e-9)


def test_a_bad_directory_is_a_one_line_error(tmp_path):
    r = _plot(tmp_path / "nope")
    assert r.returncode == 2 and _errors(r) == [
        f"hybridnav: error: {tmp_path / 'nope'}: not a directory (expected a scenario run or an evaluation directory)"]
    empty = tmp_path / "empty"
    empty.mkdir()
    r = _plot(empty)
    assert r.returncode == 2 and len(_errors(r)) == 1 and "neither a scenario run" in r.stderr
    (empty / "a.parquet").write_text("x")
    (empty / "b.parquet").write_text("x")
    r = _plot(empty)
    assert r.returncode == 2 and "--eval" in r.stderr
    r = _plot(empty, "--eval", "a.parquet")
    assert r.returncode == 2 and len(_errors(r)) == 1 and "not a readable parquet" in r.stderr
    assert not (empty / "plot.png").exists()


class _Stop:
    """A target-reaching module that never moves the robot: it gives up every checkpoint."""

    method, step = "stop", 0

    def control(self, alpha, d):
        import numpy as np

        return np.zeros(2), -1


def test_a_failed_variant_shows_why_it_failed(cfg, tmp_path):
    """Contact: with avoidance off, the proportional controller drives into the unforeseen
    box; the plot marks where it touched it (on the box's surface) and plot.json, like
    summary.json, names the failure. A module that never moves gives its checkpoints up:
    the plot marks the one given up and how far short."""
    import numpy as np

    from hybridnav.control.avoidance import Avoidance

    world = dataclasses.replace(S.scenario_world(cfg, "static_obstacle"), time_limit_s=20.0)
    run = tmp_path / "contact"
    off = Avoidance(np.zeros((2, 8)), 1023.0, 6.0)
    s = S.run_scenario(cfg, world, proportional(cfg), seed=0, out_dir=run, mcap=False,
                       name="static_obstacle", avoidance=off)
    assert s["failure"] == "contact" and s["failure_causes"][0]["body"] == "static_box"
    assert _plot(run).returncode == 0
    numbers = json.loads((run / "plot.json").read_text())
    assert numbers["failure"] == "contact"
    c = numbers["failure_causes"][0]
    box = next(b for b in world.boxes if b.name == "static_box")
    sx, sy = c["surface"]  # on the box's outline, where the robot touched it
    assert max(abs(sx - box.center[0]), abs(sy - box.center[1])) == pytest.approx(0.02, abs=1e-6)
    assert numbers["outcome"].startswith("outcome: failed, contact: contact with static_box")

    run = tmp_path / "stop"
    s = S.run_scenario(cfg, world, _Stop(), seed=0, out_dir=run, mcap=False, name="static_obstacle")
    assert s["failure"] == "gave_up_checkpoint"
    assert _plot(run).returncode == 0
    numbers = json.loads((run / "plot.json").read_text())
    given = [c for c in numbers["failure_causes"] if c["kind"] == "gave_up_checkpoint"]
    assert given[0]["index"] == 0 and given[0]["checkpoint"] == pytest.approx(s["checkpoints"][0])
    assert given[0]["closest_m"] == pytest.approx(s["checkpoint_distances_m"][0])
