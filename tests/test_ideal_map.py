"""The ideal map (hybridnav/control/ideal.py): M_i fitted to the exact one-period
kinematics reproduce them at w_i, the d_i = 0 row can be zeroed alone, and the map is an
ordinary snapshot that ``hybridnav evaluate`` tests (benchmarks/studies/ideal_map/ideal_map.py)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hybridnav.architecture import period_steps
from hybridnav.cli import main as cli
from hybridnav.control import ideal
from hybridnav.control.ekm import EKM
from hybridnav.control.motion_model import MotionModel
from hybridnav.experiments.protocols import new_ekm

ROOT = Path(__file__).resolve().parents[1]



@pytest.fixture(scope="module")
def setup(cfg):
    robot = cfg.load_robot()
    n = period_steps(cfg.architecture.target_reaching_period_s, robot.physics_dt_s)
    return MotionModel.from_robot(robot), n, cfg.architecture.beta


@pytest.fixture(scope="module")
def grid_map(cfg, setup):
    return ideal.ideal_map(new_ekm(cfg, "indirect", 0), *setup)


def test_samples_are_the_shorter_arc_to_each_displacement(setup):
    s = ideal.exact_samples(*setup)
    fwd = s.c_p.sum(axis=1) > 0
    assert fwd.any() and (~fwd).any()
    assert np.all(np.abs(s.theta) <= math.pi) and np.all(s.v[:, 1] > 0)
    # from rest both wheels follow the same lag: a constant-curvature arc, whose end is
    # seen at half its heading change (forward) or pi beyond that (backward)
    back = np.angle(np.exp(1j * (s.theta[~fwd] / 2 + math.pi)))
    assert np.allclose(s.v[fwd, 0], s.theta[fwd] / 2, atol=2e-3)
    assert np.allclose(np.angle(np.exp(1j * (s.v[~fwd, 0] - back))), 0.0, atol=2e-3)


def test_exact_command_inverts_the_samples(setup):
    model, n, beta = setup
    s = ideal.exact_samples(model, n, beta, command_step=1.0)
    assert np.allclose(ideal.exact_command(model, n, beta, s.v), s.c_p, atol=1e-9)
    # as d -> 0 the command is a pivot by 2 alpha in front, by 2 (alpha - pi) behind
    c = ideal.exact_command(model, n, beta, np.array([[0.3, 1e-9], [math.pi - 0.3, 1e-9]]))
    assert c[0, 1] == pytest.approx(-c[0, 0]) and c[0, 1] > 0
    assert c[1, 1] == pytest.approx(-c[1, 0]) and c[1, 1] == pytest.approx(-c[0, 1])


def test_the_fit_reproduces_the_exact_kinematics_at_w(cfg, setup, grid_map):
    model, n, beta = setup
    ekm, fit = grid_map
    u = ekm.w * ideal.input_scale(ekm)
    cmd = np.clip(beta * np.einsum("nab,nb->na", ekm.M, u), -model.limit_units, model.limit_units)
    r = model.rollout(np.zeros(2), cmd * model.unit_m_s, n)
    a, d = ekm.w.T
    miss = np.hypot(r.x - d * np.cos(a), r.y - d * np.sin(a))
    reach = fit.nearest <= 0.025  # a one-period move ends within the window's width of w_i
    front = np.abs(a) < math.pi / 2 - 0.3
    assert reach.sum() > 150 and (~reach).any()  # at 0.1 m, side bearings are out of reach
    # [m]; the worst are at the edge of the reachable set, where the window is one-sided
    assert np.all(miss[reach & front] < 2e-3) and np.quantile(miss[reach & front], 0.9) < 0.5e-3
    assert np.median(miss[reach]) < 0.5e-3


def test_the_d0_row_pivots_by_twice_the_bearing(cfg, setup, grid_map):
    """In front, the first row turns on the spot by 2 alpha: the pivot gain is the axle
    over the wheel travel of one unit in one period (the motor's lag included) and beta."""
    model, n, beta = setup
    ekm, _ = grid_map
    row0 = ekm.w[:, 1] == 0.0
    front = np.abs(ekm.w[:, 0]) < math.pi / 2 - 0.3
    g = 1.0 - model.gain  # the lag's factor per physics step
    travel = model.unit_m_s * model.dt * (n - g * (1.0 - g**n) / (1.0 - g))  # [m per unit]
    gain = model.axle_m / travel / beta  # c_p per rad of alpha
    assert gain == pytest.approx(8.27, abs=0.01)
    assert np.allclose(ideal.pivot_gain(ekm.M[row0 & front], ekm.config.alpha_scale_rad), gain, rtol=0.01)


def test_zero_row_zeroes_that_row_and_nothing_else(grid_map):
    ekm, _ = grid_map
    zeroed = EKM(ekm.config, "indirect", ekm.c_star, np.random.default_rng(0))
    zeroed.w, zeroed.M = ekm.w.copy(), ekm.M.copy()
    idx = ideal.zero_row(zeroed)
    assert len(idx) == ekm.config.cols and np.all(zeroed.w[idx, 1] == 0.0)
    assert np.all(zeroed.M[idx] == 0.0) and np.all(np.abs(ekm.M[idx]).sum(axis=(1, 2)) > 0)
    rest = np.setdiff1d(np.arange(len(ekm.M)), idx)
    assert np.array_equal(zeroed.M[rest], ekm.M[rest]) and np.array_equal(zeroed.w, ekm.w)
    for i in idx:  # the zeroed row commands zero wherever it wins
        c_p, k = zeroed.control(float(zeroed.w[i, 0]), 0.001)
        assert k in idx and not np.any(c_p)
    assert np.array_equal(ideal.zero_row(zeroed, below_m=0.004), np.flatnonzero(zeroed.w[:, 1] < 0.004))


def test_the_ideal_map_is_a_snapshot_that_evaluate_tests(cfg, grid_map, tmp_path):
    ekm, _ = grid_map
    zeroed = EKM(ekm.config, "indirect", ekm.c_star, np.random.default_rng(0))
    zeroed.w, zeroed.M = ekm.w.copy(), ekm.M.copy()
    ideal.zero_row(zeroed)
    small = tmp_path / "small.yaml"
    text = (ROOT / "configs" / "paper.yaml").read_text().replace("n_targets: 50", "n_targets: 6", 1)
    small.write_text(text.replace("robot: robots/", f"robot: {ROOT}/configs/robots/")
                     .replace("worlds/", f"{ROOT}/configs/worlds/"))
    out = {}
    for name, m in (("ideal", ekm), ("zero", zeroed)):
        m.save(tmp_path / f"{name}.npz", {"seed": 0, "ideal_map": {"zero_row": name == "zero"}})
        loaded, header = EKM.load(tmp_path / f"{name}.npz")
        assert np.array_equal(loaded.M, m.M) and header["meta"]["ideal_map"]["zero_row"] == (name == "zero")
        pq = tmp_path / f"{name}.parquet"
        assert cli(["evaluate", "--config", str(small), "--snapshot", str(tmp_path / f"{name}.npz"),
                    "--out", str(pq), "--no-mcap"]) == 0
        out[name] = pd.read_parquet(pq)
    for df in out.values():
        assert len(df) == 6
        assert all(min(d) <= 0.005 for d in df["dist_min_m"])  # the exact map reaches every target
    z = out["zero"]
    reached = [min(d) <= 0.01 for d in z["dist_min_m"]]
    assert all(z["stopped"][reached]) and np.all(z["final_error_m"][reached] < 0.01)
