"""The compiled kernels against the Python and numpy code they stand for, bit for bit.

hybridnav/sim/_kernels.py and hybridnav/control/_ekm_kernels.py promise the same doubles
as the Python loop of ``Simulation.step`` and the numpy methods of ``EKM`` (which stay in
the class as ``_winner_numpy``, ``_control_numpy``, ``_train_numpy``): these tests compare
them on random inputs with ``==``, never with a tolerance.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from hybridnav.control import _ekm_kernels as ek
from hybridnav.control.ekm import EKM
from hybridnav.experiments.config import load_experiment
from hybridnav.sim import _kernels as sk

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


# ------------------------------------------------------------------ hypot, sin, cos


@pytest.mark.parametrize("scale_a,scale_b", [(1.0, 1.0), (1e-3, 1e-3), (0.3, 1e-9), (1e-300, 1e-300),
                                             (1e-310, 1e-312), (1e300, 1e300), (1.0, 1e-200)])
def test_hypot_is_math_hypot(scale_a, scale_b):
    rng = np.random.default_rng(3)
    a = rng.normal(0.0, scale_a, 20_000).tolist()
    b = rng.normal(0.0, scale_b, 20_000).tolist()
    bad = [(x, y) for x, y in zip(a, b, strict=True) if sk.hypot(x, y) != math.hypot(x, y)]
    assert bad == []


@pytest.mark.parametrize("a,b", [(0.0, 0.0), (-0.0, 3.0), (math.inf, math.nan), (math.nan, 1.0),
                                 (5e-324, 5e-324), (1.7e308, 1.7e308), (-4.0, 0.0)])
def test_hypot_special_values(a, b):
    want, got = math.hypot(a, b), sk.hypot(a, b)
    assert got == want or (math.isnan(got) and math.isnan(want))


def reference_free_steps(n, x, y, th, vl, vr, tl, tr, nl, nr, gain, dv, snap, axle, dt,
                         draws, j, noise, watching, wx, wy, wmin):
    """The free branch of Simulation.step's Python loop (as it was before the kernel)."""
    s0 = c0 = None
    moved = False
    for i in range(n):
        if vl != tl:
            st = gain * (tl - vl)
            vl += dv if st > dv else (-dv if st < -dv else st)
            if -snap < tl - vl < snap:
                vl = tl
        if vr != tr:
            st = gain * (tr - vr)
            vr += dv if st > dv else (-dv if st < -dv else st)
            if -snap < tr - vr < snap:
                vr = tr
        if j >= 0:
            nl = 1.0 + noise * (2.0 * float(draws[j + 2 * i]) - 1.0)
            nr = 1.0 + noise * (2.0 * float(draws[j + 2 * i + 1]) - 1.0)
        al, ar = vl * nl, vr * nr
        v = 0.5 * (al + ar)
        w = (ar - al) / axle
        if v != 0.0 or w != 0.0:
            moved = True
            if s0 is None:
                s0, c0 = math.sin(th), math.cos(th)
            if -1e-12 < w < 1e-12:
                x += v * c0 * dt
                y += v * s0 * dt
            else:
                th2 = th + w * dt
                s2, c2 = math.sin(th2), math.cos(th2)
                rr = v / w
                x += rr * (s2 - s0)
                y -= rr * (c2 - c0)
                th, s0, c0 = th2, s2, c2
        if watching:
            dw = math.hypot(x - wx, y - wy)
            if dw < wmin:
                wmin = dw
    return x, y, th, vl, vr, nl, nr, wmin, moved


@pytest.mark.parametrize("motor", ["first_order", "accel_limit", "ideal"])
@pytest.mark.parametrize("per_step", [True, False])
def test_free_steps_is_the_python_loop(motor, per_step):
    rng = np.random.default_rng(11)
    dt, axle, unit = 0.016, 0.053, 0.008
    gain, dv = {"first_order": (1.0 - math.exp(-dt / 0.03), math.inf),
                "accel_limit": (1.0, 0.2 * dt), "ideal": (1.0, math.inf)}[motor]
    state = (0.1, -0.2, 0.3, 0.0, 0.0)  # x, y, th, vl, vr
    nl = nr = 1.0
    wmin = math.inf
    for _ in range(300):
        tl, tr = (float(v) * unit for v in rng.integers(-20, 21, 2))
        if rng.random() < 0.1:
            tr = tl  # straight: the w == 0 branch
        draws = rng.random(2 * 64 + 5)
        j = int(rng.integers(0, 5)) if per_step else -1
        if not per_step:
            nl, nr = (float(v) for v in 1.0 + 0.1 * (2.0 * rng.random(2) - 1.0))
        wx, wy = (float(v) for v in rng.normal(0.0, 0.3, 2))
        args = (64, *state, tl, tr, nl, nr, gain, dv, 1e-6, axle, dt, draws, j, 0.1, True, wx, wy,
                wmin)
        got, want = sk.free_steps(*args), reference_free_steps(*args)
        assert got == want
        x, y, th, vl, vr, nl, nr, wmin, _ = got
        state = (x, y, th, vl, vr)


