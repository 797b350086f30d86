"""Gymnasium environments of the paper's task and scenarios (issue 29; docs/gym.md).

After the README's install line, ``gymnasium.make("hybridnav/TargetReaching-v0")`` works
with no import first: ``hybridnav-gym.pth`` registers the envs on ``import gymnasium``
(hybridnav/gym_plugin.py). Importing this package registers them too, which is what an
interpreter started with ``HYBRIDNAV_NO_GYM_HOOK=1`` (or without site-packages) needs.
"""

from __future__ import annotations

from hybridnav.envs.target_reaching import TargetReachingEnv
from hybridnav.gym_plugin import ENVS
from hybridnav.gym_plugin import register as register_envs

ENV_IDS = tuple(ENVS)

register_envs()

__all__ = ["ENV_IDS", "TargetReachingEnv", "register_envs"]
