"""Read hybridnav MCAP recordings back: summaries, pandas tables, validation, ``inspect``.

Complete files are read through their summary section (statistics, channel and chunk
indexes). Files without a valid footer -- a ``.partial`` file left by a killed run, or a
copy cut off mid-write -- are recovered record by record: the file's record headers are
walked to find the last record that is entirely on disk, and everything before it is read
with :class:`mcap.stream_reader.StreamReader` (CRCs checked), stopping at the first record
that is incomplete or corrupt. Since the writer emits whole chunks, this recovers every
message up to the last complete chunk.

Run ``python -m hybridnav.recording.reader FILE [--topic T --csv OUT] [--json] [--strict]``
(or, once wired into the CLI, ``hybridnav inspect ...``).
"""

from __future__ import annotations

import argparse
import json
import os
import struct
import sys
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from hybridnav.errors import DataError

__all__ = [
    "summarize",
    "read_topic",
    "iter_messages",
    "validate_file",
    "inspect_main",
    "flatten_message",
    "repair_file",
]

MAGIC = b"\x89MCAP0\r\n"
_OP_FOOTER = 0x02
_OP_CHUNK = 0x06
_JSON_KEYS_KEY = "_json_keys"


# -- opening and scanning -------------------------------------------------------------------


class _Bounded:
    """Read-only view of the first ``limit`` bytes of a binary file."""

    def __init__(self, f: Any, limit: int) -> None:
        self._f = f
        self._left = limit

    def read(self, n: int = -1) -> bytes:
        if n is None or n < 0 or n > self._left:
            n = self._left
        if n == 0:
            return b""
        data = self._f.read(n)
        self._left -= len(data)
        return data


def _scan_records(f: Any, size: int) -> tuple[int, bool, str | None, int]:
    """Walk record headers.

    Returns (end offset of the last complete record, has footer + closing magic, problem or
    None, number of complete chunk records).
    """
    pos = len(MAGIC)
    chunks = 0
    unpack = struct.Struct("<BQ").unpack
    while True:
        if pos == size:
            return pos, False, "no footer (the writer did not finish)", chunks
        if pos + 9 > size:
            return pos, False, f"record header cut off at byte {pos}", chunks
        f.seek(pos)
        opcode, length = unpack(f.read(9))
        if pos + 9 + length > size:
            return pos, False, (
                f"record (opcode 0x{opcode:02x}, {length} bytes) at byte {pos} is cut off "
                f"at byte {size}"
            ), chunks
        pos += 9 + length
        if opcode == _OP_CHUNK:
            chunks += 1
        elif opcode == _OP_FOOTER:
            f.seek(pos)
            if f.read(len(MAGIC)) == MAGIC:
                return pos, True, None, chunks
            return pos, False, "footer is not followed by the closing magic", chunks


