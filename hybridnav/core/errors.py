"""Exceptions that the CLI turns into a one-line message and a non-zero exit.

Every error a user can cause (bad config, bad world file, bad CLI argument, corrupt
snapshot or log) is raised as a subclass of :class:`UserError`; ``hybridnav.cli`` prints
``hybridnav: error: <message>`` and exits with ``exit_code`` (2 for input errors).
"""

from __future__ import annotations


class UserError(Exception):
    """An error caused by the user's input; printed on one line, no traceback."""

    exit_code = 2


class ConfigError(UserError):
    """A config or world file is missing, malformed or out of range."""


class PlanningError(UserError):
    """The planner cannot produce checkpoints (goal unreachable, start inside an obstacle)."""


class DataError(UserError):
    """A snapshot, trace table or log file is missing, truncated or corrupt."""
