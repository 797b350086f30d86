"""architecture.avoidance_gain (beyond the paper, 1 by default; benchmarks/studies/ekm_plus/
phase 6): c_o times the gain before fusion, at every tick; 1 leaves every run as it was."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import proportional

from hybridnav.experiments import scenarios as S


def test_the_gain_scales_c_o(cfg):
    """The static-obstacle scenario: each logged c_o of the run with gain 2 is twice an
    output of the avoidance module in that run."""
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


def test_a_gain_changes_a_run_that_meets_an_obstacle(cfg):
    """The moving-obstacle scenario: 1.5 drives another path than the paper's gain, so the
    key reaches the run; the target tests have no obstacle, c_o = 0, and would not move."""
    world = S.scenario_world(cfg, "moving_obstacle")
    on = dataclasses.replace(cfg, architecture=dataclasses.replace(cfg.architecture, avoidance_gain=1.5))
    a = S.simulate(cfg, world, proportional(cfg), seed=3)
    b = S.simulate(on, world, proportional(on), seed=3)
    assert not a.trajectory[["x", "y"]].equals(b.trajectory[["x", "y"]])


def test_the_reports_gain_table_reads_the_study_and_refuses_a_bad_one(tmp_path):
    from hybridnav.analysis.beyond_paper import _phase_tables
    from hybridnav.core.errors import DataError

    assert _phase_tables(tmp_path) == []  # the study has not run: no table
    (tmp_path / "avoidance_gain.csv").write_text(
        "gain,seed,scenario,variants,success\n1.0,10,static_obstacle,20,10\n1.5,10,static_obstacle,20,15\n")
    lines = _phase_tables(tmp_path)
    assert "| EKM+ | 1 | 0.50 | – | – |" in lines and "| EKM+ | 1.5 | 0.75 | – | – |" in lines
    (tmp_path / "avoidance_gain.csv").write_text("gain,seed,scenario,variants,success\nx,10,static_obstacle,20,y\n")
    with pytest.raises(DataError, match="not the avoidance-gain table"):
        _phase_tables(tmp_path)
