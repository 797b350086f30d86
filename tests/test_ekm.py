"""The EKM (Eqs. 2-8) on hand-built maps, checked against numbers worked out by hand."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from hybridnav.control.ekm import EKM, EKMConfig
from hybridnav.core.errors import DataError


def tiny(method="indirect", **kw) -> EKM:
    cfg = EKMConfig(rows=1, cols=3, init_output_std=0.0, **kw)
    return EKM(cfg, method, c_star=20.0, rng=np.random.default_rng(0))


def test_direction_has_priority_over_distance():
    ekm = tiny(a_set="tolerance", gamma_alpha=1.0, gamma_d=1.0, alpha_tolerance_rad=0.01)
    # neuron 0 matches the distance exactly but is 0.3 rad off; neuron 1 is 0.1 rad off
    # but 0.5 m away in distance. Plain Eq. 3 distance prefers neuron 0 ...
    ekm.w = np.array([[0.3, 0.1], [0.1, 0.6], [3.0, 0.1]])
    alpha, d = 0.0, 0.1
    plain = np.sqrt((ekm.w[:, 0] - alpha) ** 2 + (ekm.w[:, 1] - d) ** 2)
    assert int(np.argmin(plain)) == 0
    # ... but A(alpha) (Eq. 4) holds only neuron 1, the best direction match
    assert ekm.winner(alpha, d) == 1


def test_within_the_tolerance_distance_decides():
    ekm = tiny(a_set="tolerance", gamma_alpha=1.0, gamma_d=1.0, alpha_tolerance_rad=0.25)
    ekm.w = np.array([[0.3, 0.1], [0.1, 0.6], [3.0, 0.1]])
    # both 0.1 and 0.3 rad are within 0.25 rad of the best (0.1): Eq. 3 picks neuron 0
    assert ekm.winner(0.0, 0.1) == 0


def test_count_rule_takes_the_k_nearest_angles_then_distance_decides():
    """A(alpha) as the K neurons nearest in angle (a_set: count, DESIGN.md §10)."""
    cfg = EKMConfig(rows=1, cols=5, init_output_std=0.0, gamma_alpha=1.0, gamma_d=100.0,
                    a_set="count", a_set_k=2)
    ekm = EKM(cfg, "indirect", c_star=20.0, rng=np.random.default_rng(0))
    # angles 0.0, 0.1, 0.2, 0.3, 1.0 rad; only neuron 2 has the input's distance
    ekm.w = np.array([[0.0, 0.01], [0.1, 0.02], [0.2, 0.10], [0.3, 0.01], [1.0, 0.10]])
    assert ekm.winner(0.0, 0.10) == 1  # A = {0, 1}: neuron 1 is nearer in d
    ekm.config = dataclasses.replace(cfg, a_set_k=3)
    assert ekm.winner(0.0, 0.10) == 2  # A = {0, 1, 2}: neuron 2 matches d
    ekm.config = dataclasses.replace(cfg, a_set_k=1)
    assert ekm.winner(0.29, 0.10) == 3  # K = 1: the best direction match alone
    # the tolerance rule on the same map: within 0.05 rad of the best match (0.0) is only
    # neuron 0, wherever the distance is
    ekm.config = dataclasses.replace(cfg, a_set="tolerance", alpha_tolerance_rad=0.05)
    assert ekm.winner(0.0, 0.10) == 0


def test_count_rule_keeps_every_neuron_tied_with_the_kth():
    """On the initial grid a lattice column shares one angle: with K = 8 the whole nearest
    column (15 neurons) is in A(alpha), so the neuron nearest in d wins, for every d."""
    cfg = EKMConfig(rows=15, cols=15, d_init_max_m=0.14, a_set="count", a_set_k=8)
    ekm = EKM(cfg, "indirect", c_star=25.0, rng=np.random.default_rng(0))
    col_alpha = np.linspace(-math.pi, math.pi, 15)[9]
    for d in (0.0, 0.031, 0.07, 0.14, 0.5):
        k = ekm.winner(col_alpha + 0.01, d)
        assert ekm.w[k, 0] == col_alpha
        assert ekm.w[k, 1] == pytest.approx(min(max(round(d / 0.01) * 0.01, 0.0), 0.14))


@pytest.mark.parametrize("rule", ["count", "tolerance"])
def test_winner_obeys_eq4_on_random_maps(rule):
    """Against a brute-force reading of Eqs. 2-4 on random maps and inputs: A(alpha) is a
    prefix of the neurons sorted by |alpha - alpha_i| (ties kept together), and the winner
    minimises Eq. 3 over it."""
    gen = np.random.default_rng(7)
    cfg = EKMConfig(rows=6, cols=7, init_output_std=0.0, gamma_alpha=1.0, gamma_d=100.0,
                    a_set=rule, a_set_k=5, alpha_tolerance_rad=0.2)
    ekm = EKM(cfg, "indirect", c_star=20.0, rng=gen)
    for _ in range(300):
        ekm.w = np.column_stack([gen.uniform(-math.pi, math.pi, 42), gen.uniform(0, 0.16, 42)])
        alpha, d = gen.uniform(-math.pi, math.pi), gen.uniform(0, 0.3)
        da = np.abs(ekm.w[:, 0] - alpha)
        order = np.argsort(da, kind="stable")
        if rule == "count":
            members = [i for i in order if da[i] <= da[order[4]]]
        else:
            members = [i for i in order if da[i] <= da[order[0]] + 0.2]
        D = [(da[i] ** 2 + 100.0 * (ekm.w[i, 1] - d) ** 2, i) for i in members]
        assert ekm.winner(alpha, d) == min(D)[1]


def test_eq5_linear_inside_and_fallback_outside_c_star():
    ekm = tiny(alpha_scale_rad=1.0, d_scale_m=1.0)
    ekm.w = np.array([[0.0, 0.1], [2.0, 0.1], [-2.0, 0.1]])
    ekm.M[0] = np.array([[0.0, 100.0], [0.0, 100.0]])  # c = 100 d on both wheels
    c, k = ekm.control(0.0, 0.15)
    assert k == 0 and np.allclose(c, [15.0, 15.0])  # M_k u_p, within ±20
    c, k = ekm.control(0.0, 0.5)  # M_k u_p = 50 > c*: fall back to M_k w_k
    assert k == 0 and np.allclose(c, [10.0, 10.0])


def test_direct_mapping_outputs_c_k():
    ekm = tiny("direct")
    ekm.w = np.array([[0.0, 0.1], [2.0, 0.1], [-2.0, 0.1]])
    ekm.c[1] = [3.0, -4.0]
    c, k = ekm.control(1.9, 0.3)
    assert k == 1 and np.allclose(c, [3.0, -4.0])


def test_one_training_step_by_hand():
    # 1 x 3 lattice, sigma 1, eta 0.5 (constant), no input scaling
    ekm = tiny(alpha_scale_rad=1.0, d_scale_m=1.0, eta_start=0.5, eta_end=0.5,
               sigma_start=1.0, sigma_end=1.0, neighbourhood_cutoff=0.0)
    ekm.w = np.array([[0.0, 0.0], [1.0, 0.1], [2.0, 0.2]])
    ekm.M[:] = 0.0
    ekm.M[0] = [[1.0, 0.0], [0.0, 1.0]]
    v = (0.1, 0.05)  # winner: neuron 0 (|0.1 - 0| smallest)
    c_p = np.array([2.0, 1.0])
    k = ekm.train(*v, c_p)
    assert k == 0
    g = np.array([1.0, math.exp(-0.5), math.exp(-2.0)])  # G(0, i), lattice distances 0, 1, 2
    # Eq. 6: w_i += eta G (v - w_i)
    w_expect = np.array([[0.0, 0.0], [1.0, 0.1], [2.0, 0.2]])
    w_expect += 0.5 * g[:, None] * (np.array(v) - w_expect)
    assert np.allclose(ekm.w, w_expect)
    # Eq. 8 for neuron 0: M += eta G (c_p - M v) v^T, M v = (0.1, 0.05)
    err = c_p - np.array([0.1, 0.05])  # (1.9, 0.95)
    m0 = np.eye(2) + 0.5 * np.outer(err, v)
    assert np.allclose(ekm.M[0], m0)
    assert np.allclose(ekm.M[0], [[1.095, 0.0475], [0.0475, 1.02375]])
    # neuron 2: M = 0, so M v = 0 and the update is eta G c_p v^T
    assert np.allclose(ekm.M[2], 0.5 * g[2] * np.outer(c_p, v))


def test_direct_training_step_by_hand():
    ekm = tiny("direct", eta_start=0.5, eta_end=0.5, sigma_start=1.0, sigma_end=1.0,
               neighbourhood_cutoff=0.0)
    ekm.w = np.array([[0.0, 0.0], [1.0, 0.1], [2.0, 0.2]])
    ekm.train(1.1, 0.1, np.array([4.0, 2.0]))  # winner 1
    g1 = math.exp(-0.5)
    assert np.allclose(ekm.c[1], [2.0, 1.0])  # 0 + 0.5 * 1 * (c_p - 0)
    assert np.allclose(ekm.c[0], 0.5 * g1 * np.array([4.0, 2.0]))


def test_windowed_update_equals_full_lattice():
    """The neighbour window is an optimisation only: one step equals Eqs. 6 and 8 applied
    over the whole lattice with G(k, i) below the cutoff taken as 0."""
    cfg = EKMConfig(init_output_std=1.0, neighbourhood_cutoff=1e-3)
    rng = np.random.default_rng(4)
    ekm = EKM(cfg, "indirect", 20.0, np.random.default_rng(3))
    for _ in range(50):
        ekm.step = int(rng.integers(0, cfg.schedule_steps))
        v = np.array([rng.uniform(-3, 3), rng.uniform(0, 0.16)])
        c = rng.normal(0, 5, 2)
        w0, M0 = ekm.w.copy(), ekm.M.copy()
        eta, sigma = ekm.schedule()
        k = ekm.winner(*v)
        g = np.exp(-ekm._lat_d2[k] / (2 * sigma**2))
        g[g < cfg.neighbourhood_cutoff] = 0.0
        vs = v * ekm._scale
        w_ref = w0 + eta * g[:, None] * (v - w0)
        M_ref = M0 + eta * g[:, None, None] * np.einsum("ni,j->nij", c - M0 @ vs, vs)
        assert ekm.train(*v, c) == k
        assert np.allclose(ekm.w, w_ref, rtol=0, atol=1e-12)
        assert np.allclose(ekm.M, M_ref, rtol=0, atol=1e-10)


def test_save_load_roundtrip_and_bytes(tmp_path):
    cfg = EKMConfig()
    a = EKM(cfg, "indirect", 25.0, np.random.default_rng(1))
    a.train(0.1, 0.05, np.array([3.0, 3.0]))
    a.save(tmp_path / "a.npz", {"seed": 1})
    a.save(tmp_path / "b.npz", {"seed": 1})
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    b, header = EKM.load(tmp_path / "a.npz")
    assert header["meta"]["seed"] == 1 and b.step == 1 and b.method == "indirect"
    assert np.array_equal(a.w, b.w) and np.array_equal(a.M, b.M)
    assert b.config == cfg


@pytest.mark.parametrize("content", [b"", b"not a zip", b"PK\x03\x04broken"])
def test_corrupt_snapshot_is_a_data_error(tmp_path, content):
    p = tmp_path / "bad.npz"
    p.write_bytes(content)
    with pytest.raises(DataError, match="bad.npz"):
        EKM.load(p)


def test_truncated_snapshot_is_a_data_error(tmp_path):
    a = EKM(EKMConfig(), "direct", 25.0, np.random.default_rng(1))
    a.save(tmp_path / "a.npz")
    data = (tmp_path / "a.npz").read_bytes()
    (tmp_path / "t.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(DataError, match="t.npz"):
        EKM.load(tmp_path / "t.npz")


@pytest.mark.parametrize("method", ["indirect", "direct"])
def test_output_initialisation_uniform_or_normal(method):
    """init_output_dist: every entry of M_i (or c_i) uniform in ±init_output_max, or normal
    with init_output_std; drawn from the generator passed in (same seed, same map)."""
    cfg = EKMConfig(init_output_dist="uniform", init_output_max=25.0)
    a = EKM(cfg, method, 25.0, np.random.default_rng(3))
    b = EKM(cfg, method, 25.0, np.random.default_rng(3))
    out = a.M if method == "indirect" else a.c
    assert np.array_equal(out, b.M if method == "indirect" else b.c)
    assert out.min() >= -25.0 and out.max() <= 25.0
    assert out.min() < -24.0 and out.max() > 24.0  # 900 or 450 draws span the range
    assert abs(out.std() - 25.0 / math.sqrt(3)) < 1.0
    n = EKM(EKMConfig(init_output_dist="normal", init_output_std=5.0), method, 25.0,
            np.random.default_rng(3))
    assert abs((n.M if method == "indirect" else n.c).std() - 5.0) < 0.5


def test_count_rule_removes_the_far_false_stop_of_the_tolerance_rule():
    """Issue 12, "false stops far away": under the tolerance rule a sparse bearing leaves
    A(alpha) with the one best angular match, here a neuron of d = 2 mm, whose Eq. 5
    fallback M_k w_k rounds to zero for a target 0.6 m away: the robot stops there. The
    K nearest angles also hold the neuron of d = 0.1 m, which wins on distance and drives."""
    cfg = EKMConfig(rows=1, cols=3, init_output_std=0.0, gamma_alpha=1.0, gamma_d=100.0,
                    a_set="tolerance", alpha_tolerance_rad=0.05, a_set_k=2)
    ekm = EKM(cfg, "indirect", c_star=25.0, rng=np.random.default_rng(0))
    ekm.w = np.array([[1.00, 0.002], [1.20, 0.10], [-2.0, 0.05]])
    # both neurons map their own displacement to a sensible command (speed units)
    ekm.M[0] = np.array([[0.0, 8.0], [0.0, 8.0]])      # M_0 w_0 = (0.1, 0.1): rounds to 0
    ekm.M[1] = np.array([[-10.0, 20.0], [10.0, 20.0]])  # M_1 w_1 = (8.7, 16.3)
    beta = 0.8

    def applied(c):
        return tuple(int(np.floor(abs(beta * x) + 0.5)) * (1 if x >= 0 else -1) for x in c)

    c, k = ekm.control(1.0, 0.6)  # |M_0 u| = 30 units > c*: the fallback M_0 w_0
    assert k == 0 and applied(c) == (0, 0)  # a false stop 0.6 m short
    ekm.config = dataclasses.replace(cfg, a_set="count")
    c, k = ekm.control(1.0, 0.6)
    assert k == 1 and applied(c) != (0, 0)


def _unreachable_initial_neurons(d_init_max_m: float | None) -> list[tuple[float, float]]:
    """The neurons of paper.yaml's initial grid (its d range, or ``d_init_max_m``) that no integer
    command can select as winner of a training move: no one-step move from rest, with the
    sourced robot's motor (configs/robots/khepera.yaml), ends within half a grid column of
    the neuron's angle at its distance or further."""
    from hybridnav.control.motion_model import MotionModel
    from hybridnav.experiments.config import load_experiment

    root = Path(__file__).resolve().parents[1]
    cfg = load_experiment(root / "configs" / "paper.yaml")
    robot = cfg.load_robot()
    model = MotionModel.from_robot(robot)
    cmds = model.commands()
    n = round(cfg.architecture.target_reaching_period_s / robot.physics_dt_s)
    r = model.rollout(0.0, cmds * robot.speed_unit_m_s, n)
    bearing, dist = np.arctan2(r.y, r.x), np.hypot(r.x, r.y)
    ekm_cfg = cfg.ekm if d_init_max_m is None else dataclasses.replace(cfg.ekm, d_init_max_m=d_init_max_m)
    ekm = EKM(ekm_cfg, "indirect", 25.0,
              np.random.default_rng(0))
    half = math.pi / (cfg.ekm.cols - 1)  # half the spacing of the grid's angles
    out = []
    for a, d in ekm.w:
        near = np.abs((bearing - a + math.pi) % (2 * math.pi) - math.pi) <= half + 1e-9
        if d > dist[near].max():
            out.append((float(a), float(d)))
    return out


