"""hybridnav figures (placeholder until its issue lands)."""

from __future__ import annotations

from hybridnav.commands.common import not_ready

HELP = "figures (not implemented yet)"


def configure(p) -> None:
    p.add_argument("rest", nargs="*")


def run(args) -> int:
    return not_ready("figures", "see the issue tracker")