class _Source:
    """An open recording: complete (read via its summary) or recovered (read as a stream)."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        p = self.path
        if not p.exists():
            raise DataError(f"{p}: no such recording")
        if not p.is_file():
            raise DataError(f"{p}: not a file")
        try:
            self.f = open(p, "rb")  # noqa: SIM115 - closed in close()
        except OSError as e:
            raise DataError(f"{p}: cannot open: {e.strerror or e}") from None
        try:
            self.size = os.fstat(self.f.fileno()).st_size
            if self.f.read(len(MAGIC)) != MAGIC:
                raise DataError(f"{p}: not an MCAP file (bad magic bytes)")
            self.end, footer, self.problem, self.chunks = _scan_records(self.f, self.size)
            self.summary: Any = None
            self.header: Any = None
            self._reader: Any = None
            if footer:
                from mcap.reader import make_reader

                try:
                    self.f.seek(0)
                    reader = make_reader(self.f)
                    self.header = reader.get_header()
                    self.summary = reader.get_summary()
                    self._reader = reader
                except Exception as e:  # noqa: BLE001 - fall back to stream recovery
                    self.summary = None
                    self.problem = f"summary section unreadable ({e})"
                if self.summary is None and self.problem is None:
                    self.problem = "file has a footer but no summary section"
            self.complete = self.summary is not None
        except BaseException:
            self.f.close()
            raise
        # Filled while streaming (recovery mode) or from the summary (complete mode).
        self.schemas: dict[int, Any] = {}
        self.channels: dict[int, Any] = {}
        self.metadata_records: list[Any] = []
        self.stop_reason: str | None = None
        if self.complete:
            self.schemas = dict(self.summary.schemas)
            self.channels = dict(self.summary.channels)

    def __enter__(self) -> _Source:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def close(self) -> None:
        self.f.close()

    def _corrupt(self, e: BaseException) -> DataError:
        return DataError(f"{self.path}: corrupt MCAP file: {type(e).__name__}: {e}")

    # -- records -----------------------------------------------------------------------------

    def _stream_records(self) -> Iterator[Any]:
        """Records of the recoverable prefix; sets ``stop_reason`` if a record is corrupt."""
        from mcap.exceptions import EndOfFile
        from mcap.records import Channel, Header, Metadata, Schema
        from mcap.stream_reader import StreamReader

        self.f.seek(0)
        stream = StreamReader(_Bounded(self.f, self.end), validate_crcs=True)  # type: ignore[arg-type]
        it = iter(stream.records)
        while True:
            try:
                rec = next(it)
            except (StopIteration, EndOfFile):
                return
            except Exception as e:  # noqa: BLE001 - stop at the first corrupt record
                self.stop_reason = f"stopped at a corrupt record: {type(e).__name__}: {e}"
                return
            if isinstance(rec, Schema):
                self.schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                self.channels[rec.id] = rec
            elif isinstance(rec, Metadata):
                self.metadata_records.append(rec)
            elif isinstance(rec, Header):
                self.header = rec
            yield rec

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[tuple[Any, Any, Any]]:
        """(schema, channel, message) in log-time order (complete) or file order (recovered)."""
        wanted = None if topics is None else set(topics)
        if self.complete:
            try:
                for schema, channel, message in self._reader.iter_messages(
                    topics=None if wanted is None else sorted(wanted)
                ):
                    yield schema, channel, message
            except DataError:
                raise
            except Exception as e:  # noqa: BLE001
                raise self._corrupt(e) from None
            return
        from mcap.records import Message

        for rec in self._stream_records():
            if isinstance(rec, Message):
                channel = self.channels.get(rec.channel_id)
                if channel is None:
                    continue
                if wanted is not None and channel.topic not in wanted:
                    continue
                yield self.schemas.get(channel.schema_id), channel, rec

    def metadata(self) -> dict[str, dict[str, Any]]:
        if self.complete:
            try:
                records = list(self._reader.iter_metadata())
            except Exception as e:  # noqa: BLE001
                raise self._corrupt(e) from None
        else:
            records = self.metadata_records
        out: dict[str, dict[str, Any]] = {}
        for rec in records:
            out.setdefault(rec.name, {}).update(_decode_metadata(rec.metadata))
        return out


def _decode_metadata(data: dict[str, str]) -> dict[str, Any]:
    """Decode the values listed under ``_json_keys`` (see the writer); keep the rest."""
    out: dict[str, Any] = dict(data)
    keys = out.pop(_JSON_KEYS_KEY, None)
    if keys is None:
        return out
    try:
        json_keys = json.loads(keys)
    except ValueError:
        return out
    for k in json_keys:
        if k in out:
            try:
                out[k] = json.loads(out[k])
            except ValueError:
                pass
    return out


def _topic_of(src: _Source, channel_id: int) -> str:
    return src.channels[channel_id].topic


def _schema_name(src: _Source, channel: Any) -> str:
    schema = src.schemas.get(channel.schema_id)
    return schema.name if schema is not None else ""


# -- public API -----------------------------------------------------------------------------


def summarize(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Summary of a recording (complete or truncated); raises DataError if unreadable.

    Keys: ``path``, ``complete``, ``truncated``, ``status`` (one line), ``problem``,
    ``library``, ``file_size``, ``recovered_bytes``, ``message_count``,
    ``recovered_messages``, ``topics`` (sorted list), ``schemas`` and ``message_counts``
    (dicts keyed by topic), ``start_time_s``, ``end_time_s``, ``duration_s`` (simulated s,
    None without messages), ``chunk_count``, ``metadata`` (name -> decoded dict).
    """
    with _Source(path) as src:
        counts: dict[str, int] = {}
        start_ns: int | None = None
        end_ns: int | None = None
        chunk_count: int | None = None
        stats = src.summary.statistics if src.complete else None
        if stats is not None:
            for cid, n in stats.channel_message_counts.items():
                if cid in src.channels:
                    counts[_topic_of(src, cid)] = counts.get(_topic_of(src, cid), 0) + n
            if stats.message_count:
                start_ns, end_ns = stats.message_start_time, stats.message_end_time
            chunk_count = stats.chunk_count
        else:
            chunk_count = src.chunks
            for _schema, channel, msg in src.messages():
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                t = msg.log_time
                start_ns = t if start_ns is None or t < start_ns else start_ns
                end_ns = t if end_ns is None or t > end_ns else end_ns
        for ch in src.channels.values():
            counts.setdefault(ch.topic, 0)
        schemas = {ch.topic: _schema_name(src, ch) for ch in src.channels.values()}
        total = sum(counts.values())
        start_s = None if start_ns is None else start_ns / 1e9
        end_s = None if end_ns is None else end_ns / 1e9
        problem = src.stop_reason or src.problem
        if src.complete:
            status = "complete"
        else:
            upto = "no messages" if end_s is None else f"up to t={end_s:.6g} s"
            status = f"truncated: recovered {total} messages {upto}"
        return {
            "path": str(src.path),
            "complete": src.complete,
            "truncated": not src.complete,
            "status": status,
            "problem": problem,
            "partial_name": src.path.name.endswith(".partial"),
            "library": getattr(src.header, "library", None),
            "file_size": src.size,
            "recovered_bytes": src.size if src.complete else src.end,
            "message_count": total,
            "recovered_messages": total,
            "topics": sorted(counts),
            "schemas": dict(sorted(schemas.items())),
            "message_counts": dict(sorted(counts.items())),
            "start_time_s": start_s,
            "end_time_s": end_s,
            "duration_s": None if start_s is None or end_s is None else end_s - start_s,
            "chunk_count": chunk_count,
            "metadata": src.metadata(),
        }


