"""Compiled kernels of the EKM (hybridnav/control/ekm.py): winner (Eqs. 2-4), control
(Eq. 5) and the online update (Eqs. 6-8) on the map's arrays.

Each kernel performs the floating-point operations of the numpy code in ``EKM`` (the
``_*_numpy`` methods, kept as the reference) in the same order, so a map trained either way
has the same bytes (tests/test_kernels.py). Two things make that hold:

- ``exp`` and ``abs`` are libm's and exact, as numpy's are for float64 (checked there);
- numpy's matmul of a 2 x 2 matrix and a 2-vector (Eqs. 1, 5 and 8) rounds as
  ``fma(m0, u0, m1 * u1)`` on a CPU with FMA and ``m0 * u0 + m1 * u1`` on one without.
  :func:`matmul_mode` finds out which, once, from numpy itself, and the kernels compute
  the same; if numpy rounds in neither way, ``EKM`` keeps to its numpy code.

Arrays: ``wa``, ``wd`` (n,): alpha_i [rad] and d_i [m] (``wT`` (2, n): both); ``M``
(n, 2, 2) or ``c`` (n, 2);
the neighbour lists as padded rows ``nbr_idx`` (n, L) int64, ``nbr_d2`` (n, L) squared
lattice distances, ``nbr_len`` (n,) int64.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

from hybridnav.core._jit import fma, njit

PLAIN, FMA_FIRST, FMA_SECOND = 0, 1, 2  # the roundings of a 2-term dot product (_dot2)


def _fma_exact(a: float, b: float, c: float) -> float:
    return float(Fraction(a) * Fraction(b) + Fraction(c))


def matmul_mode(n_probes: int = 64) -> int | None:
    """How numpy's matmul rounds ``M @ u`` for a 2 x 2 ``M`` and a 2-vector ``u``, and for
    a stack (m, 2, 2) @ (2,): PLAIN, FMA_FIRST (``fma(m0, u0, m1 * u1)``) or FMA_SECOND
    (``fma(m1, u1, m0 * u0)``); None if the two shapes differ or neither matches."""
    rng = np.random.default_rng(20020715)
    M = rng.normal(0.0, 5.0, size=(n_probes, 2, 2))
    u = rng.normal(0.0, 1.0, size=(n_probes, 2))
    single = np.array([M[i] @ u[i] for i in range(n_probes)])
    stacked = np.stack([M @ u[i] for i in range(n_probes)], axis=1)  # (n, n_probes, 2)
    candidates = {
        PLAIN: lambda a, b, u0, u1: a * u0 + b * u1,
        FMA_FIRST: lambda a, b, u0, u1: _fma_exact(a, u0, b * u1),
        FMA_SECOND: lambda a, b, u0, u1: _fma_exact(b, u1, a * u0),
    }
    for mode, f in candidates.items():
        ok = True
        for i in range(n_probes):
            u0, u1 = float(u[i, 0]), float(u[i, 1])
            for r in range(2):
                a, b = float(M[i, r, 0]), float(M[i, r, 1])
                want = f(a, b, u0, u1)
                if single[i, r] != want or stacked[i, i, r] != want:
                    ok = False
                    break
            if not ok:
                break
        if ok:
            return mode
    return None


@njit
def _dot2(a, b, u0, u1, mode):
    """a u0 + b u1, rounded as numpy's matmul rounds it (``mode``, see matmul_mode)."""
    if mode == FMA_FIRST:
        return fma(a, u0, b * u1)
    if mode == FMA_SECOND:
        return fma(b, u1, a * u0)
    return a * u0 + b * u1


