"""The experiment config (configs/paper.yaml): what to run, with which parameters.

Paths inside (``robot``, ``train_world``, ``scenario_world``) are relative to the config
file's directory, so a config works from any working directory. Every default below is
configs/paper.yaml's value (tests/test_config.py holds them equal), so a section built
without the file is the paper run's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from hybridnav.architecture import ArchitectureConfig
from hybridnav.control.ekm import EKMConfig
from hybridnav.core.config import load_yaml, rng, to_dict
from hybridnav.core.errors import ConfigError
from hybridnav.core.robot import RobotConfig, load_robot
from hybridnav.core.world import WorldConfig, load_world

Region = tuple[float, float, float, float]  # xmin, ymin, xmax, ymax [m]


@dataclass(frozen=True)
class TrainingConfig:
    steps: int = field(default=100_000, metadata=rng(min=1))  # target-reaching steps
    snapshot_every: int = field(default=10_000, metadata=rng(min=1))
    region: Region = (-0.5, -0.5, 0.5, 0.5)  # training checkpoints uniform in here [m]
    # How training checkpoints are drawn: "region" (uniform in `region`) or "around_robot"
    # (at a bearing uniform in (-pi, pi] and a distance uniform in `around_distance_m` from
    # the robot's position when the previous checkpoint ends).
    checkpoints: Literal["region", "around_robot"] = "around_robot"
    around_distance_m: tuple[float, float] = (0.0, 0.5)
    # EKM+ phase 8 (benchmarks/studies/ekm_plus/README.md), not in the paper: an around_robot
    # checkpoint is drawn at a bearing uniform within +- this [rad] of the robot's heading
    # when it is drawn. pi (the default): uniform all round, in world and robot frame alike,
    # today's draw and bytes; smaller: checkpoints ahead, so the map learns forward arcs.
    around_bearing_max_rad: float = field(default=math.pi, metadata=rng(gt=0, max=math.pi, omit_default=True))
    step_cap: int = field(default=30, metadata=rng(min=1))  # steps before a checkpoint is dropped
    exploration_noise_units: float = field(default=0.0, metadata=rng(min=0))  # N(0, s²) added to c_p
    log_every: int = field(default=2, metadata=rng(min=0))  # MCAP decimation (0: no log)
    # What Eq. 8 (and the direct update) trains toward: the EKM's output c_p (the paper),
    # or the command the motors executed, divided by beta (c_p after rounding to speed
    # units and clipping at the motor limit: what actually produced v).
    train_target: Literal["c_p", "executed"] = "c_p"
    # The training input v of Eqs. 6-8. "displacement" (DESIGN.md §4): bearing and distance
    # of the robot's new position seen from its pose before the move. "input_difference"
    # (the paper's step 3 read literally): u_p - u'_p, the change of the checkpoint's
    # egocentric coordinates over the move (alpha wrapped to (-pi, pi]).
    v_definition: Literal["displacement", "input_difference"] = "displacement"
    # Not in the paper, which trains "at each time step": 0 trains on every move. > 0
    # trains on a move only if, when it started, each wheel's speed was within this many
    # speed units of the command sent to it. Otherwise the acceleration limit makes the
    # displacement more the previous speed's doing than the command's (coasting down from
    # speed, reversing), the ambiguity of docs/findings.md item 1, and the move is skipped.
    attributable_within_units: float = field(default=0.0, metadata=rng(min=0))
    # A training step whose command rounds to zero on both wheels ends its checkpoint.
    # "next_checkpoint": the next checkpoint's command replaces the zero in the same tick,
    # so a zero command is never executed, nor trained. "execute": the robot carries out
    # the zero step like any other move, Eqs. 6-8 train on it (the paper modifies the
    # weights "at each time step after the robot had made a move"), and the next
    # checkpoint follows at the next tick.
    zero_step: Literal["next_checkpoint", "execute"] = "execute"
    # > 0: a training checkpoint also ends once the robot has come within this distance
    # [m] of it (as §3.2 counts a checkpoint reached within 5 mm); 0: only a zero command
    # or the step cap ends it.
    checkpoint_reach_m: float = field(default=0.0, metadata=rng(min=0))


@dataclass(frozen=True)
class TestConfig:
    seed: int = field(default=20020715, metadata=rng(min=0))  # the one fixed test seed
    n_targets: int = field(default=50, metadata=rng(min=1))
    region: Region = (-0.5, -0.5, 0.5, 0.5)  # test targets uniform in here [m]
    step_cap: int = field(default=60, metadata=rng(min=1))  # steps before "not stopped"


@dataclass(frozen=True)
class ExperimentConfig:
    robot: str = "robots/khepera.yaml"
    # Keys of the robot file replaced for this experiment (e.g. {motion_noise: 0.0}): a
    # study or sweep of one robot parameter without a copy of the file. Validated as the
    # robot file's keys are.
    robot_overrides: dict[str, Any] = field(default_factory=dict)
    train_world: str = "worlds/free.yaml"
    scenario_world: str = "worlds/three_rooms.yaml"
    methods: list[Literal["indirect", "direct"]] = field(
        default_factory=lambda: ["indirect", "direct"], metadata=rng(min_len=1)
    )
    seeds: list[int] = field(default_factory=lambda: [0, 1, 2, 3, 4], metadata=rng(min_len=1, min=0))
    scenarios: list[str] = field(
        default_factory=lambda: ["static_obstacle", "moving_obstacle", "changed_environment"]
    )
    scenario_methods: list[Literal["indirect", "direct"]] = field(
        default_factory=lambda: ["indirect", "direct"]
    )
    scenario_variants: int = field(default=20, metadata=rng(min=0))
    # Baseline controllers run beside the EKMs by `snakemake baselines`
    # (hybridnav/experiments/baselines.py registers them).
    baselines: list[str] = field(
        default_factory=lambda: ["proportional", "oracle", "oracle_2step", "dwa"]
    )
    # The sweeps file of `snakemake sweeps` (relative to this file; configs/sweeps.yaml).
    sweeps: str = "sweeps.yaml"
    architecture: ArchitectureConfig = field(default_factory=ArchitectureConfig)
    ekm: EKMConfig = field(default_factory=EKMConfig)
    training: TrainingConfig = field(default_factory=TrainingConfig)
    test: TestConfig = field(default_factory=TestConfig)
    validation: TestConfig = field(default_factory=lambda: TestConfig(seed=777))
    # A third set of the same region, drawn with a seed of its own: the DAG tests every final
    # map on it too, only to check that the test's numbers are not the test set's luck. It
    # chooses nothing (issue 20).
    holdout: TestConfig = field(default_factory=lambda: TestConfig(seed=4711))
    epsilons_m: list[float] = field(
        default_factory=lambda: [0.002, 0.003, 0.005, 0.0075, 0.01, 0.015, 0.02, 0.025, 0.03, 0.04, 0.05],
        metadata=rng(min_len=1, gt=0),
    )
    base_dir: str = ""  # set by load_experiment: the config file's directory

    def validate(self, where: str) -> None:
        from hybridnav.experiments.baselines import BASELINES

        unknown = [b for b in self.baselines if b not in BASELINES]
        if unknown or len(set(self.baselines)) != len(self.baselines):
            raise ConfigError(f"{where}.baselines: {self.baselines} (allowed: distinct names "
                              f"among {', '.join(BASELINES)})")
        if len(set(self.seeds)) != len(self.seeds):
            raise ConfigError(f"{where}.seeds: seeds must be distinct, got {self.seeds}")
        if self.training.snapshot_every > self.training.steps:
            raise ConfigError(
                f"{where}.training.snapshot_every: {self.training.snapshot_every} exceeds "
                f"training.steps {self.training.steps}"
            )

    def path(self, rel: str) -> Path:
        p = Path(rel)
        return p if p.is_absolute() else Path(self.base_dir) / p

    def load_robot(self) -> RobotConfig:
        return load_robot(self.path(self.robot), self.robot_overrides)

    def c_star(self) -> float:
        """Eq. 5's c*, the bound of c_p [speed units]: beta c* is the robot's motor limit."""
        return self.load_robot().speed_limit_units / self.architecture.beta

    def load_train_world(self) -> WorldConfig:
        return load_world(self.path(self.train_world))

    def load_scenario_world(self) -> WorldConfig:
        return load_world(self.path(self.scenario_world))

    def snapshot_steps(self) -> list[int]:
        t = self.training
        return list(range(0, t.steps + 1, t.snapshot_every)) + (
            [t.steps] if t.steps % t.snapshot_every else []
        )

    def as_dict(self) -> dict[str, Any]:
        d = to_dict(self)
        d.pop("base_dir", None)
        return d

    def fingerprint(self) -> str:
        """A short hash of everything this config runs with: its keys (paths left out) and
        the contents of the robot (with its overrides) and world files they name. Two runs
        with equal fingerprints ran the same experiment (hybridnav check compares a run
        with the reference only then)."""
        import hashlib
        import json

        d = self.as_dict()
        for key in ("robot", "train_world", "scenario_world"):
            d.pop(key)
        d["training"].pop("log_every")  # what the training log keeps changes no result
        d["robot_file"] = to_dict(self.load_robot())
        d["train_world_file"] = to_dict(self.load_train_world())
        d["scenario_world_file"] = to_dict(self.load_scenario_world())
        text = json.dumps(d, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def load_experiment(path: str | Path, overrides: dict[str, Any] | None = None) -> ExperimentConfig:
    """Load and validate an experiment config (and the robot and world files it names)."""
    path = Path(path)
    cfg = load_yaml(ExperimentConfig, path, overrides)
    import dataclasses

    cfg = dataclasses.replace(cfg, base_dir=str(path.parent))
    for rel in (cfg.robot, cfg.train_world, cfg.scenario_world):
        if not cfg.path(rel).is_file():
            raise ConfigError(f"{path}: file {rel!r} not found (relative to {path.parent})")
    arch = cfg.architecture
    try:
        robot = cfg.load_robot()
    except ConfigError as e:
        if not cfg.robot_overrides:
            raise
        raise ConfigError(f"{path}: robot_overrides: {e}") from None
    cfg.load_train_world()
    cfg.load_scenario_world()
    for key in ("target_reaching_period_s", "avoidance_period_s"):
        ratio = getattr(arch, key) / robot.physics_dt_s
        if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            raise ConfigError(
                f"{path}: architecture.{key}: {getattr(arch, key)} is not a whole number of "
                f"physics steps of {robot.physics_dt_s} s"
            )
    if not math.isfinite(arch.beta) or arch.beta <= 0:
        raise ConfigError(f"{path}: architecture.beta: must be > 0 (target reaching needs a say)")
    return cfg