def iter_messages(
    path: str | os.PathLike[str], topics: Iterable[str] | None = None
) -> Iterator[tuple[str, str, float, dict[str, Any]]]:
    """Yield ``(topic, schema_name, t_s, message_dict)``; recovers truncated files.

    Complete files are yielded in log-time order, recovered files in file order (which is
    write order).
    """
    with _Source(path) as src:
        for schema, channel, msg in src.messages(topics):
            try:
                obj = json.loads(msg.data)
            except ValueError as e:
                raise DataError(
                    f"{src.path}: message on {channel.topic} at t={msg.log_time / 1e9:.6g} s "
                    f"is not valid JSON ({e})"
                ) from None
            yield channel.topic, (schema.name if schema is not None else ""), \
                msg.log_time / 1e9, obj


def flatten_message(obj: dict[str, Any], prefix: str = "",
                    out: dict[str, Any] | None = None) -> dict[str, Any]:
    """Flatten a JSON message for a table row.

    Nested dicts join keys with ``"."``; lists of scalars (or of lists of scalars) expand to
    ``name.0``, ``name.1``, ...; lists containing dicts, and empty lists, stay JSON strings.
    """
    if out is None:
        out = {}
    for key, value in obj.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flatten_message(value, name + ".", out)
        elif isinstance(value, list):
            _flatten_list(name, value, out)
        else:
            out[name] = value
    return out


