"""A target-reaching module of one's own, run through the paper's architecture.

``Proportional`` turns toward the target and drives at a speed proportional to its
distance (a target behind is turned to on the spot first). It lives in the package, as the baseline
``proportional`` (``hybridnav/control/baselines.py``, read it for how such a module is
written: one ``control(alpha, d)`` method); this how-to imports it from there and runs it.
It plugs in where the EKM does
(``hybridnav.architecture.TargetReaching``): the same scheduler, avoidance, fusion,
integer motor commands, planner and scenarios, and the same 50-target test and metrics.
``scaled_avoidance`` shows the other plug-in point, the avoidance module. See
docs/extending.md.

    python examples/proportional_controller.py          # ~5 s: the test and a scenario
"""

from __future__ import annotations

from pathlib import Path

from hybridnav.control.baselines import Proportional

ROOT = Path(__file__).resolve().parents[1]
__all__ = ["Proportional", "scaled_avoidance"]


def scaled_avoidance(robot, scale: float = 0.5):
    """The robot's Braitenberg matrix (Eq. 9) with its large negative (front) weights
    scaled: an avoidance module is any callable from the 8 IR readings to c_o (speed
    units). The default 0.5 is a gentler avoidance than the shipped Z, whose weights were
    chosen on validation variants (configs/robots/khepera.yaml); the example runs both."""
    from hybridnav.control.avoidance import Avoidance

    return Avoidance.from_robot(robot, negative_scale=scale)


def main() -> None:
    from hybridnav.analysis import metrics
    from hybridnav.architecture import run_parameters
    from hybridnav.experiments import protocols
    from hybridnav.experiments import scenarios as S
    from hybridnav.experiments.config import load_experiment

    cfg = load_experiment(ROOT / "configs" / "paper.yaml")
    # the run's Eq. 10 weight, target-reaching period and speed unit (as --controller hands them)
    ctrl = Proportional(**run_parameters(cfg.architecture, cfg.load_robot()))
    s = metrics.summary(protocols.evaluate(cfg, ctrl), [0.005, 0.01, 0.025])
    print(f"50-target test: E {s['E_m'] * 1000:.1f} mm, P(10 mm) {s['P_10mm']:.2f}, "
          f"T(10 mm) {s['T_10mm']:.1f} steps/m")
    world = S.scenario_world(cfg, "static_obstacle")
    for label, avoid in (("shipped Z", None), ("Z x0.5", scaled_avoidance(cfg.load_robot()))):
        r = S.run_scenario(cfg, world, ctrl, seed=0, name="static_obstacle", avoidance=avoid)
        print(f"static_obstacle, {label}: success {r['success']}, checkpoints "
              f"{r['checkpoints_reached']}, stopped at goal {r['stopped_at_goal']}, "
              f"contacts {r['contacts_by_body']}")


if __name__ == "__main__":
    main()
