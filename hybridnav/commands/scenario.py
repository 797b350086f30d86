"""hybridnav scenario (placeholder until its issue lands)."""

from __future__ import annotations

from hybridnav.commands.common import not_ready

HELP = "scenario (not implemented yet)"


def configure(p) -> None:
    p.add_argument("rest", nargs="*")


def run(args) -> int:
    return not_ready("scenario", "see the issue tracker")