def _scalar_tree(value: list[Any]) -> bool:
    return all(
        (_scalar_tree(v) if isinstance(v, list) else not isinstance(v, dict)) for v in value
    ) and len(value) > 0


def _flatten_list(name: str, value: list[Any], out: dict[str, Any]) -> None:
    if not _scalar_tree(value):
        out[name] = json.dumps(value, separators=(",", ":"))
        return
    for i, v in enumerate(value):
        if isinstance(v, list):
            _flatten_list(f"{name}.{i}", v, out)
        else:
            out[f"{name}.{i}"] = v


def read_topic(path: str | os.PathLike[str], topic: str) -> Any:
    """One ``pandas.DataFrame`` row per message of ``topic``: ``t_s`` + flattened fields.

    Works on truncated files (recovers what it can). Unknown topic -> DataError naming the
    topics available.
    """
    import pandas as pd

    rows: list[dict[str, Any]] = []
    with _Source(path) as src:
        if src.complete and topic not in {c.topic for c in src.channels.values()}:
            raise _unknown_topic(src, topic)
        for _schema, _channel, msg in src.messages([topic]):
            try:
                obj = json.loads(msg.data)
            except ValueError as e:
                raise DataError(
                    f"{src.path}: message on {topic} at t={msg.log_time / 1e9:.6g} s is not "
                    f"valid JSON ({e})"
                ) from None
            row: dict[str, Any] = {"t_s": msg.log_time / 1e9}
            flatten_message(obj, "", row)
            rows.append(row)
        if not src.complete and topic not in {c.topic for c in src.channels.values()}:
            raise _unknown_topic(src, topic)
    if not rows:
        return pd.DataFrame({"t_s": pd.Series([], dtype="float64")})
    return pd.DataFrame.from_records(rows)


def _unknown_topic(src: _Source, topic: str) -> DataError:
    have = sorted({c.topic for c in src.channels.values()})
    return DataError(
        f"{src.path}: no topic {topic!r}; topics available: {', '.join(have) or '(none)'}"
    )


def validate_file(path: str | os.PathLike[str], max_problems: int = 200) -> list[str]:
    """Validate every message against its channel's JSON schema; return the problems.

    The validator class is the one the schema declares (``$schema``), Draft 2020-12 if it
    declares none. Also reports channels that are not JSON/jsonschema and truncation. At
    most ``max_problems`` problems are listed (then a final "... more" line).
    """
    import jsonschema
    from jsonschema.validators import validator_for

    problems: list[str] = []
    extra = 0

    def add(msg: str) -> None:
        nonlocal extra
        if len(problems) < max_problems:
            problems.append(msg)
        else:
            extra += 1

    validators: dict[int, Any] = {}
    bad_schema: set[int] = set()
    with _Source(path) as src:
        if not src.complete:
            add(f"file is truncated ({src.problem}); validating the recoverable prefix")
        counters: dict[str, int] = {}
        for schema, channel, msg in src.messages():
            topic = channel.topic
            idx = counters.get(topic, 0)
            counters[topic] = idx + 1
            if schema is None:
                if channel.schema_id not in bad_schema:
                    add(f"{topic}: channel has no schema")
                    bad_schema.add(channel.schema_id)
                continue
            if schema.id in bad_schema:
                continue
            validator = validators.get(schema.id)
            if validator is None:
                if schema.encoding != "jsonschema" or channel.message_encoding != "json":
                    add(f"{topic}: schema encoding {schema.encoding!r} / message encoding "
                        f"{channel.message_encoding!r}, expected 'jsonschema' / 'json'")
                    bad_schema.add(schema.id)
                    continue
                try:
                    doc = json.loads(schema.data)
                    cls = validator_for(doc, default=jsonschema.Draft202012Validator)
                    cls.check_schema(doc)
                except Exception as e:  # noqa: BLE001
                    add(f"{topic}: schema {schema.name} is not a valid JSON schema: {e}")
                    bad_schema.add(schema.id)
                    continue
                validator = validators[schema.id] = cls(doc)
            where = f"{topic} message {idx} (t={msg.log_time / 1e9:.9g} s)"
            try:
                obj = json.loads(msg.data)
            except ValueError as e:
                add(f"{where}: not valid JSON: {e}")
                continue
            for err in validator.iter_errors(obj):
                loc = "/".join(str(p) for p in err.absolute_path) or "(root)"
                add(f"{where}: {schema.name} at {loc}: {err.message}")
        if src.stop_reason:
            add(src.stop_reason)
    if extra:
        problems.append(f"... and {extra} more problems")
    return problems


