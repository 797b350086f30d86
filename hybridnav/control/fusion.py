"""Command fusion (paper §2.5, Eq. 10) and the global motor state.

    c = beta c_p + (1 - beta) c_o

``c_p`` comes from target reaching (every 1.024 s), ``c_o`` from obstacle avoidance (every
0.128 s). Each time either module emits, it updates the global motor state, which
recomputes c from the latest c_p and c_o and sends it to the wheels.
"""

from __future__ import annotations

import math

import numpy as np


def _check_beta(beta: float) -> float:
    b = float(beta)
    if not (math.isfinite(b) and 0.0 <= b <= 1.0):
        raise ValueError(f"beta must be in [0, 1], got {beta!r}")
    return b


def fuse(c_p, c_o, beta: float) -> np.ndarray:
    """Eq. 10: ``beta * c_p + (1 - beta) * c_o`` as a float array."""
    b = _check_beta(beta)
    return b * np.asarray(c_p, dtype=float) + (1.0 - b) * np.asarray(c_o, dtype=float)


class MotorState:
    """The global motor state: the latest c_p and c_o (both start at 0) and their fusion.

    ``update_p(c_p)`` / ``update_o(c_o)`` store the new command and return the recomputed
    fused command c (a fresh float array of shape (n,)); ``c`` is the latest fused command.
    """

    def __init__(self, beta: float, n: int = 2) -> None:
        self.beta = _check_beta(beta)
        self.n = int(n)
        self.c_p = np.zeros(self.n)
        self.c_o = np.zeros(self.n)
        self.c = np.zeros(self.n)

    def _set(self, v) -> np.ndarray:
        a = np.array(v, dtype=float).reshape(-1)
        if a.shape != (self.n,):
            raise ValueError(f"expected a command of {self.n} values, got shape {a.shape}")
        return a

    def _recompute(self) -> np.ndarray:
        # Eq. 10 value by value in Python floats: the roundings of the array expression
        # beta * c_p + (1 - beta) * c_o, at a third of its cost for two values
        b = self.beta
        c = [b * p + (1.0 - b) * o for p, o in zip(self.c_p.tolist(), self.c_o.tolist(), strict=True)]
        self.c = np.array(c)
        return np.array(c)

    def update_p(self, c_p) -> np.ndarray:
        """Target reaching emitted c_p: returns the new fused command."""
        self.c_p = self._set(c_p)
        return self._recompute()

    def update_o(self, c_o) -> np.ndarray:
        """Obstacle avoidance emitted c_o: returns the new fused command."""
        self.c_o = self._set(c_o)
        return self._recompute()

    def reset(self) -> None:
        self.c_p = np.zeros(self.n)
        self.c_o = np.zeros(self.n)
        self.c = np.zeros(self.n)
