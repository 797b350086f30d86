"""Registers the Gymnasium envs as soon as Gymnasium is imported (issue 29).

``gymnasium.make("hybridnav/TargetReaching-v0")`` works after ``pip install -e .`` with no
``import hybridnav.envs`` first. Gymnasium 0.x loaded third-party envs from the
``gymnasium.envs`` entry-point group; Gymnasium 1.x no longer reads that group
(``gymnasium.envs.registration`` has no entry-point loader). So the package keeps the entry
point (``pyproject.toml``, for tools that read it) and also installs ``hybridnav-gym.pth``
into site-packages (``setup.py``), whose one line calls :func:`install` at start-up:

- if Gymnasium is already imported, the envs are registered at once;
- otherwise a one-shot finder waits on ``sys.meta_path`` for ``import gymnasium`` and
  registers them just after Gymnasium's own ``__init__`` has run.

Registration is by entry-point string only (``register(id, entry_point="module:Class")``):
nothing of hybridnav beyond this module is imported until an env is made, and an interpreter
that never imports Gymnasium pays one finder on ``sys.meta_path`` (it removes itself on the
first ``import gymnasium``). ``HYBRIDNAV_NO_GYM_HOOK=1`` turns the hook off.

This module imports nothing of hybridnav (layer 0, tests/test_layers.py).
"""

from __future__ import annotations

import importlib.util
import os
import sys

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
            gym_register(env_id, entry_point=entry_point)


class _AfterGymnasium:
    """A meta-path finder that finds nothing itself: on ``import gymnasium`` it wraps the real
    loader's exec_module (a plain class: importing importlib.abc would cost every start-up)."""

    def find_spec(self, name, path=None, target=None):
        if name != "gymnasium":
            return None
        _uninstall()
        spec = importlib.util.find_spec(name)
        loader = getattr(spec, "loader", None)
        if loader is None or not hasattr(loader, "exec_module"):
            return spec
        exec_module = loader.exec_module

        def exec_then_register(module):
            exec_module(module)
            try:
                register()
            except Exception as err:  # never break `import gymnasium` over our envs
                print(f"hybridnav: could not register the Gymnasium envs: {err}", file=sys.stderr)

        loader.exec_module = exec_then_register
        return spec


def _uninstall() -> None:
    sys.meta_path[:] = [f for f in sys.meta_path if not isinstance(f, _AfterGymnasium)]


def install() -> None:
    """Called by ``hybridnav-gym.pth`` at interpreter start-up (idempotent)."""
    if os.environ.get("HYBRIDNAV_NO_GYM_HOOK"):
        return
    if "gymnasium" in sys.modules:
        register()
    elif not any(isinstance(f, _AfterGymnasium) for f in sys.meta_path):
        sys.meta_path.insert(0, _AfterGymnasium())