def test_initial_grid_lies_mostly_inside_what_one_step_can_reach():
    """Issue 12, "spinning far from a target": a grid to 0.16 m (the longest move, straight
    ahead or back) holds 52 neurons at side bearings that no move of one 1.024 s step can
    reach, so no training move ever selects them; untrained, they win far targets at those
    bearings with random M and keep the robot spinning or orbiting. paper.yaml's grid to
    0.1 m leaves 12, at |alpha| 1.3-1.8 rad and d >= 0.085 m (a few of which the
    neighbourhood updates drag inward)."""
    wide = _unreachable_initial_neurons(0.16)
    ours = _unreachable_initial_neurons(None)
    assert len(wide) >= 40
    assert len(ours) <= 12
    assert all(1.3 <= abs(a) <= 1.8 and d >= 0.085 for a, d in ours), ours


# ------------------------------------------------------------------ EKM+ (issue 27)


def test_ekm_plus_keys_at_default_stay_out_of_the_config_dict():
    """Keys at their defaults are left out of to_dict, so the fingerprints and snapshot
    headers of every existing config stay as they were (configs/paper.yaml: 55dd05e6369b5dcc
    before EKM+ and after)."""
    from hybridnav.core.config import to_dict
    from hybridnav.experiments.config import load_experiment

    plus = {"output_rule", "rls_forgetting", "rls_p0", "stop_row", "stop_tolerance_m", "far_scale",
            "far_clamp", "output_offset", "min_command_units"}
    assert not plus & set(to_dict(EKMConfig()))
    assert "stop_row" in to_dict(EKMConfig(stop_row=True))
    root = Path(__file__).resolve().parents[1]
    paper = load_experiment(root / "configs" / "paper.yaml")
    assert not plus & set(paper.as_dict()["ekm"])
    on = dataclasses.replace(paper, ekm=dataclasses.replace(paper.ekm, far_scale=True))
    assert on.fingerprint() != paper.fingerprint()  # a key in use is part of the experiment