@njit
def winner(wa, wd, alpha, d, by_count, k, tol, gamma_alpha, gamma_d):
    """The winning neuron for input (alpha, d) (Eqs. 2-4), as ``EKM._winner_numpy``: -1
    when that raises (no neuron comparable, i.e. non-finite weights or input).

    by_count: A(alpha) holds the k neurons nearest in angle and every neuron tied with the
    k-th; else those within ``tol`` of the nearest angle."""
    n = wa.shape[0]
    if by_count:
        if k > n:
            k = n
        # the k-th smallest |alpha - alpha_i| (np.partition's value): the k smallest kept
        # sorted in `best`; a NaN compares false and is never kept, as partition sorts it last
        best = np.empty(k)
        m = 0
        for i in range(n):
            x = abs(wa[i] - alpha)
            if x != x:
                continue
            if m < k:
                j = m
                m += 1
            elif x < best[k - 1]:
                j = k - 1
            else:
                continue
            while j > 0 and best[j - 1] > x:
                best[j] = best[j - 1]
                j -= 1
            best[j] = x
        if m < k:
            return -1
        lim = best[k - 1]
    else:
        k0 = -1
        lo = math.inf
        for i in range(n):  # np.argmin: the first minimum, or the first NaN
            x = abs(wa[i] - alpha)
            if x != x:
                k0 = i
                lo = x
                break
            if x < lo or k0 < 0:
                k0 = i
                lo = x
        lim = lo + tol
        size = 0
        for i in range(n):
            if abs(wa[i] - alpha) <= lim:
                size += 1
        if size == 1:
            return k0
    kbest = -1
    sbest = 0.0
    for i in range(n):  # A(alpha) in index order, then np.argmin over it
        da = abs(wa[i] - alpha)
        if da <= lim:  # Eq. 4
            dd = wd[i] - d
            s = gamma_alpha * (da * da) + gamma_d * (dd * dd)  # Eq. 3
            if s != s:
                return i
            if kbest < 0 or s < sbest:
                kbest = i
                sbest = s
    return kbest


# par, the map's settings as one array (fewer arguments: each costs a call ~0.1 us):
# (by_count, K, tolerance [rad], gamma_alpha, gamma_d, s_alpha, s_d, c_star, cutoff, mode,
# then EKM+'s (issue 27): rls (1: output_rule rls), rls_forgetting, stop_tolerance_m,
# far_scale (1: on), far_clamp (1: on))
BY_COUNT, K, TOL, GAMMA_ALPHA, GAMMA_D, S_ALPHA, S_D, C_STAR, CUTOFF, MODE = range(10)
RLS, LAM, STOP_TOL, FAR_SCALE, FAR_CLAMP = range(10, 15)


@njit
def winner_par(wT, par, alpha, d):
    """``winner`` of the map ``wT`` = (alpha_i; d_i), shape (2, n), with settings ``par``."""
    return winner(wT[0], wT[1], alpha, d, par[BY_COUNT] != 0.0, int(par[K]), par[TOL],
                  par[GAMMA_ALPHA], par[GAMMA_D])


@njit
def control_indirect(wT, M, par, alpha, d, b):
    """(c_p left, c_p right, winner) of the indirect map (Eq. 5): M_k u, or M_k w_k when
    M_k u is not realisable (|c| > c_star); winner -1 as in ``winner``. EKM+: ``b`` (n, 2),
    or empty: each neuron's output offset, c = M_k u + b_k (``output_offset``)."""
    wa, wd = wT[0], wT[1]
    s_alpha, s_d, c_star, mode = par[S_ALPHA], par[S_D], par[C_STAR], int(par[MODE])
    kw = winner_par(wT, par, alpha, d)
    if kw < 0:
        return 0.0, 0.0, kw
    if d < par[STOP_TOL]:  # EKM+ stop tolerance (0: never)
        return 0.0, 0.0, kw
    if par[FAR_CLAMP] != 0.0 and d > wd[kw]:  # EKM+: a far target, clamped to d_k
        d = wd[kw]
    u0, u1 = alpha * s_alpha, d * s_d
    c0 = _dot2(M[kw, 0, 0], M[kw, 0, 1], u0, u1, mode)
    c1 = _dot2(M[kw, 1, 0], M[kw, 1, 1], u0, u1, mode)
    offset = b.shape[0] > 0
    if offset:
        c0, c1 = c0 + b[kw, 0], c1 + b[kw, 1]
    if abs(c0) <= c_star and abs(c1) <= c_star:
        return c0, c1, kw
    if par[FAR_SCALE] != 0.0:  # EKM+: M_k u_p scaled uniformly to c*
        f = c_star / max(abs(c0), abs(c1))
        return c0 * f, c1 * f, kw
    u0, u1 = wa[kw] * s_alpha, wd[kw] * s_d  # Eq. 5 fallback: M_k w_k
    c0 = _dot2(M[kw, 0, 0], M[kw, 0, 1], u0, u1, mode)
    c1 = _dot2(M[kw, 1, 0], M[kw, 1, 1], u0, u1, mode)
    if offset:
        return c0 + b[kw, 0], c1 + b[kw, 1], kw
    return c0, c1, kw


