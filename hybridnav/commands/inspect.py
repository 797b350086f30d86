"""hybridnav inspect: summarise an MCAP log (complete or truncated), export, validate, repair.

Exit status: 0 ok (also for a truncated file, unless ``--strict``), 1 truncated with
``--strict`` or problems with ``--validate``, 2 unreadable input or bad usage.
``python -m hybridnav.recording FILE ...`` is the same command (recording/__main__.py).
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Any

from hybridnav.core.errors import DataError

HELP = "summarise an MCAP log (topics, schemas, counts, time span, metadata) or export a topic"


def configure(p) -> None:
    p.add_argument("file", metavar="FILE", help="MCAP recording (.mcap or .mcap.partial)")
    p.add_argument("--topic", metavar="T", help="topic to export (with --csv) or preview")
    p.add_argument("--csv", metavar="OUT",
                   help="write --topic as CSV to OUT ('-' = stdout); one row per message")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--validate", action="store_true",
                   help="check that every message decodes and matches its schema (exit 1 if not)")
    p.add_argument("--repair", metavar="OUT",
                   help="write the recoverable messages to OUT as a complete MCAP file")
    p.add_argument("--strict", action="store_true",
                   help="exit 1 if the file is truncated (default: report it and exit 0)")


def _fmt_t(t: float | None) -> str:
    return "-" if t is None else f"{t:.6f}"


def _short(value: Any, width: int = 100) -> str:
    s = value if isinstance(value, str) else json.dumps(value, sort_keys=True, default=str)
    return s if len(s) <= width else s[: width - 3] + "..."


def _print_summary(s: dict[str, Any], out: Any) -> None:
    w = out.write
    w(f"file:       {s['path']}\nstatus:     {s['status']}\n")
    if s["truncated"]:
        w(f"            (recovered {s['recovered_bytes']} of {s['file_size']} bytes; "
          f"{s['problem']})\n")
    elif s["partial_name"]:
        w("            (complete, but still named .partial: the run ended with an error)\n")
    if s.get("library"):
        w(f"library:    {s['library']}\n")
    dur = s["duration_s"]
    w(f"messages:   {s['message_count']}\nsim time:   {_fmt_t(s['start_time_s'])} s .. "
      f"{_fmt_t(s['end_time_s'])} s{'' if dur is None else f'  ({dur:.6f} s)'}\n")
    if s["topics"]:
        tw = max(5, *(len(t) for t in s["topics"]))
        sw = max(6, *(len(v) for v in s["schemas"].values()))
        w(f"\n{'topic':<{tw}}  {'schema':<{sw}}  {'messages':>9}\n")
        for t in s["topics"]:
            w(f"{t:<{tw}}  {s['schemas'].get(t, ''):<{sw}}  {s['message_counts'][t]:>9}\n")
    if s["metadata"]:
        w("\nmetadata:\n")
        for name, data in s["metadata"].items():
            w(f"  {name}:\n" + "".join(f"    {k}: {_short(v)}\n" for k, v in data.items()))
    if s["truncated"]:
        w(f"\nwarning: {s['path']} is truncated; recovered {s['recovered_messages']} messages "
          f"up to t={_fmt_t(s['end_time_s'])} s\n")


def _write_csv(df: Any, out: str) -> None:
    """``df`` as CSV to ``out`` (``-``: stdout), written under a temporary name, renamed."""
    if out == "-":
        df.to_csv(sys.stdout, index=False)
        return
    target = Path(out)
    tmp = target.with_name(f".{target.name}.tmp-{os.getpid()}")
    try:
        df.to_csv(tmp, index=False)
        os.replace(tmp, target)
    except OSError as e:
        raise DataError(f"{target}: cannot write CSV: {e.strerror or e}") from None
    finally:
        tmp.unlink(missing_ok=True)


def run(args) -> int:
    from hybridnav.recording import read_topic, repair_file, summarize, validate_file

    if args.csv and not args.topic:
        raise DataError("--csv needs --topic")
    s = summarize(args.file)
    if args.strict and s["truncated"]:  # before writing any --csv / --repair output
        _print_summary(s, sys.stdout)
        print(f"hybridnav: error: {args.file}: {s['status']} (--strict)", file=sys.stderr)
        return 1
    df = read_topic(args.file, args.topic) if args.topic else None
    if args.csv:
        _write_csv(df, args.csv)
    problems = validate_file(args.file) if args.validate else None
    repaired = repair_file(args.file, args.repair) if args.repair else None
    out = sys.stderr if args.csv == "-" else sys.stdout
    if args.json:
        doc = dict(s, **({} if problems is None else {"validation_problems": problems}))
        out.write(json.dumps(doc, indent=2, default=str) + "\n")
    else:
        _print_summary(s, out)
        if df is not None and args.csv:
            dest = "stdout" if args.csv == "-" else args.csv
            out.write(f"\nwrote {len(df)} rows x {len(df.columns)} columns of {args.topic} "
                      f"to {dest}\n")
        elif df is not None:
            out.write(f"\n{args.topic}: {len(df)} rows, columns: {', '.join(map(str, df.columns))}"
                      f"\n{df.head(10).to_string(index=False)}\n")
        if repaired is not None:
            out.write(f"\nwrote {repaired} messages to {args.repair} (complete MCAP file)\n")
        if problems:
            out.write(f"\nvalidation: {len(problems)} problem(s)\n"
                      + "".join(f"  {pr}\n" for pr in problems))
        elif problems is not None:
            out.write("\nvalidation: every message matches its schema\n")
    out.flush()
    return 1 if problems else 0
