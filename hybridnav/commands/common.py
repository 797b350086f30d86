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


def not_ready(name: str, issue: str) -> int:
    raise UserError(f"'hybridnav {name}' is not implemented yet ({issue})")