@njit
def train(wT, M, c, nbr_idx, nbr_d2, nbr_len, par, v_alpha, v_d, cp0, cp1, eta, coef,
          learn_alpha, P, pin, b):
    """One online update (Eqs. 6-8) in place, as ``EKM._train_numpy``; returns the winner
    for v (or -1 as in ``winner``, with nothing changed).

    ``coef`` is -1 / (2 sigma²), so G(k, i) = exp(coef · |r_k - r_i|²); the neurons with
    G >= cutoff (a prefix of k's neighbour list, which is sorted by distance) move by
    eta G. ``M`` is used when it has rows (indirect), else ``c`` (direct).

    EKM+: ``pin`` (n,) bool, or empty: pinned neurons (the stop row) are never updated;
    with ``par[RLS]`` the outputs follow recursive least squares (:func:`_rls_indirect`,
    :func:`_rls_direct`) on the inverse covariances ``P`` (n, 2, 2) instead of Eq. 8; with
    ``b`` (n, 2) not empty (``output_offset``) the indirect output is M_i u + b_i, trained
    as the input (u, 1) (RLS: ``P`` (n, 3, 3), :func:`_rls_offset`)."""
    wa, wd = wT[0], wT[1]
    cutoff, s_alpha, s_d, mode = par[CUTOFF], par[S_ALPHA], par[S_D], int(par[MODE])
    kw = winner_par(wT, par, v_alpha, v_d)
    if kw < 0:
        return kw
    L = nbr_len[kw]
    m = 0
    for j in range(L):  # np.count_nonzero(g >= cutoff) over the whole list
        if math.exp(nbr_d2[kw, j] * coef) >= cutoff:
            m += 1
    vs0, vs1 = v_alpha * s_alpha, v_d * s_d
    indirect = M.shape[0] > 0
    pinned = pin.shape[0] > 0
    rls = par[RLS] != 0.0
    lam = par[LAM]
    offset = b.shape[0] > 0
    for j in range(m):
        i = nbr_idx[kw, j]
        if pinned and pin[i]:
            continue
        g = math.exp(nbr_d2[kw, j] * coef)
        eg = eta * g
        if learn_alpha:
            wa[i] = wa[i] + eg * (v_alpha - wa[i])  # Eq. 6
        wd[i] = wd[i] + eg * (v_d - wd[i])
        if rls:
            if offset:
                _rls_offset(M, b, P, i, g, 1.0 - (1.0 - lam) * g, vs0, vs1, cp0, cp1, mode)
            elif indirect:
                _rls_indirect(M, P, i, g, 1.0 - (1.0 - lam) * g, vs0, vs1, cp0, cp1, mode)
            else:
                _rls_direct(c, P, i, g, 1.0 - (1.0 - lam) * g, cp0, cp1)
        elif offset:  # Eq. 8 on (M_i, b_i) with the input (v, 1)
            e0 = (cp0 - (_dot2(M[i, 0, 0], M[i, 0, 1], vs0, vs1, mode) + b[i, 0])) * eg
            e1 = (cp1 - (_dot2(M[i, 1, 0], M[i, 1, 1], vs0, vs1, mode) + b[i, 1])) * eg
            M[i, 0, 0] = M[i, 0, 0] + e0 * vs0
            M[i, 0, 1] = M[i, 0, 1] + e0 * vs1
            M[i, 1, 0] = M[i, 1, 0] + e1 * vs0
            M[i, 1, 1] = M[i, 1, 1] + e1 * vs1
            b[i, 0] = b[i, 0] + e0
            b[i, 1] = b[i, 1] + e1
        elif indirect:  # Eq. 8: M_i += eta G (c_p - M_i v) v^T
            e0 = (cp0 - _dot2(M[i, 0, 0], M[i, 0, 1], vs0, vs1, mode)) * eg
            e1 = (cp1 - _dot2(M[i, 1, 0], M[i, 1, 1], vs0, vs1, mode)) * eg
            M[i, 0, 0] = M[i, 0, 0] + e0 * vs0
            M[i, 0, 1] = M[i, 0, 1] + e0 * vs1
            M[i, 1, 0] = M[i, 1, 0] + e1 * vs0
            M[i, 1, 1] = M[i, 1, 1] + e1 * vs1
        else:  # direct: c_i += eta G (c_p - c_i)
            c[i, 0] = c[i, 0] + eg * (cp0 - c[i, 0])
            c[i, 1] = c[i, 1] + eg * (cp1 - c[i, 1])
    return kw