def test_stop_tolerance_zeroes_the_command_below_it():
    ekm = tiny(stop_tolerance_m=0.005)
    ekm.M[:] = np.eye(2) * 50.0
    assert ekm.control(0.3, 0.0049)[0].tolist() == [0.0, 0.0]
    assert np.all(ekm.control(0.3, 0.005)[0] != 0.0)
    direct = tiny("direct", stop_tolerance_m=0.005)
    direct.c[:] = 3.0
    assert direct.control(0.0, 0.001)[0].tolist() == [0.0, 0.0]
    assert direct.control(0.0, 0.01)[0].tolist() == [3.0, 3.0]


@pytest.mark.parametrize("method", ["indirect", "direct"])
def test_min_command_units_leaves_no_stop_far_from_the_target(method):
    """A command that would round to the stop is scaled up to the floor, wheel ratio kept,
    where the target is at least the stop tolerance away; nearer, the tolerance stops it."""
    ekm = tiny(method, stop_tolerance_m=0.002, min_command_units=1.25)
    small = np.array([0.2, -0.5])
    if method == "indirect":
        ekm.M[:] = 0.0
        ekm.b = np.tile(small, (len(ekm.M), 1))  # an affine output of 0.2, -0.5 everywhere
        ekm.config = dataclasses.replace(ekm.config, output_offset=True)
    else:
        ekm.c[:] = small
    c, _ = ekm.control(1.5, 0.15)
    assert max(abs(c)) == pytest.approx(1.25) and c[0] / c[1] == pytest.approx(small[0] / small[1])
    assert ekm.control(1.5, 0.0019)[0].tolist() == [0.0, 0.0]  # the tolerance: the stop
    off = tiny(method, stop_tolerance_m=0.002)  # the key at 0: the paper's stop where c rounds to 0
    if method == "indirect":
        off.M[:] = 0.0
        off.b = ekm.b
        off.config = dataclasses.replace(off.config, output_offset=True)
    else:
        off.c[:] = small
    assert off.control(1.5, 0.15)[0].tolist() == small.tolist()
    with pytest.raises(ValueError, match="min_command_units: 1.25 needs stop_tolerance_m > 0"):
        EKM(EKMConfig(min_command_units=1.25), method, 20.0, np.random.default_rng(0))


