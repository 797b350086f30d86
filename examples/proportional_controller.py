"""A target-reaching module of one's own, run through the paper's architecture.

``Proportional`` turns toward the target and drives at a speed proportional to its
distance (backward when the target is behind). It plugs in where the EKM does
(``hybridnav.architecture.TargetReaching``): the same scheduler, avoidance, fusion,
integer motor commands, planner and scenarios, and the same 50-target test and metrics.
``cautious_avoidance`` shows the other plug-in point, the avoidance module. See
docs/extending.md.

    python examples/proportional_controller.py          # ~5 s: the test and a scenario
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


class Proportional:
    """c_p = (v - w, v + w) in speed units: v covers ``speed_gain`` of the distance in one
    target-reaching step (slower when misaligned), w turns toward the target, and the
    larger wheel command is capped at ``c_max`` (the motors get beta c_p: 12 -> 9.6 units,
    0.077 m/s, slow enough to brake within the IR range). Inside ``stop_m`` it commands 0,
    which ends a target (the robot stops). The defaults were picked from a few settings on
    validation variants (docs/extending.md)."""

    method = "proportional"  # names the module in summaries and logs
    step = 0

    def __init__(self, speed_gain: float = 0.9, turn_gain: float = 6.0, stop_m: float = 0.003,
                 period_s: float = 1.024, unit_m_s: float = 0.008, c_max: float = 12.0):
        self.speed_gain, self.turn_gain, self.stop_m = speed_gain, turn_gain, stop_m
        self.period_s, self.unit_m_s, self.c_max = period_s, unit_m_s, c_max

    def control(self, alpha: float, d: float) -> tuple[np.ndarray, int]:
        if d < self.stop_m:
            return np.zeros(2), -1
        backward = abs(alpha) > math.pi / 2
        a = alpha - math.copysign(math.pi, alpha) if backward else alpha  # error of the facing end
        v = self.speed_gain * d / (self.period_s * self.unit_m_s) * max(0.0, math.cos(a))
        w = self.turn_gain * a * min(1.0, d / 0.02)  # no spinning on the spot near the target
        c = np.array([-v - w, -v + w]) if backward else np.array([v - w, v + w])
        peak = float(np.max(np.abs(c)))
        if peak > self.c_max:
            c *= self.c_max / peak
        return c, -1  # -1: no neuron to log


def cautious_avoidance(robot, scale: float = 2.0):
    """The robot's Braitenberg matrix (Eq. 9) with its large negative weights scaled: an
    avoidance module is any callable from the 8 IR readings to c_o (speed units)."""
    from hybridnav.control.avoidance import Avoidance

    return Avoidance.from_robot(robot, negative_scale=scale)


def main() -> None:
    from hybridnav import metrics
    from hybridnav.experiments import protocols
    from hybridnav.experiments import scenarios as S
    from hybridnav.experiments.config import load_experiment

    cfg = load_experiment(ROOT / "configs" / "paper.yaml")
    ctrl = Proportional()
    s = metrics.summary(protocols.evaluate(cfg, ctrl), [0.005, 0.01, 0.025])
    print(f"50-target test: E {s['E_m'] * 1000:.1f} mm, P(10 mm) {s['P_10mm']:.2f}, "
          f"T(10 mm) {s['T_10mm']:.1f} steps/m")
    world = S.scenario_world(cfg, "static_obstacle")
    for label, avoid in (("shipped Z", None), ("Z x2", cautious_avoidance(cfg.load_robot()))):
        r = S.run_scenario(cfg, world, ctrl, seed=0, name="static_obstacle", avoidance=avoid)
        print(f"static_obstacle, {label}: success {r['success']}, checkpoints "
              f"{r['checkpoints_reached']}, stopped at goal {r['stopped_at_goal']}, "
              f"contacts {r['contacts_by_body']}")


if __name__ == "__main__":
    main()
