"""The proportional controllers of the second question's grid, as ``--controller`` modules:
``P<c_max>_<speed_gain x 10>``, e.g. ``P12_9`` (the shipped setting). Each is
``Proportional`` (forward-only, as shipped) with those two values and every other parameter
as shipped; the architecture hands it β, the period and the speed unit.

    hybridnav worlds run --controller benchmarks/studies/benchmark_validation/speed_grid.py:P10_7 ...
"""

from __future__ import annotations

from hybridnav.control.baselines import Proportional

C_MAX = (8, 10, 12, 14)  # [units]
SPEED_GAIN = (0.7, 0.9)


def _setting(c_max: float, speed_gain: float) -> type:
    class P(Proportional):
        def __init__(self, **kw):
            super().__init__(c_max=c_max, speed_gain=speed_gain, **kw)

    P.__name__ = P.__qualname__ = f"P{c_max}_{round(speed_gain * 10)}"
    P.__doc__ = f"Proportional with c_max {c_max} units and speed_gain {speed_gain}."
    return P


for _c in C_MAX:
    for _g in SPEED_GAIN:
        _p = _setting(_c, _g)
        globals()[_p.__name__] = _p
NAMES = [f"P{c}_{round(g * 10)}" for c in C_MAX for g in SPEED_GAIN]