def test_min_command_units_without_a_tolerance_is_a_one_line_config_error(tmp_path):
    from hybridnav.core.errors import ConfigError
    from hybridnav.experiments.config import load_experiment

    root = Path(__file__).resolve().parents[1]
    text = (root / "configs" / "paper.yaml").read_text().replace(
        "ekm:\n", "ekm:\n  min_command_units: 1.25\n", 1)
    for d in ("robots/", "worlds/"):  # the paths, relative to configs/, made absolute
        text = text.replace(f": {d}", f": {root / 'configs' / d}")
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    with pytest.raises(ConfigError, match=r"bad.yaml: ekm.min_command_units: 1.25 needs stop_tolerance_m > 0"):
        load_experiment(bad)


def test_stop_row_is_pinned_at_zero_and_still_competes():
    cfg = EKMConfig(rows=3, cols=3, d_init_max_m=0.1, stop_row=True)
    ekm = EKM(cfg, "indirect", 20.0, np.random.default_rng(0))
    row0 = ekm.lattice[:, 0] == 0
    w0, others = ekm.w[row0].copy(), ekm.M[~row0].copy()
    free = EKM(dataclasses.replace(cfg, stop_row=False), "indirect", 20.0, np.random.default_rng(0))
    assert np.all(ekm.M[row0] == 0.0) and np.array_equal(free.M[~row0], others)  # same draw
    assert np.all(w0[:, 1] == 0.0)
    c, k = ekm.control(0.0, 0.001)  # a near target: the d = 0 neuron of its column wins
    assert row0[k] and c.tolist() == [0.0, 0.0]
    rng = np.random.default_rng(1)
    for _ in range(200):
        ekm.train(rng.uniform(-1, 1), rng.uniform(0.0, 0.1), rng.normal(0.0, 5.0, 2))
    assert np.array_equal(ekm.w[row0], w0) and np.all(ekm.M[row0] == 0.0)
    assert not np.array_equal(ekm.M[~row0], others)  # the rest learnt