def repair_file(path: str | os.PathLike[str], out: str | os.PathLike[str]) -> int:
    """Rewrite the recoverable messages of ``path`` as a complete, indexed MCAP file ``out``.

    Use it on a truncated or ``.partial`` recording so Foxglove (which wants a summary to
    seek) can open it. Schemas, channels, metadata and messages are copied unchanged; ``out``
    is written under a temporary name and renamed. Returns the number of messages copied.
    """
    from mcap.writer import Writer

    from hybridnav.recording.writer import _UnbufferedFile

    target = Path(out)
    tmp = target.with_name(f".{target.name}.tmp-{os.getpid()}")
    n = 0
    try:
        with _Source(path) as src:
            stream = _UnbufferedFile(tmp)
            try:
                w = Writer(stream)
                w.start(profile="", library=getattr(src.header, "library", "") or "")
                schema_ids: dict[int, int] = {}
                channel_ids: dict[int, int] = {}
                for schema, channel, msg in src.messages():
                    cid = channel_ids.get(channel.id)
                    if cid is None:
                        sid = 0
                        if schema is not None:
                            sid = schema_ids.get(schema.id) or w.register_schema(
                                schema.name, schema.encoding, schema.data)
                            schema_ids[schema.id] = sid
                        cid = channel_ids[channel.id] = w.register_channel(
                            channel.topic, channel.message_encoding, sid, channel.metadata)
                    w.add_message(cid, msg.log_time, msg.data, msg.publish_time, msg.sequence)
                    n += 1
                records = (list(src._reader.iter_metadata()) if src.complete
                           else src.metadata_records)
                for rec in records:
                    w.add_metadata(rec.name, rec.metadata)
                w.finish()
            finally:
                stream.close()
        os.replace(tmp, target)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise DataError(f"{target}: cannot write: {e.strerror or e}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return n


# -- inspect CLI ----------------------------------------------------------------------------


def _fmt_t(t: float | None) -> str:
    return "-" if t is None else f"{t:.6f}"


def _short(value: Any, width: int = 100) -> str:
    s = value if isinstance(value, str) else json.dumps(value, sort_keys=True, default=str)
    return s if len(s) <= width else s[: width - 3] + "..."


def _print_summary(s: dict[str, Any], out: Any) -> None:
    w = out.write
    w(f"file:       {s['path']}\n")
    w(f"status:     {s['status']}\n")
    if s["truncated"]:
        w(f"            (recovered {s['recovered_bytes']} of {s['file_size']} bytes; "
          f"{s['problem']})\n")
    elif s["partial_name"]:
        w("            (complete, but still named .partial: the run ended with an error)\n")
    if s.get("library"):
        w(f"library:    {s['library']}\n")
    w(f"messages:   {s['message_count']}\n")
    dur = s["duration_s"]
    w(f"sim time:   {_fmt_t(s['start_time_s'])} s .. {_fmt_t(s['end_time_s'])} s"
      f"{'' if dur is None else f'  ({dur:.6f} s)'}\n")
    topics = s["topics"]
    if topics:
        tw = max(5, *(len(t) for t in topics))
        sw = max(6, *(len(s["schemas"].get(t, "")) for t in topics))
        w(f"\n{'topic':<{tw}}  {'schema':<{sw}}  {'messages':>9}\n")
        for t in topics:
            w(f"{t:<{tw}}  {s['schemas'].get(t, ''):<{sw}}  {s['message_counts'][t]:>9}\n")
    if s["metadata"]:
        w("\nmetadata:\n")
        for name, data in s["metadata"].items():
            w(f"  {name}:\n")
            for k, v in data.items():
                w(f"    {k}: {_short(v)}\n")
    if s["truncated"]:
        w(f"\nwarning: {s['path']} is truncated; recovered {s['recovered_messages']} messages "
          f"up to t={_fmt_t(s['end_time_s'])} s\n")


def _write_csv(df: Any, out: str) -> None:
    if out == "-":
        df.to_csv(sys.stdout, index=False)
        return
    target = Path(out)
    tmp = target.with_name(f".{target.name}.tmp-{os.getpid()}")
    try:
        df.to_csv(tmp, index=False)
        os.replace(tmp, target)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise DataError(f"{target}: cannot write CSV: {e.strerror or e}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="hybridnav inspect",
        description="Summarise a hybridnav MCAP recording (complete or truncated): topics, "
        "schemas, message counts, simulated time span, metadata.",
    )
    p.add_argument("file", metavar="FILE", help="MCAP recording (.mcap or .mcap.partial)")
    p.add_argument("--topic", metavar="T", help="topic to export (with --csv) or preview")
    p.add_argument("--csv", metavar="OUT",
                   help="write --topic as CSV to OUT ('-' = stdout); one row per message")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--validate", action="store_true",
                   help="validate every message against its JSON schema (exit 1 on problems)")
    p.add_argument("--repair", metavar="OUT",
                   help="write the recoverable messages to OUT as a complete MCAP file")
    p.add_argument("--strict", action="store_true",
                   help="exit 1 if the file is truncated (default: report it and exit 0)")
    return p


