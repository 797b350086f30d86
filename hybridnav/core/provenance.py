"""Provenance: the git revision of the code and the versions of the packages that ran.

Two consumers: the metadata record of every MCAP log (:func:`provenance`) and the
report's provenance section (:func:`hybridnav.analysis.report.git_commit`).
"""

from __future__ import annotations

import platform
import subprocess
from importlib import import_module
from importlib import metadata as _md
from pathlib import Path

__all__ = ["provenance", "package_version", "git_revision"]


def package_version(dist: str, module: str | None = None) -> str:
    """Installed version of distribution ``dist`` (from its metadata, so pybullet is not
    imported), else ``module.__version__``, else ``"unknown"``."""
    try:
        return _md.version(dist)
    except Exception:  # noqa: BLE001 - not installed or broken metadata must not break a run
        pass
    try:
        return str(getattr(import_module(module or dist), "__version__", "unknown"))
    except Exception:  # noqa: BLE001
        return "unknown"


def _git(cwd: Path, *args: str) -> str:
    return subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, timeout=10,
                          check=True).stdout.strip()


def git_revision(cwd: str | Path | None = None) -> tuple[str, str]:
    """``(git rev-parse HEAD, dirty flag)`` of the repository holding ``cwd`` (default: this
    package); ``"unknown"`` outside a git checkout or without git."""
    where = Path(cwd) if cwd is not None else Path(__file__).resolve().parent
    try:
        rev = _git(where, "rev-parse", "HEAD") or "unknown"
    except Exception:  # noqa: BLE001
        return "unknown", "unknown"
    try:
        dirty = "true" if _git(where, "status", "--porcelain", "--untracked-files=no") else "false"
    except Exception:  # noqa: BLE001
        dirty = "unknown"
    return rev, dirty


def provenance() -> dict[str, str]:
    """Versions and git revision for a recording's ``"hybridnav"`` metadata: ``hybridnav``,
    ``python``, ``numpy``, ``pybullet``, ``foxglove_sdk`` (the writer), ``git_revision``,
    ``git_dirty``; all strings, ``"unknown"`` when not determinable."""
    rev, dirty = git_revision()
    return {"hybridnav": package_version("hybridnav"), "python": platform.python_version(),
            "numpy": package_version("numpy"), "pybullet": package_version("pybullet"),
            "foxglove_sdk": package_version("foxglove-sdk", "foxglove"),
            "git_revision": rev, "git_dirty": dirty}
