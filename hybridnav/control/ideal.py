"""The "ideal" indirect map: each M_i fitted to the robot's exact one-period kinematics.

A diagnostic, not a method (issue 20, section 2): it keeps a map's sensory weights w_i and
replaces every output M_i with the least-squares fit of Eq. 1, ``c_p = M_i u`` (no
offset), to the *exact* inverse kinematics of one target-reaching period around w_i. No
training is involved. Run under the paper's unchanged control law (Eqs. 2-5) it shows
what the EKM's structure can do when every M_i is as good as a linear map can be: the
control law's ceiling. ``benchmarks/studies/ideal_map/ideal_map.py`` evaluates it, and
``benchmarks/studies/ideal_map/neuron_diagnostic.py`` compares learned M_i with it.

The samples (:func:`exact_samples`)
    Every wheel command (left, right) on a grid of step ``command_step`` [speed units]
    over [-c*, c*]² (c* = the motor limit, 20 units; the default step 0.25 gives 161² =
    25,921 commands) is rolled out from rest for one period (64 physics steps of 16 ms)
    through :class:`~hybridnav.control.motion_model.MotionModel`, the simulator's own
    motor response and arc kinematics, without noise. The displacement it makes is
    v = (alpha, d): the bearing [rad] and distance [m] of the end position seen from the
    start pose, as training measures it (``Architecture._learn_from_last_move``). The
    command that made it is c_p = command / beta (the motors get beta c_p, Eq. 10, which
    gives the command back), in the EKM's input scaling u = (alpha / alpha_scale_rad,
    d / d_scale_m) (``EKM.control``).

    A grid finer than the motor's integer commands is used because c_p is continuous (the
    motor rounds beta c_p, the map does not): with integer commands the shortest
    displacement is ~3 mm and the d = 0 row would be fitted from a handful of samples.

    One displacement is reached by two arcs: forward with heading change 2 alpha, or
    backward with 2 (alpha - pi). Only the shorter one is kept, the one with a heading
    change of at most pi (forward for |alpha| <= pi/2, backward beyond), so that each v
    has one exact command. Pure spins (left = -right) are left out: they do not move the
    centre (d = 0), so their bearing is undefined; the d = 0 row is fitted from the
    near-spins around it, whose bearing tends to half their heading change.

The fit (:func:`fit_M`)
    For neuron i, weighted least squares over all samples, ``min_M sum_j g_ij |c_p_j -
    M u_j|²``, with a Gaussian window in the scaled input space around w_i,
    g_ij = exp(-(|u_j - u(w_i)|² - r_i²) / (2 h²)), h = ``bandwidth`` (default 0.025:
    0.079 rad in alpha, 4 mm in d, about half the initial grid's d spacing of 7.1 mm).
    The window is narrow so that M_i is the kinematics *at* w_i: Eq. 1 has no offset, and
    where the inverse is not linear through the origin a wide window averages in the
    commands of other neurons' inputs. That is so behind the robot (at d -> 0 the exact
    command pivots by 2 (alpha - pi), affine in alpha, which a linear M_i can match only
    near one alpha_i) and beside it, where the shorter arc switches from forward to
    backward at |alpha| = pi/2. Wider windows (0.05, 0.1) are a flag of
    benchmarks/studies/ideal_map/ideal_map.py; the results compare them.
    Angles are not wrapped, as Eq. 4 compares them (a neuron at -pi is fitted from the
    samples near -pi). r_i is the distance from w_i to its nearest sample: subtracting it
    only normalises the weights (no underflow), so a neuron *no move reaches* (w_i
    outside the reachable set, e.g. 0.1 m at a side bearing) is fitted to the reachable
    displacements nearest it, and its M_i extrapolates them linearly; ``nearest`` reports
    r_i and ``n_eff`` = (sum g)² / sum g² the effective number of samples, so such
    neurons can be listed. The fit is deterministic (no random draw).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hybridnav.control.ekm import EKM
from hybridnav.control.motion_model import MotionModel

BANDWIDTH = 0.025  # the fit's window h, in scaled input units (module docstring)
COMMAND_STEP = 0.25  # [speed units] the grid of commands rolled out for the samples


@dataclass(frozen=True)
class ExactSamples:
    """One-period moves from rest: displacement ``v`` (N, 2) [alpha rad, d m], the c_p
    (N, 2) [speed units] that makes it, and the heading change ``theta`` (N,) [rad]."""

    v: np.ndarray
    c_p: np.ndarray
    theta: np.ndarray


@dataclass(frozen=True)
class Fit:
    """A fit of every neuron: ``M`` (n, 2, 2) [speed units per scaled input], ``n_eff``
    (n,) effective sample count, ``nearest`` (n,) distance from w_i to the nearest sample
    in the scaled input space (small inside the set of one-period moves, large for a w_i
    no move reaches)."""

    M: np.ndarray
    n_eff: np.ndarray
    nearest: np.ndarray


def exact_samples(model: MotionModel, period_steps: int, beta: float,
                  command_step: float = COMMAND_STEP) -> ExactSamples:
    """The exact one-period moves of the module docstring.

    Args:
        model: the robot's motion model (its noise is ignored).
        period_steps: physics steps per target-reaching period (64).
        beta: Eq. 10's weight of target reaching (c_p = command / beta).
        command_step: spacing of the wheel-command grid [speed units], > 0.
    """
    if not command_step > 0:
        raise ValueError(f"command_step must be > 0, got {command_step!r}")
    if not 0.0 < beta <= 1.0:
        raise ValueError(f"beta must be in (0, 1], got {beta!r}")
    lim = model.limit_units
    g = np.linspace(-lim, lim, int(round(2 * lim / command_step)) + 1)
    left, right = np.meshgrid(g, g, indexing="ij")
    cmds = np.stack([left.ravel(), right.ravel()], axis=1)
    r = model.rollout(np.zeros(2), cmds * model.unit_m_s, period_steps)
    d = np.hypot(r.x, r.y)
    alpha = np.arctan2(r.y, r.x)
    # the shorter of the two arcs to each displacement; no pure spins (d = 0)
    keep = (np.abs(r.theta) <= math.pi) & (cmds.sum(axis=1) != 0)
    return ExactSamples(np.stack([alpha, d], axis=1)[keep], cmds[keep] / beta, r.theta[keep])


def exact_command(model: MotionModel, period_steps: int, beta: float, v: np.ndarray,
                  newton_steps: int = 3) -> np.ndarray:
    """The c_p (N, 2) [speed units] whose command, from rest and without noise, ends one
    period at each displacement ``v`` (N, 2) [alpha rad, d m], on the shorter arc (the
    module docstring's samples, inverted; no limit applied: beyond the reach it
    extrapolates).

    The start is the constant-curvature arc (both wheels follow the same lag from rest):
    heading change 2 alpha forward, 2 (alpha - pi) backward, each wheel's travel over
    the travel of one speed unit in one period; then ``newton_steps`` Newton steps on the
    end position through :meth:`MotionModel.rollout` (finite differences), which absorb
    what the arc misses (the wheels' speed snap, an acceleration limit)."""
    v = np.asarray(v, dtype=float).reshape(-1, 2)
    alpha, d = v[:, 0], v[:, 1]
    zero = np.zeros(2)
    per_unit = float(model.rollout(zero, np.array([[model.unit_m_s] * 2]), period_steps).x[0])  # [m]
    fwd = np.abs(alpha) <= math.pi / 2
    sgn = np.where(fwd, 1.0, -1.0)
    turn = 2.0 * np.where(fwd, alpha, np.angle(np.exp(1j * (alpha - math.pi))))  # heading change
    half = 0.5 * turn
    s_arc = d * np.where(np.abs(half) > 1e-9, half / np.where(half == 0, 1.0, np.sin(half)), 1.0)
    cmd = np.stack([sgn * s_arc - 0.5 * model.axle_m * turn, sgn * s_arc + 0.5 * model.axle_m * turn], axis=1)
    cmd /= per_unit  # [speed units]
    tx, ty = d * np.cos(alpha), d * np.sin(alpha)
    h = 1e-4  # [units] finite-difference step
    for _ in range(newton_steps):
        trial = np.concatenate([cmd, cmd + [h, 0.0], cmd + [0.0, h]]) * model.unit_m_s
        r = model.rollout(zero, trial, period_steps)
        n = len(cmd)
        x0, y0 = r.x[:n], r.y[:n]
        J = np.stack([np.stack([(r.x[n:2 * n] - x0) / h, (r.x[2 * n:] - x0) / h], axis=1),
                      np.stack([(r.y[n:2 * n] - y0) / h, (r.y[2 * n:] - y0) / h], axis=1)], axis=1)
        res = np.stack([tx - x0, ty - y0], axis=1)
        ok = np.abs(np.linalg.det(J)) > 1e-12
        step = np.zeros_like(cmd)
        step[ok] = np.linalg.solve(J[ok], res[ok][:, :, None])[:, :, 0]
        cmd = cmd + step
    return cmd / beta


def lstsq_M(u: np.ndarray, c_p: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """The M (2, 2) that minimises sum_j weights_j |c_p_j - M u_j|² (Eq. 1, no offset).

    ``u`` (N, 2) scaled inputs, ``c_p`` (N, 2) [speed units]; NaNs when the u_j do not
    span the plane (fewer than two independent samples)."""
    w = np.ones(len(u)) if weights is None else np.asarray(weights, dtype=float)
    A = np.einsum("j,ja,jb->ab", w, u, u)
    if len(u) < 2 or np.linalg.matrix_rank(A) < 2:
        return np.full((2, 2), np.nan)
    B = np.einsum("j,ja,jb->ab", w, u, c_p)  # sum w u c_pᵀ
    return np.linalg.solve(A, B).T  # M A = sum w c_p uᵀ, A symmetric


def fit_M(w: np.ndarray, scale: np.ndarray, samples: ExactSamples, bandwidth: float = BANDWIDTH) -> Fit:
    """The windowed least-squares fit of every neuron (module docstring).

    Args:
        w: sensory weights (n, 2) [alpha rad, d m].
        scale: the EKM's input scaling (1 / alpha_scale_rad, 1 / d_scale_m).
        samples: :func:`exact_samples`.
        bandwidth: the window's width h in the scaled input space, > 0.
    """
    if not bandwidth > 0:
        raise ValueError(f"bandwidth must be > 0, got {bandwidth!r}")
    u = samples.v * scale
    wu = np.asarray(w, dtype=float) * scale
    n = len(wu)
    M = np.empty((n, 2, 2))
    n_eff = np.empty(n)
    nearest = np.empty(n)
    for i in range(n):  # one neuron at a time: (N,) temporaries, not (n, N)
        r2 = ((u - wu[i]) ** 2).sum(axis=1)
        r2_min = float(r2.min())
        g = np.exp(-(r2 - r2_min) / (2.0 * bandwidth * bandwidth))
        M[i] = lstsq_M(u, samples.c_p, g)
        n_eff[i] = g.sum() ** 2 / (g * g).sum()
        nearest[i] = math.sqrt(r2_min)
    return Fit(M, n_eff, nearest)


def ideal_map(template: EKM, model: MotionModel, period_steps: int, beta: float, *,
              bandwidth: float = BANDWIDTH, command_step: float = COMMAND_STEP) -> tuple[EKM, Fit]:
    """A new indirect EKM with ``template``'s settings, c* and w_i, and every M_i the
    exact fit at w_i (:func:`fit_M`); its step count is 0 (it is not trained)."""
    ekm = EKM(template.config, "indirect", template.c_star, np.random.default_rng(0))
    ekm.w = np.array(template.w, dtype=float)
    fit = fit_M(ekm.w, input_scale(ekm), exact_samples(model, period_steps, beta, command_step), bandwidth)
    if np.isnan(fit.M).any():
        raise ValueError("a neuron's window holds too few samples to fit M (bandwidth too small?)")
    ekm.M = fit.M.copy()
    ekm.step = 0
    return ekm, fit


def input_scale(ekm: EKM) -> np.ndarray:
    """The scaling of Eq. 1's input, u = (alpha, d) * this (``EKM.control``)."""
    return np.array([1.0 / ekm.config.alpha_scale_rad, 1.0 / ekm.config.d_scale_m])


def zero_row(ekm: EKM, below_m: float | None = None) -> np.ndarray:
    """Set the outputs M_i of the d_i = 0 row to zero, and nothing else; returns the
    indices set (sorted). The row is the ``cols`` neurons with the smallest d_i (ties
    broken by index): the initial grid's d_i = 0 row, and in a trained map the neurons
    the smallest moves pulled nearest d = 0 (its lattice's first row spreads over tens of
    mm). With ``below_m`` [m]: every neuron with d_i below it instead."""
    if ekm.method != "indirect":
        raise ValueError("zero_row needs an indirect map (M_i)")
    if below_m is None:
        idx = np.sort(np.argsort(ekm.w[:, 1], kind="stable")[: ekm.config.cols])
    else:
        idx = np.flatnonzero(ekm.w[:, 1] < below_m)
    ekm.M[idx] = 0.0
    return idx


def pivot_gain(M: np.ndarray, alpha_scale_rad: float) -> np.ndarray:
    """The turn an M commands per radian of bearing as d -> 0: (c_right - c_left) / 2
    per rad [speed units / rad] of c_p = M (alpha / alpha_scale_rad, 0). ``M`` (..., 2, 2).
    Exact kinematics pivot by 2 alpha, 8.27 units/rad for the Khepera at 1.024 s."""
    M = np.asarray(M, dtype=float)
    return (M[..., 1, 0] - M[..., 0, 0]) / (2.0 * alpha_scale_rad)
