"""The Extended Kohonen Map for target reaching (paper §2.2-2.3, Eqs. 1-8).

The winner search, Eq. 5 and the update run as compiled kernels on the map's arrays
(hybridnav/control/_ekm_kernels.py, numba); the numpy methods ``_winner_numpy``,
``_control_numpy`` and ``_train_numpy`` are the reference they are held to, byte for byte.

One lattice of ``rows × cols`` neurons. Neuron i has a sensory weight
``w_i = (alpha_i [rad], d_i [m])`` and an output weight:

- indirect mapping (the paper's method): a 2 × 2 control-parameter matrix ``M_i`` and
  ``c_p = M_k u_p`` (Eq. 1 applied locally, Eq. 5);
- direct mapping (the baseline of [17, 35]): a motor vector ``c_i`` and ``c_p = c_k``.

The linear model sees the input scaled by ``(alpha_scale_rad, d_scale_m)``:
``c_p = M_k (alpha/alpha_scale_rad, d/d_scale_m)ᵀ``. This is a change of units of ``M`` only
(the paper's Eq. 1 holds with ``M diag(1/alpha_scale_rad, 1/d_scale_m)``), but gradient
descent (Eq. 8) moves each column of ``M`` in proportion to its scaled input, so the scale
sets how fast each column learns: ``configs/paper.yaml`` takes (1 rad, 0.16 m), with which
the bearing column (the turn) is learnt; with π it hardly moves
(benchmarks/studies/ideal_map/ideal_map_results.md, search phase Q). Commands are in Khepera speed
units (float; the motor boundary rounds them).

Snapshots are ``.npz`` files written with fixed zip timestamps, so the same run gives the
same bytes; they carry the config that made them (JSON) and the training step.
"""

from __future__ import annotations

import io
import json
import math
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from hybridnav.core.config import from_dict, rng, to_dict
from hybridnav.core.errors import DataError

Method = Literal["indirect", "direct"]
_NO_M, _NO_C = np.zeros((0, 2, 2)), np.zeros((0, 2))  # for the kernels: the method's other output
_NO_PIN = np.zeros(0, dtype=np.bool_)  # for the kernels: no pinned neuron (EKM+ stop_row off)
_K = None  # hybridnav.control._ekm_kernels once a map first computes (see _kernels)


def _kernels():
    """The compiled kernels, imported when a map first computes: loading numba costs a
    process about a second, which one that only reads snapshots (a figure) never pays."""
    global _K
    if _K is None:
        from hybridnav.control import _ekm_kernels

        _K = _ekm_kernels
    return _K


