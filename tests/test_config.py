"""Bad robot and world files: each gets a one-line error naming the file and the key."""

from __future__ import annotations

import math
import subprocess
import textwrap
from pathlib import Path

import forked_cli
import pytest

from hybridnav.core.errors import ConfigError, UserError
from hybridnav.core.robot import load_robot
from hybridnav.core.world import load_world

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
ROOT = CONFIGS.parent

WORLD_OK = """\
name: t
bounds: [-0.5, -0.5, 0.5, 0.5]
walls:
  - {name: w, from: [-0.5, 0.0], to: [0.5, 0.0]}
"""


def write(tmp_path: Path, text: str, name: str = "bad.yaml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def message(loader, path: Path) -> str:
    with pytest.raises(ConfigError) as e:
        loader(path)
    msg = str(e.value)
    assert "\n" not in msg, msg
    assert msg.startswith(str(path)), msg
    assert isinstance(e.value, UserError) and e.value.exit_code == 2
    return msg


def test_shipped_configs_load():
    r = load_robot(CONFIGS / "robots" / "khepera.yaml")
    assert r.speed_limit_units == 20 and r.physics_dt_s == 0.016
    for w in ("free", "three_rooms"):
        assert load_world(CONFIGS / "worlds" / f"{w}.yaml").name == w


def test_world_ok_loads(tmp_path):
    w = load_world(write(tmp_path, WORLD_OK))
    assert w.walls[0].from_ == (-0.5, 0.0)


ROBOT_CASES = {
    "unknown key": ("mass_kgs: 0.07\n", ["mass_kgs", "unknown key", "allowed:", "mass_kg"]),
    "unknown nested key": ("ir: {range: 0.05}\n", ["ir.range", "unknown key", "range_m"]),
    "wrong type": ("mass_kg: heavy\n", ["mass_kg", "expected a number", "heavy"]),
    "wrong type int": ("speed_limit_units: 2.5\n", ["speed_limit_units", "expected an integer"]),
    "wrong choice": ("dynamics: tracks\n", ["dynamics", "not allowed", "'planar'", "'wheels'"]),
    "negative radius": ("body_radius_m: -0.01\n", ["body_radius_m", "out of range", "> 0"]),
    "out of range nested": ("ir: {noise: 1.5}\n", ["ir.noise", "out of range", "< 1"]),
    "NaN": ("mass_kg: .nan\n", ["mass_kg", "not a finite number"]),
    "infinite": ("accel_limit_m_s2: .inf\n", ["accel_limit_m_s2", "not a finite number"]),
    "bad motor response": ("motor_response: trapezoid\n", ["motor_response", "'first_order'"]),
    "negative time constant": ("motor_time_constant_s: -0.01\n", ["motor_time_constant_s", ">= 0"]),
    "bad matrix": ("avoidance_Z: [[1, 2], [3, 4]]\n", ["avoidance_Z", "8 weights"]),
    "axle wider than body": ("axle_length_m: 0.2\n", ["axle_length_m", "allowed"]),
    "sensor count mismatch": ("ir: {directions_deg: [0, 1]}\n", ["ir.directions_deg", "positions"]),
}


@pytest.mark.parametrize("case", sorted(ROBOT_CASES))
def test_bad_robot_file(tmp_path, case):
    text, words = ROBOT_CASES[case]
    msg = message(load_robot, write(tmp_path, text))
    for w in words:
        assert w in msg, (w, msg)


WORLD_CASES = {
    "unknown key": (WORLD_OK + "colour: red\n", ["colour", "unknown key", "allowed:", "walls"]),
    "unknown key in element": (
        "name: t\nbounds: [0, 0, 1, 1]\nwalls: [{name: w, from: [0, 0], to: [1, 0], hight: 2}]\n",
        ["walls[0].hight", "unknown key", "thickness_m"],
    ),
    "missing required key": ("name: t\n", ["bounds", "missing required key"]),
    "wrong type": ("name: t\nbounds: [0, 0, 1, one]\n", ["bounds[3]", "expected a number"]),
    "wrong length": ("name: t\nbounds: [0, 0, 1]\n", ["bounds", "a list of 4"]),
    "negative radius": (
        "name: t\nbounds: [0, 0, 1, 1]\ncylinders: [{name: c, center: [0.5, 0.5], radius_m: -0.1}]\n",
        ["cylinders[0].radius_m", "out of range"],
    ),
    "NaN": ("name: t\nbounds: [0, 0, 1, .nan]\n", ["bounds[3]", "not a finite number"]),
    "empty bounds": ("name: t\nbounds: [1, 0, 0, 1]\n", ["bounds", "xmin < xmax"]),
    "zero-length wall": (
        "name: t\nbounds: [0, 0, 1, 1]\nwalls: [{name: w, from: [0.2, 0.2], to: [0.2, 0.2]}]\n",
        ["walls[0]", "'w'", "zero length"],
    ),
    "door naming a missing wall": (
        WORLD_OK + "doors: [{name: d, wall: nope, from: [0, 0], to: [0.1, 0]}]\n",
        ["doors", "'d'", "'nope'", "does not exist", "allowed: w"],
    ),
    "door off its wall": (
        WORLD_OK + "doors: [{name: d, wall: w, from: [0, 0.1], to: [0.1, 0.1]}]\n",
        ["doors", "'d'", "does not lie on"],
    ),
    "goal outside bounds": (WORLD_OK + "goal: [2.0, 0.0]\n", ["goal", "outside the world bounds"]),
    "start outside bounds": (WORLD_OK + "start: {xy: [0, -3]}\n", ["start.xy", "outside"]),
    "enable a non-optional element": (WORLD_OK + "enable: [w]\n", ["enable", "'w'", "not an optional"]),
    "duplicate name": (
        WORLD_OK + "boxes: [{name: w, center: [0.2, 0.2], size: [0.1, 0.1]}]\n",
        ["'w'", "used twice"],
    ),
    "bad direction": (
        WORLD_OK + "moving_obstacles: [{name: m, center: [0, 0], radius_m: 0.1, direction: left}]\n",
        ["moving_obstacles[0].direction", "'ccw'", "'cw'"],
    ),
    "negative toggle time": (
        WORLD_OK + "doors: [{name: d, wall: w, from: [0, 0], to: [0.1, 0], toggle_at_s: -1}]\n",
        ["doors[0].toggle_at_s", "out of range"],
    ),
    "not YAML": ("name: t\nbounds: [0, 0, 1, 1\n", ["not valid YAML", "line"]),
    "top-level list": ("- name: t\n- bounds: [0, 0, 1, 1]\n", ["expected a mapping at the top level"]),
    "element not a mapping": ("name: t\nbounds: [0, 0, 1, 1]\nwalls: [w]\n", ["walls[0]", "expected a mapping"]),
}


@pytest.mark.parametrize("case", sorted(WORLD_CASES))
def test_bad_world_file(tmp_path, case):
    text, words = WORLD_CASES[case]
    msg = message(load_world, write(tmp_path, text))
    for w in words:
        assert w in msg, (w, msg)


@pytest.mark.parametrize("loader", [load_robot, load_world])
def test_missing_file(tmp_path, loader):
    msg = message(loader, tmp_path / "nope.yaml")
    assert "file not found" in msg


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return forked_cli.run(list(args), ROOT, timeout=120)


@pytest.mark.parametrize(
    "flag, text, words",
    [
        ("--world", "name: t\nbounds: [0, 0, 1, 1]\nwalls: [{name: w, from: [0, 0], to: [0, 0]}]\n",
         ["walls[0]", "zero length"]),
        ("--world", "- a\n- b\n", ["expected a mapping at the top level"]),
        ("--robot", "body_radius_m: -1\n", ["body_radius_m", "out of range"]),
        ("--robot", "whels: {}\n", ["whels", "unknown key"]),
    ],
)
def test_cli_bad_file_one_line_exit_2(tmp_path, flag, text, words):
    bad = write(tmp_path, text, "BAD.yaml")
    p = run_cli("bench", "sim", flag, str(bad), "--seconds", "1")
    assert p.returncode == 2, p.stderr
    lines = [ln for ln in p.stderr.splitlines() if not ln.startswith("pybullet build time")]
    assert len(lines) == 1, p.stderr
    assert "Traceback" not in p.stderr
    assert lines[0].startswith(f"hybridnav: error: {bad}")
    for w in words:
        assert w in lines[0]
    assert p.stdout == ""


def test_cli_missing_world_file(tmp_path):
    p = run_cli("bench", "sim", "--world", str(tmp_path / "nope.yaml"))
    assert p.returncode == 2
    assert p.stderr.strip().splitlines()[-1] == f"hybridnav: error: {tmp_path / 'nope.yaml'}: file not found"
    assert "Traceback" not in p.stderr


def _flat(d, prefix=""):
    """{"a": {"b": 1}} -> {"a.b": 1}: nested config keys as dotted paths."""
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _differing(a: dict, b: dict) -> set[str]:
    fa, fb = _flat(a), _flat(b)
    return {k for k in fa.keys() | fb.keys() if fa.get(k, "<missing>") != fb.get(k, "<missing>")}


def test_ci_config_differs_from_the_paper_config_only_in_size():
    """ci_small.yaml says it is the paper config, smaller: any other difference (a
    hyper-parameter left behind when paper.yaml changed) fails here."""
    from hybridnav.experiments.config import load_experiment

    paper = load_experiment(CONFIGS / "paper.yaml").as_dict()
    ci = load_experiment(CONFIGS / "ci_small.yaml").as_dict()
    size_keys = {"seeds", "scenario_methods", "scenario_variants", "training.steps",
                 "training.snapshot_every", "test.n_targets", "holdout.n_targets", "sweeps",
                 "baselines"}
    assert _differing(paper, ci) == size_keys


def test_paper_20seeds_is_the_paper_config_with_20_seeds():
    """configs/paper_20seeds.yaml runs the paper's DAG with 20 seeds: any other difference
    (a key of paper.yaml changed since) fails here; copy paper.yaml and change only seeds."""
    from hybridnav.experiments.config import load_experiment

    paper = load_experiment(CONFIGS / "paper.yaml").as_dict()
    twenty = load_experiment(CONFIGS / "paper_20seeds.yaml").as_dict()
    assert _differing(paper, twenty) == {"seeds"}
    assert twenty["seeds"] == list(range(20))


def test_position_mode_robot_differs_from_the_khepera_only_in_the_motor_response():
    """The study robot of the position-mode ramp (the project's first motor, DESIGN.md
    §10) must be the sourced Khepera with that ramp, and nothing else."""
    import yaml

    sourced = yaml.safe_load((CONFIGS / "robots" / "khepera.yaml").read_text())
    pm = yaml.safe_load((CONFIGS / "robots" / "khepera_position_mode.yaml").read_text())
    assert sourced["motor_response"] == "first_order" and "accel_limit_m_s2" not in sourced
    assert _differing(sourced, pm) == {"name", "motor_response", "accel_limit_m_s2"}
    assert pm["motor_response"] == "accel_limit" and pm["accel_limit_m_s2"] == 0.2
    load_robot(CONFIGS / "robots" / "khepera_position_mode.yaml")  # and it validates


def test_ideal_motor_robot_differs_from_the_khepera_only_in_the_motor():
    """The studies' ideal motor: the sourced Khepera with no lag and no wheel noise, and
    nothing else changed."""
    import yaml

    sourced = yaml.safe_load((CONFIGS / "robots" / "khepera.yaml").read_text())
    ideal = yaml.safe_load((CONFIGS / "robots" / "khepera_ideal_motor.yaml").read_text())
    assert _differing(sourced, ideal) == {"name", "motor_time_constant_s", "motion_noise"}
    robot = load_robot(CONFIGS / "robots" / "khepera_ideal_motor.yaml")
    # any command is reached within one physics step: the step's gain is 1, unclipped
    assert robot.motor_gains() == (1.0, math.inf)
    assert robot.motion_noise == 0.0


def test_robot_overrides_replace_robot_keys_and_are_validated(tmp_path):
    """An experiment can change one robot key without a copy of the file (studies and
    sweeps); a bad override is a one-line error naming robot_overrides and the key."""
    from hybridnav.experiments.config import load_experiment

    paper = CONFIGS / "paper.yaml"
    cfg = load_experiment(paper, {"robot_overrides": {"motion_noise": 0.05,
                                                      "motor_time_constant_s": 0.1}})
    robot = cfg.load_robot()
    assert (robot.motion_noise, robot.motor_time_constant_s) == (0.05, 0.1)
    assert robot.speed_limit_units == load_experiment(paper).load_robot().speed_limit_units
    with pytest.raises(ConfigError) as e:
        load_experiment(paper, {"robot_overrides": {"motion_noisy": 0.05}})
    msg = str(e.value)
    assert "robot_overrides" in msg and "motion_noisy" in msg and "unknown key" in msg
    assert "\n" not in msg
    with pytest.raises(ConfigError, match="motor_time_constant_s.*out of range"):
        load_experiment(paper, {"robot_overrides": {"motor_time_constant_s": -1}})


def test_class_defaults_are_the_shipped_values(tmp_path):
    """The rule of README "Configs and formats": every default of a config class is the
    value the shipped experiment runs with (configs/paper.yaml and the robot, worlds and
    sweeps file it names), so code that builds one without the config gets the paper run's.
    A value that is each robot's or world's own has no default, or (a world's arena keys)
    is set by every shipped world file."""
    import dataclasses
    import inspect

    import yaml

    from hybridnav.architecture import ArchitectureConfig, run_parameters
    from hybridnav.control.avoidance import Avoidance
    from hybridnav.control.baselines import Proportional
    from hybridnav.control.ekm import EKMConfig
    from hybridnav.core.config import to_dict
    from hybridnav.core.robot import RobotConfig
    from hybridnav.core.world import Door, MovingObstacle, Wall, WorldConfig
    from hybridnav.experiments.baselines import make_baseline
    from hybridnav.experiments.config import (
        ExperimentConfig,
        TestConfig,
        TrainingConfig,
        load_experiment,
    )
    from hybridnav.experiments.sweeps import load_sweeps

    cfg = load_experiment(CONFIGS / "paper.yaml")
    default = ExperimentConfig()
    assert default.as_dict() == cfg.as_dict()  # every key, the nested sections' included
    for cls, shipped in ((ArchitectureConfig, cfg.architecture), (EKMConfig, cfg.ekm),
                         (TrainingConfig, cfg.training), (TestConfig, cfg.test)):
        assert to_dict(cls()) == to_dict(shipped), cls.__name__
    assert (default.validation, default.holdout) == (cfg.validation, cfg.holdout)
    assert RobotConfig() == cfg.load_robot()  # ir and wheels with it

    # the sweeps file: what load_sweeps fills in is the shipped file's
    sweeps = load_sweeps(cfg.path(cfg.sweeps))
    bare = tmp_path / "sweeps.yaml"
    bare.write_text(yaml.safe_dump({"seeds": list(sweeps.seeds),
                                    "sweeps": {"b": {"keys": ["architecture.beta"], "values": [0.5]}}}))
    filled = load_sweeps(bare)
    assert (filled.methods, filled.overrides) == (sweeps.methods, sweeps.overrides)

    # a baseline's parameter that the run also holds defaults to the run's value
    run = run_parameters(cfg.architecture, cfg.load_robot())
    own = {n: p.default for n, p in inspect.signature(Proportional).parameters.items()
           if n in run and p.default is not inspect.Parameter.empty}
    assert own == {k: v for k, v in run.items() if k != "beta"}
    assert inspect.signature(Proportional).parameters["beta"].default is inspect.Parameter.empty
    assert vars(make_baseline(cfg, "proportional")[0]) == vars(Proportional(beta=run["beta"]))
    assert all(p.default is inspect.Parameter.empty  # the robot file's, per robot
               for p in list(inspect.signature(Avoidance).parameters.values()))

    # worlds: the format's element defaults are the scenario world's elements; the arena's
    # own keys (start, time limit) every shipped world sets for itself
    world = cfg.load_scenario_world()
    field = {f.name: f for cls in (WorldConfig, Wall, Door, MovingObstacle)
             for f in dataclasses.fields(cls) if f.default is not dataclasses.MISSING}
    assert world.wall_height_m == field["wall_height_m"].default
    assert {e.thickness_m for e in world.walls + world.doors} == {field["thickness_m"].default}
    assert {d.open for d in world.doors} == {Door.__dataclass_fields__["open"].default}
    assert [(m.speed_m_s, m.body_radius_m) for m in world.moving_obstacles] == [
        (field["speed_m_s"].default, cfg.load_robot().body_radius_m)]
    assert field["body_radius_m"].default == RobotConfig().body_radius_m
    for rel in (cfg.train_world, cfg.scenario_world):
        raw = yaml.safe_load(cfg.path(rel).read_text())
        assert {"start", "time_limit_s"} <= raw.keys(), rel
