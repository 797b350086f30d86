"""The Gymnasium envs' ids and entry points, and their registration (issue 29).

``gymnasium.make("hybridnav/TargetReaching-v0")`` works after ``pip install -e .`` with no
``import hybridnav.envs`` first: the install puts ``hybridnav-gym.pth`` and the standard-
library module ``_hybridnav_gym`` beside the package (setup.py), which call :func:`register`
just after the first ``import gymnasium`` (Gymnasium 1.x does not load the
``gymnasium.envs`` entry points that pyproject.toml also declares). Registration is by
entry-point string only: nothing of the envs is imported until one is made.

This module imports nothing of hybridnav (layer 0, tests/test_layers.py).
"""

from __future__ import annotations

# id -> entry point; the one table of the envs (hybridnav/envs/__init__.py registers from it)
ENVS = {
    "hybridnav/TargetReaching-v0": "hybridnav.envs.target_reaching:TargetReachingEnv",
    "hybridnav/Navigation-v0": "hybridnav.envs.navigation:NavigationEnv",
}


def register() -> None:
    """Register every env of :data:`ENVS` that Gymnasium's registry does not hold yet."""
    from gymnasium.envs.registration import register as gym_register
    from gymnasium.envs.registration import registry

    for env_id, entry_point in ENVS.items():
        if env_id not in registry:
            # order_enforce=False: the envs enforce the order themselves (step() before reset()
            # raises, tests/test_gym.py), so make() leaves out the OrderEnforcing layer, one
            # wrapper call a step less (benchmarks/perf/gym_overhead.py)
            gym_register(env_id, entry_point=entry_point, order_enforce=False)