@dataclass(frozen=True)
class EKMConfig:
    """EKM hyper-parameters (configs/paper.yaml: ``ekm``). Same values for both methods.

    Every default is the shipped value (``configs/paper.yaml``'s ``ekm``), so a map built
    without the config is the paper run's map (tests/test_config.py holds them equal)."""

    rows: int = field(default=15, metadata=rng(min=1, max=200))  # lattice rows (d axis)
    cols: int = field(default=15, metadata=rng(min=1, max=200))  # lattice columns (alpha axis)
    d_init_max_m: float = field(default=0.1, metadata=rng(gt=0))  # initial d grid [0, this] [m]
    alpha_scale_rad: float = field(default=1.0, metadata=rng(gt=0))  # input scaling of M [rad]
    d_scale_m: float = field(default=0.16, metadata=rng(gt=0))  # input scaling of M [m]
    gamma_alpha: float = field(default=1.0, metadata=rng(min=0))  # Eq. 3 [1/rad²]
    gamma_d: float = field(default=100.0, metadata=rng(min=0))  # Eq. 3 [1/m²]
    # Eq. 4 defines A(alpha) only by "every member's |alpha - alpha_i| is no larger than any
    # non-member's". Two faithful readings (DESIGN.md §10): "count", the a_set_k neurons
    # nearest in angle (its width adapts to the map's density), or "tolerance", those
    # within alpha_tolerance_rad of the best angular match.
    a_set: Literal["count", "tolerance"] = "count"
    a_set_k: int = field(default=8, metadata=rng(min=1))  # "count": |A(alpha)| [neurons]
    alpha_tolerance_rad: float = field(default=0.05, metadata=rng(min=0))  # "tolerance" [rad]
    eta_start: float = field(default=0.1, metadata=rng(gt=0, max=1))  # learning rate at step 0
    eta_end: float = field(default=0.03, metadata=rng(gt=0, max=1))  # ... at schedule_steps
    sigma_start: float = field(default=0.7, metadata=rng(gt=0))  # Gaussian width [lattice units]
    sigma_end: float = field(default=0.3, metadata=rng(gt=0))
    schedule_steps: int = field(default=100_000, metadata=rng(min=1))  # exponential decay length
    neighbourhood_cutoff: float = field(default=1e-3, metadata=rng(min=0, lt=1))  # G below -> 0
    # Output weights at the start, drawn from the seed (every entry of M_i or c_i):
    # "normal", N(0, init_output_std²), or "uniform", U[-init_output_max, init_output_max].
    # The direct map's commands only ever move toward commands it already holds (Δc_i ∝
    # c_k − c_i), so its initial spread bounds the speeds it can learn.
    init_output_dist: Literal["normal", "uniform"] = "normal"
    init_output_std: float = field(default=10.0, metadata=rng(min=0))  # "normal" [units]
    init_output_max: float = field(default=25.0, metadata=rng(min=0))  # "uniform" [units]
    learn_alpha_min_d_m: float = field(default=0.0, metadata=rng(min=0))  # displacements shorter than this do not train w's alpha [m]
    # ---- EKM+ (issue 27): extensions beyond the paper. Each default is the paper's
    # behaviour and is left out of the config's dict (fingerprints, snapshot headers) while
    # it holds it; README "Decisions", "EKM+" says what each one is for.
    # The output rule of the M_i (c_i): "lms", Eq. 8's gradient step; "rls", recursive least
    # squares: each neuron's M_i becomes the exact minimiser of Eq. 7 summed over its
    # samples, each weighted by G(k, i), older ones discounted by 1 - (1 - rls_forgetting) G.
    output_rule: Literal["lms", "rls"] = field(default="lms", metadata=rng(omit_default=True))
    rls_forgetting: float = field(default=0.99, metadata=rng(gt=0, max=1, omit_default=True))
    rls_p0: float = field(default=10.0, metadata=rng(gt=0, omit_default=True))  # P_i at the start (x I)
    # Structural stop: lattice row 0 is pinned at d_i = 0, alpha_i on the grid, zero output;
    # it still competes by Eqs. 2-4 (and wins training moves), and is never updated.
    stop_row: bool = field(default=False, metadata=rng(omit_default=True))
    # Stop tolerance: c_p = 0 when the input's d is below this [m] (0: off), a goal checker.
    stop_tolerance_m: float = field(default=0.0, metadata=rng(min=0, omit_default=True))
    # Eq. 5 when M_k u_p is not realisable: False, the paper's fallback M_k w_k; True, M_k u_p
    # scaled uniformly to the limit c* (the wheel ratio, hence the arc, kept).
    far_scale: bool = field(default=False, metadata=rng(omit_default=True))
    # A far target (d beyond the winner's d_k): False, Eq. 5 sees u_p = (alpha, d); True, it
    # sees (alpha, d_k), the one-step move toward the target's bearing as far as the winner
    # reaches (with far_scale, scaled to c* when beyond it).
    far_clamp: bool = field(default=False, metadata=rng(omit_default=True))
    # Indirect only: each neuron's output is affine, c = M_i u + b_i (b_i from 0, trained with
    # M_i as the input (u, 1) by the output rule): the local linear map of Ritter, Martinetz
    # & Schulten, c_i + A_i (u - w_i). Eq. 1 has no offset; near d = 0 the exact command is a
    # pivot affine in alpha (hybridnav/control/ideal.py), which M_i u matches at one alpha_i.
    output_offset: bool = field(default=False, metadata=rng(omit_default=True))
    # No stop far from the target: with the stop tolerance as the goal checker, a command whose
    # larger wheel is below this [speed units] while d >= stop_tolerance_m (so that beta c_p
    # would round to the paper's stop there) is scaled up uniformly to it, the wheel ratio
    # kept (0: off, the paper's stop wherever the command rounds to zero). 1.25 = one speed
    # unit after Eq. 10's beta 0.8. Needs stop_tolerance_m > 0, or the map would never stop.
    min_command_units: float = field(default=0.0, metadata=rng(min=0, omit_default=True))

    def problem(self) -> str | None:
        """What is inconsistent between the keys (None: nothing)."""
        if self.min_command_units > 0 and self.stop_tolerance_m <= 0:
            return (f"min_command_units: {self.min_command_units} needs stop_tolerance_m > 0 (the "
                    "tolerance is then the only stop)")
        return None

    def validate(self, where: str) -> None:  # called by the config loader (core/config.from_dict)
        from hybridnav.core.errors import ConfigError

        if (p := self.problem()) is not None:
            raise ConfigError(f"{where}.{p}")