def test_far_scale_keeps_the_wheel_ratio_at_the_limit():
    ekm = tiny(far_scale=True)
    ekm.M[:] = np.array([[10.0, 30.0], [-10.0, 30.0]])
    c, k = ekm.control(0.5, 0.2)  # M u = (5 + 37.5, -5 + 37.5): beyond c* = 20
    want = ekm.M[k] @ (np.array([0.5, 0.2]) * ekm._scale)
    assert max(abs(c)) == pytest.approx(20.0) and c[0] / c[1] == pytest.approx(want[0] / want[1])
    plain = tiny()
    plain.M[:] = ekm.M
    assert plain.control(0.5, 0.2)[0].tolist() == (plain.M[k] @ (plain.w[k] * plain._scale)).tolist()


@pytest.mark.parametrize("method", ["indirect", "direct"])
def test_rls_output_is_the_least_squares_fit_of_the_samples(method):
    """One neuron, no forgetting: after its samples, M (c) is their exact least-squares
    minimiser (Eq. 7 summed), where Eq. 8's step is still far from it."""
    cfg = EKMConfig(rows=1, cols=1, init_output_std=0.0, output_rule="rls", rls_forgetting=1.0,
                    rls_p0=1e6, eta_start=0.1, eta_end=0.1)
    ekm = EKM(cfg, method, 20.0, np.random.default_rng(0))
    lms = EKM(dataclasses.replace(cfg, output_rule="lms"), method, 20.0, np.random.default_rng(0))
    rng = np.random.default_rng(2)
    A = np.array([[3.0, 12.0], [-3.0, 12.0]])
    us, cs = [], []
    for _ in range(60):
        v = np.array([rng.uniform(-1, 1), rng.uniform(0.0, 0.1)])
        c_p = A @ (v * ekm._scale) + rng.normal(0.0, 0.5, 2)
        us.append(v * ekm._scale)
        cs.append(c_p)
        ekm.train(v[0], v[1], c_p)
        lms.train(v[0], v[1], c_p)
    if method == "indirect":
        best = np.linalg.lstsq(np.array(us), np.array(cs), rcond=None)[0].T
        assert np.allclose(ekm.M[0], best, atol=1e-3)
        assert not np.allclose(lms.M[0], best, atol=0.5)
    else:
        assert np.allclose(ekm.c[0], np.mean(cs, axis=0), atol=1e-4)


