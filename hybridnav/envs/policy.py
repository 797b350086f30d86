"""Any policy of ``TargetReaching-v0`` on the paper's protocol: a Gymnasium policy (a callable
from the env's observation to its action) as a target-reaching module of the architecture
(hybridnav.architecture.TargetReaching), so that the 50-target test, the holdout set and
the scenarios (with the fused avoidance) run it as they run the EKM: ``hybridnav evaluate
--policy MODULE:CALLABLE`` and ``hybridnav scenario NAME --policy MODULE:CALLABLE``.

The observation and the action are those of the env, built by the same functions
(:func:`hybridnav.envs.target_reaching.observation`, :func:`hybridnav.envs._loop.command`),
so a policy sees here what it saw in training, in the scenarios the planner's checkpoint
in place of the test's target.
"""

from __future__ import annotations

import numpy as np

from hybridnav.envs._loop import command
from hybridnav.envs.target_reaching import observation


class PolicyController:
    """``control(alpha, d)`` = the policy's action on ``observation(alpha, d)``, clipped to
    +-c*. A policy with ``reset()`` has it called at the start of every run; its
    ``method`` attribute (default "policy") names it in summaries and logs."""

    step = None

    def __init__(self, policy, c_star: float):
        self.policy, self.c_star = policy, float(c_star)
        self.method = str(getattr(policy, "method", "policy"))

    def control(self, alpha: float, d: float) -> tuple[np.ndarray, int]:
        return command(self.policy(observation(alpha, d)), self.c_star), -1

    def reset(self) -> None:
        reset = getattr(self.policy, "reset", None)
        if callable(reset):
            reset()
