"""The ``hybridnav`` command line: one subcommand per module in ``hybridnav/commands/``.

Each command module defines ``HELP`` (one line), ``configure(parser)`` and
``run(args) -> int``. User errors (:class:`hybridnav.core.errors.UserError`) print one line,
``hybridnav: error: ...``, and exit with their code (2); nothing is half-written.
"""

from __future__ import annotations

import argparse
import importlib
import sys

COMMANDS = [
    "train", "evaluate", "scenario", "aggregate", "figures", "report", "check", "inspect", "bench",
    "compare", "sweep", "plot", "worlds",
]


class _Parser(argparse.ArgumentParser):
    """A usage error is one line too: ``hybridnav: error: <command>: <what> (see --help)``."""

    def error(self, message: str):
        cmd = self.prog.removeprefix("hybridnav").strip()
        where = f"{cmd}: " if cmd else ""
        self.exit(2, f"hybridnav: error: {where}{message} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    from hybridnav import __version__

    parser = _Parser(
        prog="hybridnav",
        description="Low, Leow & Ang (AAMAS 2002) hybrid architecture: train, test, scenarios, figures.",
    )
    parser.add_argument("--version", action="version", version=f"hybridnav {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMANDS:
        mod = importlib.import_module(f"hybridnav.commands.{name}")
        p = sub.add_parser(name, help=mod.HELP, description=mod.HELP)
        mod.configure(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    from hybridnav.core.errors import UserError

    argv = sys.argv[1:] if argv is None else argv
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except UserError as e:
        print(f"hybridnav: error: {e}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        print("hybridnav: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