def inspect_main(argv: list[str] | None = None) -> int:
    """``hybridnav inspect FILE [--topic T --csv OUT] [--json] [--validate] [--repair OUT]
    [--strict]``.

    Exit status: 0 ok (also for a truncated file, unless ``--strict``), 1 truncated with
    ``--strict`` or validation problems with ``--validate``, 2 unreadable input/bad usage.
    """
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:
        return int(e.code) if isinstance(e.code, int) else 2
    try:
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
    except DataError as e:
        print(f"hybridnav: error: {e}", file=sys.stderr)
        return 2
    out = sys.stderr if args.csv == "-" else sys.stdout
    if args.json:
        doc = dict(s)
        if problems is not None:
            doc["validation_problems"] = problems
        out.write(json.dumps(doc, indent=2, default=str) + "\n")
    else:
        _print_summary(s, out)
        if df is not None:
            if args.csv:
                dest = "stdout" if args.csv == "-" else args.csv
                out.write(f"\nwrote {len(df)} rows x {len(df.columns)} columns of "
                          f"{args.topic} to {dest}\n")
            else:
                out.write(f"\n{args.topic}: {len(df)} rows, columns: "
                          f"{', '.join(map(str, df.columns))}\n")
                out.write(df.head(10).to_string(index=False) + "\n")
        if repaired is not None:
            out.write(f"\nwrote {repaired} messages to {args.repair} (complete MCAP file)\n")
        if problems is not None:
            if problems:
                out.write(f"\nvalidation: {len(problems)} problem(s)\n")
                for pr in problems:
                    out.write(f"  {pr}\n")
            else:
                out.write("\nvalidation: every message matches its schema\n")
    out.flush()
    if problems:
        return 1
    if args.strict and s["truncated"]:
        return 1
    return 0


if __name__ == "__main__":  # python -m hybridnav.recording.reader FILE ...
    sys.exit(inspect_main(sys.argv[1:]))
