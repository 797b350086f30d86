"""The baselines' registry: controllers run on the paper's protocols beside the EKMs.

A baseline is a name and a factory ``(cfg) -> (target_reaching, avoidance)``: the
target-reaching module (``hybridnav.architecture.TargetReaching``) and the avoidance
module, or None for the robot's Braitenberg matrix (Eq. 9), exactly as the EKMs run.
Registered here (see :mod:`hybridnav.control.baselines` for the controllers):

- ``proportional``: the proportional controller, never driving backward, with the robot's
  Braitenberg avoidance;
- ``proportional_reverse``: the same, driving backward to a target behind (``reverse=True``;
  shipped as ``proportional`` until the benchmark's validation suite chose against it);
- ``oracle``: the greedy kinematic oracle (one step ahead), with Braitenberg avoidance;
- ``oracle_2step``: the kinematic oracle with a two-step lookahead, likewise;
- ``dwa``: the dynamic window approach, in place of Braitenberg + EKM.

``hybridnav evaluate --baseline NAME`` and ``hybridnav scenario ... --baseline NAME`` run
them; the Snakemake target ``baselines`` runs every one in the config's ``baselines``.
Adding one::

    @baseline("mine")
    def _mine(cfg):
        \"\"\"What it is.\"\"\"
        return MyModule(...), None
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from hybridnav.core.errors import UserError


@dataclass(frozen=True)
class Baseline:
    name: str
    make: Callable[[Any], tuple[Any, Any]]
    doc: str = ""


BASELINES: dict[str, Baseline] = {}


def baseline(name: str):
    """Register a baseline; decorates its factory ``(cfg) -> (module, avoidance or None)``."""

    def deco(fn):
        if name in BASELINES:
            raise ValueError(f"baseline {name!r} is registered twice")
        BASELINES[name] = Baseline(name, fn, (fn.__doc__ or "").strip())
        return fn

    return deco


def get_baseline(name: str) -> Baseline:
    try:
        return BASELINES[name]
    except KeyError:
        raise UserError(f"unknown baseline {name!r} (allowed: {', '.join(BASELINES)})") from None


def make_baseline(cfg, name: str) -> tuple[Any, Any]:
    """(target-reaching module, avoidance module or None) of baseline ``name`` for ``cfg``."""
    return get_baseline(name).make(cfg)


def _steps(period_s: float, dt: float) -> int:
    return max(1, round(period_s / dt))


@baseline("proportional")
def _proportional(cfg):
    """The proportional controller (docs/extending.md), never driving backward (a target
    behind is turned to on the spot), with the robot's Braitenberg avoidance."""
    from hybridnav.architecture import run_parameters
    from hybridnav.control.baselines import Proportional

    return Proportional(**run_parameters(cfg.architecture, cfg.load_robot())), None


@baseline("proportional_reverse")
def _proportional_reverse(cfg):
    """The proportional controller that drives backward to a target behind it (``reverse``
    True), shipped as ``proportional`` until 2026-12-24, when the benchmark's validation
    suite chose never reversing (benchmarks/studies/benchmark_validation/); Braitenberg
    avoidance."""
    from hybridnav.architecture import run_parameters
    from hybridnav.control.baselines import Proportional

    return Proportional(**run_parameters(cfg.architecture, cfg.load_robot()), reverse=True), None


def _oracle(cfg, lookahead: int):
    from hybridnav.control.baselines import KinematicOracle
    from hybridnav.control.motion_model import MotionModel

    robot = cfg.load_robot()
    arch = cfg.architecture
    return KinematicOracle(MotionModel.from_robot(robot),
                           _steps(arch.target_reaching_period_s, robot.physics_dt_s),
                           arch.beta, lookahead), None


@baseline("oracle")
def _oracle_greedy(cfg):
    """The greedy kinematic oracle: each step, the integer command whose exact arc ends
    nearest the target (zero when none gets nearer); Braitenberg avoidance."""
    return _oracle(cfg, 1)


@baseline("oracle_2step")
def _oracle_two(cfg):
    """The kinematic oracle with a two-step lookahead; Braitenberg avoidance."""
    return _oracle(cfg, 2)


@baseline("dwa")
def _dwa(cfg):
    """The dynamic window approach (Fox et al. 1997) on the IR ranges, in place of
    Braitenberg + EKM."""
    from hybridnav.control.baselines import DynamicWindow
    from hybridnav.control.motion_model import MotionModel

    robot = cfg.load_robot()
    arch = cfg.architecture
    dwa = DynamicWindow(MotionModel.from_robot(robot), robot, arch.beta,
                        _steps(arch.avoidance_period_s, robot.physics_dt_s))
    return dwa, dwa
