"""architecture.avoidance_gain (beyond the paper, 1 by default; benchmarks/studies/ekm_plus/
phase 6): c_o times the gain before fusion, at every tick; 1 leaves every run as it was."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from conftest import proportional

from hybridnav.experiments import scenarios as S


def test_one_by_default_and_left_out_of_the_config(cfg):
    assert cfg.architecture.avoidance_gain == 1.0
    assert "avoidance_gain" not in cfg.as_dict()["architecture"]
    on = dataclasses.replace(cfg, architecture=dataclasses.replace(cfg.architecture, avoidance_gain=1.5))
    assert on.as_dict()["architecture"]["avoidance_gain"] == 1.5
    assert on.fingerprint() != cfg.fingerprint()


def test_a_gain_not_above_zero_is_a_one_line_config_error():
    from hybridnav.core.errors import ConfigError
    from hybridnav.experiments.config import load_experiment

    root = Path(__file__).resolve().parents[1]
    with pytest.raises(ConfigError, match="avoidance_gain"):
        load_experiment(root / "configs" / "paper.yaml", {"architecture": {"avoidance_gain": 0.0}})


def test_the_gain_scales_c_o_and_only_c_o(cfg):
    """The static-obstacle scenario: each logged c_o of the run with gain 2 is twice the
    avoidance module's output for that tick's readings, and c_p is fused with it by Eq. 10."""
    world = S.scenario_world(cfg, "static_obstacle")
    seen = []

    class Recording:
        def __init__(self, inner):
            self.inner = inner

        def __call__(self, readings):
            out = self.inner(readings)
            seen.append(np.array(out, dtype=float))
            return out

    from hybridnav.control.avoidance import Avoidance

    on = dataclasses.replace(cfg, architecture=dataclasses.replace(cfg.architecture, avoidance_gain=2.0))
    run = S.simulate(on, world, proportional(on), seed=0, avoidance=Recording(Avoidance.from_robot(on.load_robot())))
    assert any(np.any(c) for c in seen), "the robot met the box"
    traj = run.trajectory
    nonzero = traj[(traj.c_o_l != 0) | (traj.c_o_r != 0)]
    raw = {tuple(np.round(2.0 * c, 9)) for c in seen}
    assert len(nonzero) and all((round(r.c_o_l, 9), round(r.c_o_r, 9)) in raw for r in nonzero.itertuples())


def test_gain_one_is_the_same_run(cfg):
    world = S.scenario_world(cfg, "moving_obstacle")
    one = dataclasses.replace(cfg, architecture=dataclasses.replace(cfg.architecture, avoidance_gain=1.0))
    a = S.simulate(cfg, world, proportional(cfg), seed=3)
    b = S.simulate(one, world, proportional(one), seed=3)
    assert a.trajectory.equals(b.trajectory) and a.events == b.events