# ------------------------------------------------------------------ EKM


def maps(method, a_set, seed=1):
    cfg = load_experiment(CONFIGS / "paper.yaml")
    ekm_cfg = dataclasses.replace(cfg.ekm, a_set=a_set)
    return (EKM(ekm_cfg, method, 25.0, np.random.default_rng(seed)),
            EKM(ekm_cfg, method, 25.0, np.random.default_rng(seed)))


def test_matmul_mode_is_found():
    """numpy's matmul of 2 x 2 by 2 rounds in one of the ways the kernels know (with an
    FMA on this kind of machine), so the kernels, not the numpy fallback, run."""
    assert ek.MATMUL_MODE in (ek.PLAIN, ek.FMA_FIRST, ek.FMA_SECOND)


@pytest.mark.parametrize("a_set", ["count", "tolerance"])
@pytest.mark.parametrize("method", ["indirect", "direct"])
def test_ekm_kernels_are_the_numpy_code(method, a_set):
    """3000 steps of control and training: the kernels' winners, commands and weights are
    the numpy reference's, bit for bit (as are the snapshot bytes)."""
    fast, ref = maps(method, a_set)
    drive_against_reference(fast, ref, 3000, 0.2)


def drive_against_reference(fast, ref, steps: int, d_max: float) -> None:
    """``steps`` random controls (d up to ``d_max`` [m]) and updates of two equal maps, one
    through the kernels and one through the numpy reference: the same winners, commands
    and final arrays, bit for bit."""
    rng = np.random.default_rng(5)
    for _ in range(steps):
        alpha, d = (2.0 * rng.random() - 1.0) * math.pi, rng.random() * d_max
        c_fast, k_fast = fast.control(alpha, d)
        c_ref, k_ref = ref._control_numpy(alpha, d)
        assert k_fast == k_ref and c_fast.tolist() == c_ref.tolist()
        assert fast.winner(alpha, d) == ref._winner_numpy(alpha, d)
        v_alpha, v_d = (2.0 * rng.random() - 1.0) * math.pi, rng.random() * 0.2
        c_p = rng.normal(0.0, 8.0, 2)
        assert fast.train(v_alpha, v_d, c_p) == ref._train_numpy(v_alpha, v_d, c_p)
    assert fast.step == ref.step
    for name, a in fast.arrays().items():
        assert a.tobytes() == ref.arrays()[name].tobytes(), name


def test_ekm_kernel_outside_c_star_takes_the_fallback():
    fast, ref = maps("indirect", "count")
    fast.M *= 40.0
    ref.M *= 40.0
    for alpha in np.linspace(-3.0, 3.0, 61):
        c_fast, k = fast.control(float(alpha), 0.1)
        assert c_fast.tolist() == ref._control_numpy(float(alpha), 0.1)[0].tolist()
        assert k >= 0
        assert np.any(np.abs(ref.M[k] @ (np.array([alpha, 0.1]) * ref._scale)) > ref.c_star)  # Eq. 5 fell back


@pytest.mark.parametrize("a_set", ["count", "tolerance"])
def test_ekm_kernel_non_finite_input_fails_as_numpy_does(a_set):
    fast, ref = maps("indirect", a_set)
    with pytest.raises(ValueError):
        ref._winner_numpy(math.nan, 0.05)
    with pytest.raises(ValueError):
        fast.winner(math.nan, 0.05)


# ------------------------------------------------------------------ Simulation.advance_free


