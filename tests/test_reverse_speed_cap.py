"""architecture.reverse_speed_cap_units (beyond the paper, 0 by default; benchmarks/studies/
ekm_plus/ phase 7): in operation, a fused command's backward speed is limited by scaling the
command uniformly; 0 leaves every run as it was, and training is never touched."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import proportional

from hybridnav.experiments import scenarios as S


def _with(cfg, cap):
    return dataclasses.replace(cfg, architecture=dataclasses.replace(cfg.architecture, reverse_speed_cap_units=cap))


def test_the_cap_limits_backward_speed_and_keeps_the_wheel_ratio(cfg):
    """The moving-obstacle scenario backs away from the circler at 3 units (the paper's
    fusion); with a cap of 1 no command is sent backward faster than 1 unit (and the
    half-unit of rounding), and each capped command is the uncapped fusion of its c_p and
    c_o scaled by one factor, then rounded as every command is."""
    from hybridnav.core.kinematics import quantize_command

    world = S.scenario_world(cfg, "moving_obstacle")
    free = S.simulate(cfg, world, proportional(cfg), seed=0).trajectory
    assert ((free.c_l + free.c_r) / 2).min() < -1.5  # the test can fail: it does back away
    on = _with(cfg, 1.0)
    t = S.simulate(on, world, proportional(on), seed=0).trajectory  # c_l, c_r: the integer commands
    assert (-(t.c_l + t.c_r) / 2).max() <= 1.5
    beta = cfg.architecture.beta
    fused = np.c_[beta * t.c_p_l + (1 - beta) * t.c_o_l, beta * t.c_p_r + (1 - beta) * t.c_o_r]
    back = -(fused[:, 0] + fused[:, 1]) / 2
    capped = back > 1.0 + 1e-9
    assert capped.any()
    lim = on.load_robot().speed_limit_units
    want = [(quantize_command(l / b, lim), quantize_command(r / b, lim)) for (l, r), b in zip(fused[capped], back[capped], strict=True)]
    assert [tuple(v) for v in t.loc[capped, ["c_l", "c_r"]].to_numpy().tolist()] == want
    # and every other command, forward or backward within the cap, is the fusion as it was
    rest = [(quantize_command(l, lim), quantize_command(r, lim)) for l, r in fused[~capped]]
    assert [tuple(v) for v in t.loc[~capped, ["c_l", "c_r"]].to_numpy().tolist()] == rest


def test_training_is_not_touched(cfg):
    """A short training run gives the same map with and without the cap."""
    from tempfile import TemporaryDirectory

    from hybridnav.control.ekm import EKM
    from hybridnav.experiments import protocols

    short = dataclasses.replace(cfg, training=dataclasses.replace(cfg.training, steps=300, snapshot_every=300, log_every=0))
    maps = []
    for c in (short, _with(short, 1.0)):
        with TemporaryDirectory() as tmp:
            paths = protocols.train(c, "indirect", 0, tmp, show_progress=False)
            maps.append(EKM.load(paths[-1])[0])
    a, b = maps
    np.testing.assert_array_equal(a.w, b.w)
    np.testing.assert_array_equal(a.M, b.M)


def test_the_reports_cap_table_joins_the_targets_and_refuses_a_bad_one(tmp_path):
    from hybridnav.analysis.beyond_paper import _phase_tables
    from hybridnav.core.errors import DataError

    (tmp_path / "reverse_cap.csv").write_text(
        "cap,seed,scenario,variants,success\n0.0,10,static_obstacle,20,14\n4.0,10,static_obstacle,20,8\n")
    lines = _phase_tables(tmp_path)
    assert "| EKM+ | 4 | 0.40 | – | – |" in lines  # no targets table: the scenarios only
    (tmp_path / "reverse_cap_targets.csv").write_text(
        "cap,seed,E_mm,stopped,P10,T10,far_end_mm\n0.0,10,1.5,1.0,1.0,9.0,4\n0.0,11,2.5,0.98,1.0,10.0,5\n"
        "4.0,10,1.2,1.0,1.0,15.5,3\n")
    lines = _phase_tables(tmp_path)
    assert "| EKM+ | 0 | 0.70 | – | – | 2.00 | 0.990 | 9.50 |" in lines
    assert "| EKM+ | 4 | 0.40 | – | – | 1.20 | 1.000 | 15.50 |" in lines
    (tmp_path / "reverse_cap_targets.csv").write_text(  # other columns are not read; a blank cell is "–"
        "cap,seed,E_mm,stopped,P10,T10,far_end_mm,note\n0.0,10,,1.0,n/a,9.0,4,x\n4.0,10,1.2,1.0,1.0,15.5,3,y\n")
    lines = _phase_tables(tmp_path)
    assert "| EKM+ | 0 | 0.70 | – | – | – | 1.000 | 9.00 |" in lines
    (tmp_path / "reverse_cap_targets.csv").write_text("cap,seed,E_mm,stopped,T10\n0.0,10,x,1,9\n")
    with pytest.raises(DataError, match="not the reverse-cap targets table"):
        _phase_tables(tmp_path)
