"""Registers hybridnav's Gymnasium envs on ``import gymnasium`` (issue 29; docs/gym.md).

Installed beside the ``hybridnav`` package, with ``hybridnav-gym.pth``, whose one line
calls :func:`install` at interpreter start-up. Gymnasium 1.x does not load the
``gymnasium.envs`` entry points that 0.x loaded (pyproject.toml still declares one), so this
takes their place: a meta-path finder that waits for ``import gymnasium`` and, once
Gymnasium's own ``__init__`` has run, calls ``hybridnav.gym_plugin.register()``, which
registers the ids by entry-point string.

This module uses the standard library only, and imports nothing of hybridnav at start-up:
``hybridnav`` is imported only after ``import gymnasium``, when ``sys.path`` is the
program's (so a checkout on the path wins over the installed copy, as for any import).
A mere probe (``importlib.util.find_spec("gymnasium")``) does not use the hook up; the
finder leaves ``sys.meta_path`` once Gymnasium has been imported. ``HYBRIDNAV_NO_GYM_HOOK=1``
turns it off; any error in it is printed as one line and never breaks the import.
"""

from __future__ import annotations

import os
import sys


class _Loader:
    """The real loader of Gymnasium, with the registration after its ``exec_module``."""

    def __init__(self, loader) -> None:
        self._loader = loader

    def __getattr__(self, name):
        return getattr(self._loader, name)

    def create_module(self, spec):
        return self._loader.create_module(spec)

    def exec_module(self, module) -> None:
        try:
            self._loader.exec_module(module)
        finally:  # the module as the real loader leaves it, whatever happened
            module.__loader__ = self._loader
            if getattr(module, "__spec__", None) is not None:
                module.__spec__.loader = self._loader
        uninstall()
        try:
            from hybridnav.gym_plugin import register

            register()
        except Exception as err:  # never break `import gymnasium` over hybridnav's envs
            print(f"hybridnav: could not register the Gymnasium envs ({type(err).__name__}: {err}); "
                  "`import hybridnav.envs` registers them", file=sys.stderr)


class Finder:
    """On ``import gymnasium``: Gymnasium's own spec, its loader wrapped in :class:`_Loader`."""

    _busy = False

    def find_spec(self, name, path=None, target=None):
        if name != "gymnasium" or self._busy:
            return None
        import importlib.util

        self._busy = True  # the spec of the finders after this one
        try:
            spec = importlib.util.find_spec(name)
        finally:
            self._busy = False
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        spec.loader = _Loader(spec.loader)
        return spec


def uninstall() -> None:
    sys.meta_path[:] = [f for f in sys.meta_path if not isinstance(f, Finder)]


def install() -> None:
    """Called by ``hybridnav-gym.pth`` (idempotent)."""
    try:
        if os.environ.get("HYBRIDNAV_NO_GYM_HOOK"):
            return
        if "gymnasium" in sys.modules:
            from hybridnav.gym_plugin import register

            register()
        elif not any(isinstance(f, Finder) for f in sys.meta_path):
            sys.meta_path.insert(0, Finder())
    except Exception as err:
        print(f"hybridnav: the Gymnasium hook failed ({type(err).__name__}: {err})", file=sys.stderr)
