"""Gymnasium environments of the paper's task and scenarios (issue 29; docs/gym.md).

Importing this package registers ``hybridnav/TargetReaching-v0`` and
``hybridnav/Navigation-v0``; ``gymnasium.make("hybridnav.envs:hybridnav/TargetReaching-v0")``
imports it first (Gymnasium 1.x's way to register a third-party env on ``make``).
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from hybridnav.envs.target_reaching import TargetReachingEnv

ENV_IDS = ("hybridnav/TargetReaching-v0", "hybridnav/Navigation-v0")


def register_envs() -> None:
    """Register both envs (idempotent)."""
    if ENV_IDS[0] not in registry:
        register(ENV_IDS[0], entry_point="hybridnav.envs.target_reaching:TargetReachingEnv")
    if ENV_IDS[1] not in registry:
        register(ENV_IDS[1], entry_point="hybridnav.envs.navigation:NavigationEnv")


register_envs()

__all__ = ["ENV_IDS", "TargetReachingEnv", "register_envs"]
