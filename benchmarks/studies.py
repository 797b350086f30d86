"""Shared by the study scripts in benchmarks/ (sensitivity and probe studies)."""

from __future__ import annotations

import csv
import math
import sys
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path


def show(row: dict) -> None:
    """One result row as ``key=value`` pairs on one line (progress in a log)."""
    print(" ".join(f"{k}={v}" for k, v in row.items()), flush=True)


def write_rows(rows: list[dict], path: str | Path) -> Path:
    """Write the rows as CSV atomically (temporary name, then rename): an existing study
    result is never left half-written."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    with tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    tmp.replace(out)
    print(f"-> {out}")
    return out


def append_rows(rows: Iterable[dict], path: str | Path) -> Iterator[dict]:
    """Append each row to the CSV at ``path`` as it arrives (the header first if the file is
    new), flushed at once so that a killed search keeps every finished row; yields the rows."""
    out = Path(path)
    new = not out.exists()
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("a", newline="") as f:
        w = None
        for row in rows:
            if w is None:
                w = csv.DictWriter(f, fieldnames=list(row))
                if new:
                    w.writeheader()
            w.writerow(row)
            f.flush()
            yield row


def fmt(v, spec: str) -> str:
    """``format(v, spec)``, or "-" in the same width for a missing or non-finite v."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-".rjust(int(spec.split(".")[0] or 0))
    return format(v, spec)


def run_cli(main: Callable[[list[str] | None], int], name: str, argv: list[str] | None = None) -> int:
    """``main(argv)``, with a bad config, snapshot or log as one line and its exit code (2)."""
    from hybridnav.core.errors import UserError

    try:
        return main(argv)
    except UserError as e:
        print(f"{name}: error: {e}", file=sys.stderr)
        return e.exit_code


def add_fit_options(ap) -> None:
    """The exact fit's options (hybridnav/control/ideal.py), shared by ideal_map.py and
    neuron_diagnostic.py; check them with check_fit_options."""
    from hybridnav.control import ideal

    ap.add_argument("--bandwidth", type=float, default=ideal.BANDWIDTH,
                    help="the exact fit's window h (scaled input units)")
    ap.add_argument("--command-step", type=float, default=ideal.COMMAND_STEP,
                    help="the exact fit's command grid [units]")


def check_fit_options(ap, a) -> None:
    for opt, v in (("--bandwidth", a.bandwidth), ("--command-step", a.command_step)):
        if not v > 0:
            ap.error(f"{opt}: {v} must be > 0")