@pytest.mark.parametrize("robot_file", ["khepera.yaml", "khepera_position_mode.yaml"])
@pytest.mark.parametrize("noise", [0.1, 0.0])
def test_advance_free_is_the_step_and_read_loop(robot_file, noise):
    """advance_free(k, 8, tail) against k x (step(8), read_ir()), step(tail): the same
    readings, poses, state and the same draws after (the next reading and step agree)."""
    from hybridnav.core.robot import load_robot
    from hybridnav.core.world import load_world
    from hybridnav.sim import Simulation

    robot = dataclasses.replace(load_robot(CONFIGS / "robots" / robot_file), motion_noise=noise)
    world = load_world(CONFIGS / "worlds" / "free.yaml")
    cmds = np.random.default_rng(4).integers(-20, 21, size=(40, 2)).tolist()
    with Simulation(world, robot, np.random.default_rng(8)) as a, \
            Simulation(world, robot, np.random.default_rng(8)) as b:
        assert a.can_advance_free
        for i, (left, right) in enumerate(cmds):
            a.command(left, right)
            b.command(left, right)
            a.watch = b.watch = (0.1 * i, -0.05) if i % 3 else None
            a.watch_min = b.watch_min = math.inf
            a.read_ir()
            b.read_ir()
            k = 7 if i % 5 else 300  # a long stretch crosses the draw buffer's refill
            tail = 8 * (i % 2)
            readings, poses = a.advance_free(k, 8, tail)
            for t in range(k):
                b.step(8)
                assert b.read_ir() == readings[t].tolist()
                assert b.pose == tuple(poses[t].tolist())
            b.step(tail)
            if not tail:
                a.step(8)
                b.step(8)
            for name in ("x", "y", "theta", "v_wheels", "wheel_speeds", "watch_min", "steps",
                         "t", "ir_readings", "_synced", "_free_steps"):
                assert getattr(a, name) == getattr(b, name), name
        assert a.read_ir() == b.read_ir()


# ------------------------------------------------------------------ EKM+ (issue 27)

EKM_PLUS = [{"output_rule": "rls"}, {"output_rule": "rls", "rls_forgetting": 1.0, "rls_p0": 1.0},
            {"stop_row": True}, {"stop_tolerance_m": 0.01}, {"far_scale": True},
            {"far_clamp": True}, {"far_clamp": True, "far_scale": True},
            {"output_offset": True}, {"output_offset": True, "output_rule": "rls"},
            {"output_offset": True, "output_rule": "rls", "stop_row": True, "far_scale": True},
            {"output_rule": "rls", "stop_row": True, "stop_tolerance_m": 0.002, "far_scale": True,
             "far_clamp": True},
            {"stop_tolerance_m": 0.002, "min_command_units": 1.25},
            {"output_rule": "rls", "output_offset": True, "stop_tolerance_m": 0.002, "far_scale": True,
             "min_command_units": 1.25}]


@pytest.mark.parametrize("keys", EKM_PLUS, ids=lambda k: ",".join(f"{a}={b}" for a, b in k.items()))
@pytest.mark.parametrize("method", ["indirect", "direct"])
def test_ekm_plus_kernels_are_the_numpy_code(method, keys):
    """Each EKM+ key: the kernels' winners, commands and weights (and RLS's P) are the numpy
    reference's, bit for bit, over control inputs out to 0.6 m (Eq. 5's far branch)."""
    cfg = dataclasses.replace(load_experiment(CONFIGS / "paper.yaml").ekm, **keys)
    fast, ref = (EKM(cfg, method, 25.0, np.random.default_rng(1)) for _ in range(2))
    drive_against_reference(fast, ref, 2000, 0.6)


# sha256 (16 hex) of the loop below (2000 controls and updates of the paper config's maps),
# recorded with the code before EKM+ (main at e2a9e04) on a CPU whose matmul rounds with an FMA
GOLDEN_BEFORE_EKM_PLUS = {ek.FMA_FIRST: {"indirect": "51e59e04868825b5", "direct": "5b607425ad71a796"}}


@pytest.mark.parametrize("method", ["indirect", "direct"])
def test_ekm_plus_keys_at_default_give_the_old_numbers(method):
    """Every EKM+ key at its default, the map computes what it computed before they
    existed: the same commands, winners and weights, to the bit."""
    import hashlib

    if ek.MATMUL_MODE not in GOLDEN_BEFORE_EKM_PLUS:
        pytest.skip("the recorded numbers are of a CPU whose matmul rounds with an FMA")
    cfg = load_experiment(CONFIGS / "paper.yaml").ekm
    ekm = EKM(cfg, method, 25.0, np.random.default_rng(1))
    rng = np.random.default_rng(5)
    h = hashlib.sha256()
    for _ in range(2000):
        alpha, d = (2.0 * rng.random() - 1.0) * math.pi, rng.random() * 0.6
        c, k = ekm.control(alpha, d)
        h.update(c.tobytes())
        h.update(np.int64(k).tobytes())
        ekm.train((2.0 * rng.random() - 1.0) * math.pi, rng.random() * 0.2, rng.normal(0.0, 8.0, 2))
    for a in ekm.arrays().values():
        h.update(a.tobytes())
    assert h.hexdigest()[:16] == GOLDEN_BEFORE_EKM_PLUS[ek.MATMUL_MODE][method]
