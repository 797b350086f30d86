"""Shared by the study scripts of benchmarks/studies/ (each imports it with a sys.path insert
of benchmarks/, so that it runs as ``python benchmarks/studies/<study>/<script>.py``)."""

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


def run_rows(one: Callable[[tuple], dict], jobs: list[tuple], out: str | Path, n_jobs: int) -> None:
    """``one((*job, tmp))`` for every job in a pool of ``n_jobs`` processes, with one scratch
    directory ``tmp`` for all; each row shown and appended to ``out`` as it arrives."""
    from concurrent.futures import ProcessPoolExecutor
    from tempfile import TemporaryDirectory

    with TemporaryDirectory() as tmp, ProcessPoolExecutor(n_jobs) as ex:
        for row in append_rows(ex.map(one, [(*j, tmp) for j in jobs]), out):
            show(row)


def variant_counts(res: dict) -> dict:
    """The counts a study reports of ``scenarios.run_variants``' result: the success rate,
    the contact-free runs, the failures by cause ("cause:count;...") and the failed
    variants' indices."""
    from collections import Counter

    runs = res["variants"]
    causes = Counter(r["failure"] for r in runs if not r["success"])
    return {"success_rate": res["success_rate"], "contact_free": sum(r["contacts"] == 0 for r in runs),
            "failures": ";".join(f"{k}:{v}" for k, v in sorted(causes.items())),
            "failed": " ".join(str(i) for i, r in enumerate(runs) if not r["success"])}


def segments(df) -> list[tuple[int, int]]:
    """Row ranges [start, end) of each target in the log's /controller table: its steps,
    plus the settle step after a stop."""
    out, start = [], 0
    for steps, stopped in zip(df["steps"], df["stopped"], strict=True):
        end = start + int(steps) + (1 if stopped else 0)
        out.append((start, end))
        start = end
    return out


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
