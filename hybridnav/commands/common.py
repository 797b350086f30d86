"""Helpers shared by the CLI commands."""

from __future__ import annotations

import argparse
from pathlib import Path

from hybridnav.errors import UserError

DEFAULT_CONFIG = "configs/paper.yaml"


def add_config(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", default=DEFAULT_CONFIG, help=f"experiment config (default {DEFAULT_CONFIG})")


def load_config(args):
    from hybridnav.experiments.config import load_experiment

    return load_experiment(args.config)


def existing_file(path: str, what: str) -> Path:
    p = Path(path)
    if not p.is_file():
        raise UserError(f"{path}: {what} not found")
    return p


def load_controller(spec: str):
    """A target-reaching module of one's own from ``FILE.py:NAME`` or ``package.module:NAME``:
    NAME is called without arguments (a class, or a factory function) and must give an
    object with ``control(alpha, d)`` (hybridnav.architecture.TargetReaching;
    docs/extending.md). Any failure is a one-line UserError naming the spec."""
    import hashlib
    import importlib
    import importlib.util

    where, sep, name = spec.rpartition(":")
    if not sep or not where or not name.isidentifier():
        raise UserError(f"--controller {spec!r}: expected FILE.py:NAME or package.module:NAME")
    try:
        if where.endswith(".py"):
            path = Path(where)
            if not path.is_file():
                raise UserError(f"--controller {spec!r}: file {where} not found")
            digest = hashlib.sha1(str(path.resolve()).encode()).hexdigest()[:12]
            mod_name = f"hybridnav_controller_{digest}"
            module_spec = importlib.util.spec_from_file_location(mod_name, path)
            module = importlib.util.module_from_spec(module_spec)
            module_spec.loader.exec_module(module)
        else:
            module = importlib.import_module(where)
    except UserError:
        raise
    except Exception as e:  # the user's module failed to import
        msg = f"{type(e).__name__}: {e}".splitlines()[0]
        raise UserError(f"--controller {spec!r}: could not import {where} ({msg})") from None
    factory = getattr(module, name, None)
    if factory is None:
        raise UserError(f"--controller {spec!r}: {where} has no {name!r}")
    try:
        obj = factory()
    except Exception as e:  # the user's factory failed
        msg = f"{type(e).__name__}: {e}".splitlines()[0]
        raise UserError(f"--controller {spec!r}: {name}() failed ({msg})") from None
    if not callable(getattr(obj, "control", None)):
        raise UserError(f"--controller {spec!r}: {name}() has no control(alpha, d) method "
                        f"(see docs/extending.md)")
    return obj


def not_ready(name: str, issue: str) -> int:
    raise UserError(f"'hybridnav {name}' is not implemented yet ({issue})")
