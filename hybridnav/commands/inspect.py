"""hybridnav inspect: summarise an MCAP log, or export one topic as CSV."""

from __future__ import annotations

import argparse

HELP = "summarise an MCAP log (topics, schemas, counts, time span, metadata) or export a topic"


def configure(p) -> None:
    p.add_argument("args", nargs=argparse.REMAINDER, help="FILE [--topic T --csv OUT] [--json] [--strict]")


def run(args) -> int:
    from hybridnav.recording import inspect_main

    return inspect_main(args.args)