class EKM:
    """An Extended Kohonen Map, indirect (``M_i``) or direct (``c_i``) output.

    Args:
        config: hyper-parameters.
        method: ``"indirect"`` or ``"direct"``.
        c_star: realisable command limit c* [speed units] of Eq. 5.
        rng: Generator for the output-weight initialisation (not kept).
    """

    def __init__(self, config: EKMConfig, method: Method, c_star: float, rng: np.random.Generator):
        if method not in ("indirect", "direct"):
            raise ValueError(f"method must be 'indirect' or 'direct', got {method!r}")
        if (p := config.problem()) is not None:
            raise ValueError(f"ekm.{p}")
        self.config = config
        self.method = method
        self.c_star = float(c_star)
        self.step = 0  # training steps: updates applied, plus moves skipped (skip())
        n = config.rows * config.cols
        rr, cc = np.meshgrid(np.arange(config.rows), np.arange(config.cols), indexing="ij")
        self.lattice = np.stack([rr.ravel(), cc.ravel()], axis=1).astype(float)  # (n, 2)
        diff = self.lattice[:, None, :] - self.lattice[None, :, :]
        self._lat_d2 = (diff**2).sum(-1)  # squared lattice distances (n, n)
        # w_i on a regular grid over alpha in [-pi, pi] (columns) and d in [0, d_max] (rows)
        alphas = np.linspace(-math.pi, math.pi, config.cols)
        ds = np.linspace(0.0, config.d_init_max_m, config.rows)
        self.w = np.stack([alphas[cc.ravel()], ds[rr.ravel()]], axis=1)  # (n, 2), see w below
        shape = (n, 2, 2) if method == "indirect" else (n, 2)
        if config.init_output_dist == "uniform":
            a = config.init_output_max
            out = rng.uniform(-a, a, size=shape) if a > 0 else np.zeros(shape)
        else:
            s = config.init_output_std
            out = rng.normal(0.0, s, size=shape) if s > 0 else np.zeros(shape)
        # EKM+ stop_row: row 0 pinned at d = 0 (the grid's first row) with zero output; the
        # draw above is unchanged, so the other neurons start as without it
        self._pin = (rr.ravel() == 0) if config.stop_row else _NO_PIN
        if config.stop_row:
            out[self._pin] = 0.0
        self.M, self.c = (out, None) if method == "indirect" else (None, out)
        # EKM+ output_rule rls: each neuron's inverse input covariance (direct: P[i, 0, 0])
        offset = config.output_offset and method == "indirect"
        dim = 3 if offset else 2  # RLS's input: (u, 1) with the offset
        self.P = (np.tile(np.eye(dim) * config.rls_p0, (n, 1, 1)) if config.output_rule == "rls"
                  else _NO_M)
        self.b = np.zeros((n, 2)) if offset else _NO_C  # EKM+ output_offset: b_i
        self._scale = np.array([1.0 / config.alpha_scale_rad, 1.0 / config.d_scale_m])
        self._s_alpha, self._s_d = self._scale.tolist()  # the same, as floats (kernels)
        # Neighbours of each neuron within the widest Gaussian's cutoff radius: G(k, i) is
        # below neighbourhood_cutoff outside it for every sigma of the schedule, so the
        # update touches only these (the result is the same as over the whole lattice).
        sig = max(config.sigma_start, config.sigma_end)
        cut = config.neighbourhood_cutoff
        r2 = np.inf if cut <= 0 else 2.0 * sig * sig * np.log(1.0 / cut)
        # Each list is sorted by lattice distance, so the neurons above the cutoff for the
        # current sigma are a prefix of it (the update takes a slice, not a mask).
        self._nbr, self._nbr_d2 = [], []
        for k in range(n):
            idx = np.nonzero(self._lat_d2[k] <= r2)[0]
            idx = idx[np.argsort(self._lat_d2[k, idx], kind="stable")]
            self._nbr.append(idx)
            self._nbr_d2.append(self._lat_d2[k, idx])
        # the same lists as padded rows, for the compiled kernels (hybridnav/control/_ekm_kernels.py)
        self._nbr_len = np.array([len(i) for i in self._nbr], dtype=np.int64)
        width = int(self._nbr_len.max())
        self._nbr_idx = np.zeros((n, width), dtype=np.int64)
        self._nbr_d2_pad = np.zeros((n, width))
        for k in range(n):
            self._nbr_idx[k, :self._nbr_len[k]] = self._nbr[k]
            self._nbr_d2_pad[k, :self._nbr_len[k]] = self._nbr_d2[k]
        self._par_of = None  # the (config, c_star) that _par was made of

    @property
    def w(self) -> np.ndarray:
        """Sensory weights w_i = (alpha_i, d_i), shape (n, 2). Stored column-wise (one
        contiguous array per component, which makes the winner search ~35 % faster);
        this is a writable view of that storage."""
        return self._wT.T

    @w.setter
    def w(self, value) -> None:
        self._wT = np.ascontiguousarray(np.asarray(value, dtype=float).T)
        self._wa, self._wd = self._wT  # views: alpha_i and d_i

    def _par(self, K) -> np.ndarray:
        """The settings as the kernels take them (``_ekm_kernels.BY_COUNT`` ... ``MODE``),
        from the current config (which a caller may replace) and c_star."""
        cfg = self.config
        if self._par_of != (cfg, self.c_star):
            self._par_arr = np.array([cfg.a_set == "count", cfg.a_set_k, cfg.alpha_tolerance_rad,
                                      cfg.gamma_alpha, cfg.gamma_d, self._s_alpha, self._s_d,
                                      self.c_star, cfg.neighbourhood_cutoff, K.MATMUL_MODE,
                                      cfg.output_rule == "rls", cfg.rls_forgetting,
                                      cfg.stop_tolerance_m, cfg.far_scale, cfg.far_clamp],
                                     dtype=float)
            self._par_of = (cfg, self.c_star)
        return self._par_arr

    # ------------------------------------------------------------------ Eqs. 2-4
    def winner(self, alpha: float, d: float) -> int:
        """Index k of the winning neuron for input (alpha [rad], d [m]) (Eqs. 2-4).

        A(alpha) (Eq. 4, direction has priority) holds the ``a_set_k`` neurons with the
        smallest |alpha - alpha_i| and every neuron tied with the K-th, as in a column of
        the initial grid (``a_set: count``), or those whose |alpha - alpha_i| is within
        ``alpha_tolerance_rad`` of the smallest one (``a_set: tolerance``). Either way no member is further in angle than
        a non-member. The winner minimises gamma_alpha (alpha - alpha_i)² +
        gamma_d (d - d_i)² over A(alpha) (Eqs. 2-3). Angles are compared as the paper
        writes them, |alpha - alpha_i| without wrapping: a target at 3.1 rad is far from a
        neuron at -3.1 rad, as the separate clusters at ±3 rad of Fig. 6 are.
        """
        K = _K or _kernels()
        if K.MATMUL_MODE is None:  # numpy's matmul rounds in a way the kernels do not know
            return self._winner_numpy(alpha, d)
        k = K.winner_par(self._wT, self._par(K), float(alpha), float(d))
        if k < 0:
            raise ValueError(f"EKM winner: no neuron comparable with input ({alpha}, {d})")
        return k

    def _winner_numpy(self, alpha: float, d: float) -> int:
        """``winner`` in numpy: the reference the compiled kernel is held to."""
        da = np.abs(self._wa - alpha)
        cfg = self.config
        if cfg.a_set == "count":
            k = min(cfg.a_set_k, da.size)
            kth = np.partition(da, k - 1)[k - 1]  # the K-th smallest angular difference
            a_set = (da <= kth).nonzero()[0]  # Eq. 4
        else:
            k0 = da.argmin()
            a_set = (da <= da[k0] + cfg.alpha_tolerance_rad).nonzero()[0]  # Eq. 4
            if a_set.size == 1:
                return int(k0)
        dd = self._wd.take(a_set) - d
        da_a = da.take(a_set)
        score = cfg.gamma_alpha * (da_a * da_a) + cfg.gamma_d * (dd * dd)  # Eq. 3
        return int(a_set[score.argmin()])

    # ------------------------------------------------------------------ Eq. 5
    def control(self, alpha: float, d: float) -> tuple[np.ndarray, int]:
        """Motor command c_p [speed units] for input u_p = (alpha, d), and the winner k."""
        K = _K or _kernels()
        if K.MATMUL_MODE is None:
            return self._control_numpy(alpha, d)
        if self.method == "direct":
            k = self.winner(alpha, d)
            if d < self.config.stop_tolerance_m:  # EKM+ stop tolerance
                return np.zeros(2), k
            if self.config.min_command_units:
                return self._no_far_stop(self.c[k].copy(), d), k
            return self.c[k].copy(), k
        c0, c1, k = K.control_indirect(self._wT, self.M, self._par(K), float(alpha), float(d),
                                       self.b)
        if k < 0:
            raise ValueError(f"EKM winner: no neuron comparable with input ({alpha}, {d})")
        if self.config.min_command_units:
            return self._no_far_stop(np.array([c0, c1]), d), k
        return np.array([c0, c1]), k

    def _no_far_stop(self, c_p: np.ndarray, d: float) -> np.ndarray:
        """EKM+ ``min_command_units``: far from the target (d >= the stop tolerance), a
        non-zero command below the floor scaled up to it, wheel ratio kept."""
        floor = self.config.min_command_units
        big = max(abs(float(c_p[0])), abs(float(c_p[1])))
        if d >= self.config.stop_tolerance_m and 0.0 < big < floor:
            return c_p * (floor / big)
        return c_p

    def _control_numpy(self, alpha: float, d: float) -> tuple[np.ndarray, int]:
        """``control`` in numpy (the reference)."""
        c_p, k = self._control_numpy_map(alpha, d)
        if self.config.min_command_units:
            return self._no_far_stop(c_p, d), k
        return c_p, k

    def _control_numpy_map(self, alpha: float, d: float) -> tuple[np.ndarray, int]:
        k = self._winner_numpy(alpha, d)
        if d < self.config.stop_tolerance_m:  # EKM+ stop tolerance
            return np.zeros(2), k
        if self.method == "direct":
            return self.c[k].copy(), k
        Mk = self.M[k]
        if self.config.far_clamp and d > self.w[k, 1]:  # EKM+: a far target, clamped to d_k
            d = float(self.w[k, 1])
        u = np.array([alpha, d]) * self._scale
        c_p = Mk @ u
        if self.b.size:  # EKM+ output_offset
            c_p = c_p + self.b[k]
        if np.all(np.abs(c_p) <= self.c_star):
            return c_p, k
        if self.config.far_scale:  # EKM+: M_k u_p scaled uniformly to c*
            return c_p * (self.c_star / max(abs(float(c_p[0])), abs(float(c_p[1])))), k
        if self.b.size:
            return Mk @ (self.w[k] * self._scale) + self.b[k], k
        return Mk @ (self.w[k] * self._scale), k  # Eq. 5 fallback: M_k w_k

    # ------------------------------------------------------------------ Eqs. 6-8
    def schedule(self, step: int | None = None) -> tuple[float, float]:
        """(eta, sigma) at a training step: exponential from start to end values."""
        cfg = self.config
        f = min(1.0, (self.step if step is None else step) / cfg.schedule_steps)
        eta = cfg.eta_start * (cfg.eta_end / cfg.eta_start) ** f
        sigma = cfg.sigma_start * (cfg.sigma_end / cfg.sigma_start) ** f
        return eta, sigma

    def train(self, v_alpha: float, v_d: float, c_p: np.ndarray) -> int:
        """One online update from displacement v = (v_alpha, v_d) produced by command c_p.

        Eq. 6: Δw_i = η G(k,i) (v − w_i); Eq. 8 (indirect): ΔM_i = η G(k,i) (c_p − M_i v) vᵀ;
        direct: Δc_i = η G(k,i) (c_p − c_i). Returns the winner k for v.
        """
        K = _K or _kernels()
        if K.MATMUL_MODE is None:
            return self._train_numpy(v_alpha, v_d, c_p)
        eta, sigma = self.schedule()
        cp0, cp1 = c_p  # (left, right) [speed units]
        v_alpha, v_d = float(v_alpha), float(v_d)
        k = K.train(self._wT, self.M if self.method == "indirect" else _NO_M,
                    self.c if self.method == "direct" else _NO_C, self._nbr_idx, self._nbr_d2_pad,
                    self._nbr_len, self._par(K), v_alpha, v_d, float(cp0), float(cp1), eta,
                    -0.5 / (sigma * sigma), v_d >= self.config.learn_alpha_min_d_m, self.P,
                    self._pin, self.b)
        if k < 0:
            raise ValueError(f"EKM winner: no neuron comparable with input ({v_alpha}, {v_d})")
        self.step += 1
        return k

    def _train_numpy(self, v_alpha: float, v_d: float, c_p: np.ndarray) -> int:
        """``train`` in numpy (the reference)."""
        eta, sigma = self.schedule()
        k = self._winner_numpy(v_alpha, v_d)
        g = np.exp(self._nbr_d2[k] * (-0.5 / (sigma * sigma)))  # non-increasing
        m = int(np.count_nonzero(g >= self.config.neighbourhood_cutoff))  # g is sorted
        idx = self._nbr[k][:m]  # the neurons with G(k, i) >= neighbourhood_cutoff
        g = g[:m]
        if self._pin.size:  # EKM+ stop_row: pinned neurons are never updated
            keep = ~self._pin[idx]
            idx, g = idx[keep], g[keep]
        eg = eta * g  # (m,)
        wa, wd = self._wa, self._wd
        if v_d >= self.config.learn_alpha_min_d_m:  # a near-zero move has no meaningful bearing
            wa_i = wa.take(idx)
            wa[idx] = wa_i + eg * (v_alpha - wa_i)  # Eq. 6
        wd_i = wd.take(idx)
        wd[idx] = wd_i + eg * (v_d - wd_i)
        if self.config.output_rule == "rls":
            self._rls_numpy(idx, g, v_alpha * self._scale[0], v_d * self._scale[1], c_p)
        elif self.method == "indirect":
            vs = np.array([v_alpha * self._scale[0], v_d * self._scale[1]])
            Mi = self.M.take(idx, axis=0)  # (m, 2, 2)
            pred = Mi @ vs
            if self.b.size:  # EKM+ output_offset: the input (v, 1)
                pred = pred + self.b.take(idx, axis=0)
            err = np.asarray(c_p, dtype=float) - pred  # (m, 2)
            err *= eg[:, None]
            Mi += err[:, :, None] * vs  # Eq. 8
            self.M[idx] = Mi
            if self.b.size:
                self.b[idx] = self.b.take(idx, axis=0) + err
        else:
            c_i = self.c.take(idx, axis=0)
            self.c[idx] = c_i + eg[:, None] * (np.asarray(c_p, dtype=float) - c_i)
        self.step += 1
        return k

    def _rls_numpy(self, idx, g, u0: float, u1: float, c_p) -> None:
        """EKM+ output_rule rls (the kernels' ``_rls_indirect`` / ``_rls_direct``): each
        neuron i of ``idx`` moves its output to the minimiser of Eq. 7 over its samples so
        far, each of weight G(k, i) = ``g``, older ones discounted by
        lam_i = 1 - (1 - rls_forgetting) G (a neighbour hardly in the update hardly forgets)."""
        lam = self.config.rls_forgetting
        cp = np.asarray(c_p, dtype=float)
        u = np.array([u0, u1])
        for gi, i in zip(g.tolist(), idx.tolist(), strict=True):
            lam_i = 1.0 - (1.0 - lam) * gi
            P = self.P[i]
            if self.method == "direct":
                p = float(P[0, 0])
                k = gi * p / (lam_i + gi * p)
                self.c[i] = self.c[i] + k * (cp - self.c[i])
                P[0, 0] = (p - k * p) / lam_i
                continue
            if self.b.size:  # the input (u, 1), P 3 x 3 (the kernels' _rls_offset)
                e0, e1 = (cp - (self.M[i] @ u + self.b[i])).tolist()
                top = P[:2, :2] @ u + P[:2, 2]
                pu2 = float((np.array([P[2, :2], [0.0, 0.0]]) @ u)[0] + P[2, 2])  # a 2 x 2 matmul
                pu0, pu1 = top.tolist()
                den = lam_i + gi * (u0 * pu0 + u1 * pu1 + pu2)
                k0, k1, k2 = gi * pu0 / den, gi * pu1 / den, gi * pu2 / den
                self.M[i] = self.M[i] + np.array([[e0 * k0, e0 * k1], [e1 * k0, e1 * k1]])
                self.b[i] = self.b[i] + np.array([e0 * k2, e1 * k2])
                pu, kk = np.array([pu0, pu1, pu2]), np.array([k0, k1, k2])
                P[:] = (P - kk[:, None] * pu[None, :]) / lam_i
                continue
            e0, e1 = (cp - self.M[i] @ u).tolist()
            pu0, pu1 = (P @ u).tolist()
            den = lam_i + gi * (u0 * pu0 + u1 * pu1)
            k0, k1 = gi * pu0 / den, gi * pu1 / den
            self.M[i] = self.M[i] + np.array([[e0 * k0, e0 * k1], [e1 * k0, e1 * k1]])
            P[:] = (P - np.array([[k0 * pu0, k0 * pu1], [k1 * pu0, k1 * pu1]])) / lam_i

    def skip(self) -> None:
        """A training step without an update (a move left out of Eqs. 6-8): the schedule
        and the step count advance as if it had trained, so snapshots stay on the
        training-step grid."""
        self.step += 1

    # ------------------------------------------------------------------ persistence
    def arrays(self) -> dict[str, np.ndarray]:
        out = {"w": np.ascontiguousarray(self.w), "lattice": self.lattice}
        if self.method == "indirect":
            out["M"] = self.M
        else:
            out["c"] = self.c
        if self.config.output_rule == "rls":  # EKM+: training continues from a snapshot
            out["P"] = self.P
        if self.b.size:
            out["b"] = self.b
        return out

    def save(self, path: str | Path, meta: dict | None = None) -> None:
        """Write a snapshot atomically (tmp + rename), byte-identical for identical state."""
        path = Path(path)
        header = {
            "method": self.method,
            "step": self.step,
            "c_star": self.c_star,
            "ekm": to_dict(self.config),
            "meta": meta or {},
        }
        arrays = {**self.arrays(), "header": np.frombuffer(json.dumps(header, sort_keys=True).encode(), dtype=np.uint8)}
        tmp = path.with_name(path.name + ".tmp")
        path.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            for name in sorted(arrays):
                buf = io.BytesIO()
                np.lib.format.write_array(buf, np.ascontiguousarray(arrays[name]), allow_pickle=False)
                info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                zf.writestr(info, buf.getvalue())
        os.replace(tmp, path)

    @classmethod
    def load(cls, path: str | Path) -> tuple[EKM, dict]:
        """Read a snapshot; returns (map, its header). DataError if missing or corrupt."""
        path = Path(path)
        if not path.is_file():
            raise DataError(f"{path}: snapshot not found")
        try:
            with np.load(path, allow_pickle=False) as z:
                header = json.loads(bytes(z["header"]).decode())
                arrays = {k: z[k] for k in z.files if k != "header"}
            config = from_dict(EKMConfig, header["ekm"], f"{path}: ekm")
            ekm = cls(config, header["method"], header["c_star"], np.random.default_rng(0))
            n = config.rows * config.cols
            ekm.w = np.array(arrays["w"], dtype=float).reshape(n, 2)
            if ekm.method == "indirect":
                ekm.M = np.array(arrays["M"], dtype=float).reshape(n, 2, 2)
            else:
                ekm.c = np.array(arrays["c"], dtype=float).reshape(n, 2)
            if "P" in arrays:
                ekm.P = np.array(arrays["P"], dtype=float).reshape(ekm.P.shape)
            if "b" in arrays:
                ekm.b = np.array(arrays["b"], dtype=float).reshape(n, 2)
            ekm.step = int(header["step"])
        except DataError:
            raise
        except Exception as e:  # zip, npy or JSON damage: one clear line
            raise DataError(
                f"{path}: not a readable EKM snapshot ({type(e).__name__}: {e})".splitlines()[0]
            ) from None
        return ekm, header