def test_rls_state_survives_a_snapshot(tmp_path):
    ekm = EKM(EKMConfig(rows=3, cols=3, output_rule="rls"), "indirect", 20.0, np.random.default_rng(0))
    ekm.train(0.2, 0.05, np.array([3.0, 4.0]))
    ekm.save(tmp_path / "s.npz")
    back, header = EKM.load(tmp_path / "s.npz")
    assert header["ekm"]["output_rule"] == "rls" and np.array_equal(back.P, ekm.P)


def test_far_clamp_sees_the_target_at_the_winners_distance():
    ekm = tiny(far_clamp=True)
    ekm.M[:] = np.array([[10.0, 4.0], [-10.0, 4.0]])
    c, k = ekm.control(0.5, 0.4)  # far: d 0.4 m beyond every d_i (0 on this grid)
    assert c.tolist() == (ekm.M[k] @ (np.array([0.5, ekm.w[k, 1]]) * ekm._scale)).tolist()
    ekm.w[:, 1] = 0.5
    near, k = ekm.control(0.5, 0.4)  # inside the winner's d: Eq. 5 as written
    assert near.tolist() == (ekm.M[k] @ (np.array([0.5, 0.4]) * ekm._scale)).tolist()


def test_rls_offset_fits_an_affine_map_exactly():
    """output_offset with rls: one neuron's (M_i, b_i) is the least-squares fit of
    c = A u + b0 to its samples, which M_i u alone cannot match."""
    cfg = EKMConfig(rows=1, cols=1, init_output_std=0.0, output_rule="rls", rls_forgetting=1.0,
                    rls_p0=1e6, output_offset=True)
    ekm = EKM(cfg, "indirect", 50.0, np.random.default_rng(0))
    rng = np.random.default_rng(3)
    A, b0 = np.array([[3.0, 12.0], [-3.0, 12.0]]), np.array([-4.0, 4.0])
    for _ in range(40):
        v = np.array([rng.uniform(-1, 1), rng.uniform(0.0, 0.1)])
        ekm.train(v[0], v[1], A @ (v * ekm._scale) + b0)
    assert np.allclose(ekm.M[0], A, atol=1e-4) and np.allclose(ekm.b[0], b0, atol=1e-4)
    c, _ = ekm.control(0.2, 0.05)
    assert np.allclose(c, A @ (np.array([0.2, 0.05]) * ekm._scale) + b0, atol=1e-4)