@njit
def _rls_indirect(M, P, i, g, lam_i, u0, u1, cp0, cp1, mode):
    """Recursive least squares on neuron i's M_i for the sample (u, c_p) of weight g:
    K = g P u / (lam_i + g uᵀ P u), M_i += (c_p - M_i u) Kᵀ, P_i = (P_i - K (P u)ᵀ) / lam_i
    (as ``EKM._rls_numpy``)."""
    e0 = cp0 - _dot2(M[i, 0, 0], M[i, 0, 1], u0, u1, mode)
    e1 = cp1 - _dot2(M[i, 1, 0], M[i, 1, 1], u0, u1, mode)
    pu0 = _dot2(P[i, 0, 0], P[i, 0, 1], u0, u1, mode)
    pu1 = _dot2(P[i, 1, 0], P[i, 1, 1], u0, u1, mode)
    den = lam_i + g * (u0 * pu0 + u1 * pu1)
    k0, k1 = g * pu0 / den, g * pu1 / den
    M[i, 0, 0] = M[i, 0, 0] + e0 * k0
    M[i, 0, 1] = M[i, 0, 1] + e0 * k1
    M[i, 1, 0] = M[i, 1, 0] + e1 * k0
    M[i, 1, 1] = M[i, 1, 1] + e1 * k1
    P[i, 0, 0] = (P[i, 0, 0] - k0 * pu0) / lam_i
    P[i, 0, 1] = (P[i, 0, 1] - k0 * pu1) / lam_i
    P[i, 1, 0] = (P[i, 1, 0] - k1 * pu0) / lam_i
    P[i, 1, 1] = (P[i, 1, 1] - k1 * pu1) / lam_i


@njit
def _rls_offset(M, b, P, i, g, lam_i, u0, u1, cp0, cp1, mode):
    """``_rls_indirect`` with the input (u0, u1, 1) and the output (M_i | b_i), P_i 3 x 3
    (as ``EKM._rls_numpy``)."""
    e0 = cp0 - (_dot2(M[i, 0, 0], M[i, 0, 1], u0, u1, mode) + b[i, 0])
    e1 = cp1 - (_dot2(M[i, 1, 0], M[i, 1, 1], u0, u1, mode) + b[i, 1])
    pu0 = _dot2(P[i, 0, 0], P[i, 0, 1], u0, u1, mode) + P[i, 0, 2]
    pu1 = _dot2(P[i, 1, 0], P[i, 1, 1], u0, u1, mode) + P[i, 1, 2]
    pu2 = _dot2(P[i, 2, 0], P[i, 2, 1], u0, u1, mode) + P[i, 2, 2]
    den = lam_i + g * (u0 * pu0 + u1 * pu1 + pu2)
    k0, k1, k2 = g * pu0 / den, g * pu1 / den, g * pu2 / den
    M[i, 0, 0] = M[i, 0, 0] + e0 * k0
    M[i, 0, 1] = M[i, 0, 1] + e0 * k1
    b[i, 0] = b[i, 0] + e0 * k2
    M[i, 1, 0] = M[i, 1, 0] + e1 * k0
    M[i, 1, 1] = M[i, 1, 1] + e1 * k1
    b[i, 1] = b[i, 1] + e1 * k2
    P[i, 0, 0] = (P[i, 0, 0] - k0 * pu0) / lam_i
    P[i, 0, 1] = (P[i, 0, 1] - k0 * pu1) / lam_i
    P[i, 0, 2] = (P[i, 0, 2] - k0 * pu2) / lam_i
    P[i, 1, 0] = (P[i, 1, 0] - k1 * pu0) / lam_i
    P[i, 1, 1] = (P[i, 1, 1] - k1 * pu1) / lam_i
    P[i, 1, 2] = (P[i, 1, 2] - k1 * pu2) / lam_i
    P[i, 2, 0] = (P[i, 2, 0] - k2 * pu0) / lam_i
    P[i, 2, 1] = (P[i, 2, 1] - k2 * pu1) / lam_i
    P[i, 2, 2] = (P[i, 2, 2] - k2 * pu2) / lam_i


@njit
def _rls_direct(c, P, i, g, lam_i, cp0, cp1):
    """The same with input 1 (the direct map's c_i: a forgetting weighted mean); the scalar
    P is ``P[i, 0, 0]``."""
    p = P[i, 0, 0]
    k = g * p / (lam_i + g * p)
    c[i, 0] = c[i, 0] + k * (cp0 - c[i, 0])
    c[i, 1] = c[i, 1] + k * (cp1 - c[i, 1])
    P[i, 0, 0] = (p - k * p) / lam_i


MATMUL_MODE = matmul_mode()
