"""Read hybridnav MCAP recordings back: summaries, pandas tables, validation, repair.

Complete files are read through their summary (:mod:`mcap`); others (a killed run's
``.partial``, a copy cut off mid-write) are streamed, CRCs checked, up to the first record
cut off or corrupt. Protobuf messages are decoded with ``mcap-protobuf-support``, JSON ones
with :mod:`json`, into the same plain dicts (a ``timestamp`` is ``{"sec", "nsec"}``, enums
ints). ``hybridnav inspect`` (hybridnav/commands/inspect.py) is the command line on top.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Iterator
from contextlib import suppress
from pathlib import Path
from typing import Any

from hybridnav.core.errors import DataError

__all__ = ["summarize", "read_topic", "iter_messages", "validate_file", "flatten_message",
           "repair_file"]

MAGIC = b"\x89MCAP0\r\n"
_TIME_TYPES = ("google.protobuf.Timestamp", "google.protobuf.Duration")


def _proto_dict(msg: Any) -> dict[str, Any]:
    """A protobuf message as the dict its JSON form had: every field, times as sec/nsec."""
    out: dict[str, Any] = {}
    for f in msg.DESCRIPTOR.fields:
        v = getattr(msg, f.name)
        t = f.message_type
        if t is None:
            out[f.name] = list(v) if f.is_repeated else v
        else:
            conv = (lambda m: {"sec": m.seconds, "nsec": m.nanos}) if t.full_name in _TIME_TYPES \
                else _proto_dict
            out[f.name] = [conv(m) for m in v] if f.is_repeated else conv(v)
    return out


class _Source:
    """An open recording: complete (read via its summary) or recovered (streamed)."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = p = Path(path)
        if not p.is_file():
            raise DataError(f"{p}: {'not a file' if p.exists() else 'no such recording'}")
        try:
            self.f = open(p, "rb")  # noqa: SIM115 - closed in __exit__
        except OSError as e:
            raise DataError(f"{p}: cannot open: {e.strerror or e}") from None
        self.schemas, self.channels, self._decoders = {}, {}, {}  # by id
        self.metadata_records: list[Any] = []
        self.header = self.summary = self.problem = self._protobuf = None
        self.size = os.fstat(self.f.fileno()).st_size
        self.end = len(MAGIC)  # end of the last record read
        if self.f.read(len(MAGIC)) != MAGIC:
            self.f.close()
            raise DataError(f"{p}: not an MCAP file (bad magic bytes)")
        from mcap.reader import make_reader

        try:
            self.f.seek(0)
            self._reader = make_reader(self.f)
            self.header, self.summary = self._reader.get_header(), self._reader.get_summary()
        except Exception as e:  # noqa: BLE001 - no (readable) footer: stream it
            self.problem = f"no readable summary ({type(e).__name__}: {e})"
        self.complete = self.summary is not None
        if self.complete:
            self.schemas, self.channels = dict(self.summary.schemas), dict(self.summary.channels)

    def __enter__(self) -> _Source:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.f.close()

    def _stream_records(self) -> Iterator[Any]:
        """Records up to the first one cut off or corrupt (which sets ``problem``)."""
        from mcap.records import Channel, Header, Metadata, Schema
        from mcap.stream_reader import StreamReader

        self.f.seek(0)
        it = iter(StreamReader(self.f, validate_crcs=True).records)
        while True:
            try:
                rec = next(it)
            except StopIteration:
                return
            except Exception as e:  # noqa: BLE001 - the end of what can be recovered
                self.problem = ("the file ends inside a record (the writer did not finish)"
                                if type(e).__name__ == "EndOfFile" else
                                f"stopped at a corrupt record: {type(e).__name__}: {e}")
                return
            self.end = self.f.tell()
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
                yield from self._reader.iter_messages(
                    topics=None if wanted is None else sorted(wanted))
            except Exception as e:  # noqa: BLE001
                raise DataError(f"{self.path}: corrupt MCAP file: {type(e).__name__}: {e}") from None
            return
        from mcap.records import Message

        for rec in self._stream_records():
            if isinstance(rec, Message):
                channel = self.channels.get(rec.channel_id)
                if channel is not None and (wanted is None or channel.topic in wanted):
                    yield self.schemas.get(channel.schema_id), channel, rec

    def decode(self, schema: Any, channel: Any, msg: Any) -> dict[str, Any]:
        """A message as a dict; DataError if it cannot be decoded."""
        decode = self._decoders.get(channel.id)
        if decode is None:
            decode = self._decoders[channel.id] = self._decoder(schema, channel)
        try:
            return decode(msg.data)
        except Exception as e:  # noqa: BLE001 - JSON or protobuf decode error
            raise DataError(f"{self.path}: message on {channel.topic} at t={msg.log_time / 1e9:.6g}"
                            f" s does not decode ({type(e).__name__}: {e})") from None

    def _decoder(self, schema: Any, channel: Any) -> Any:
        enc = channel.message_encoding
        if enc == "json":
            return json.loads
        if enc == "protobuf" and schema is not None:
            from mcap_protobuf.decoder import DecoderFactory

            self._protobuf = self._protobuf or DecoderFactory()
            try:
                parse = self._protobuf.decoder_for(enc, schema)
            except Exception as e:  # noqa: BLE001
                raise DataError(f"{self.path}: {channel.topic}: bad protobuf schema "
                                f"{schema.name!r}: {e}") from None
            if parse is not None:
                return lambda data: _proto_dict(parse(data))
        raise DataError(f"{self.path}: {channel.topic}: cannot decode message encoding {enc!r}"
                        f" (schema {getattr(schema, 'encoding', None)!r})")

    def metadata(self, raw: bool = False) -> dict[str, dict[str, Any]]:
        """Metadata records by name: the strings (``raw``) or ``_json_keys`` decoded."""
        try:
            records = list(self._reader.iter_metadata()) if self.complete else self.metadata_records
        except Exception as e:  # noqa: BLE001
            raise DataError(f"{self.path}: corrupt MCAP file: {type(e).__name__}: {e}") from None
        out: dict[str, dict[str, Any]] = {}
        for rec in records:
            out.setdefault(rec.name, {}).update(rec.metadata if raw else
                                                _decode_metadata(rec.metadata))
        return out


def _decode_metadata(data: dict[str, str]) -> dict[str, Any]:
    """Decode the values listed under ``_json_keys`` (see the writer); keep the rest."""
    out: dict[str, Any] = dict(data)
    with suppress(ValueError):
        for k in json.loads(out.pop("_json_keys", "[]")):
            with suppress(KeyError, ValueError):
                out[k] = json.loads(out[k])
    return out


def summarize(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Summary of a recording (complete or truncated); raises DataError if unreadable.

    Keys: ``path``, ``complete``, ``truncated``, ``status`` (one line), ``problem``,
    ``partial_name``, ``library``, ``file_size``, ``recovered_bytes``, ``message_count``,
    ``recovered_messages``, ``topics`` (sorted), ``schemas`` and ``message_counts`` (by
    topic), ``start_time_s``, ``end_time_s``, ``duration_s`` (simulated s, None without
    messages), ``chunk_count``, ``metadata`` (name -> decoded dict).
    """
    with _Source(path) as src:
        counts: dict[str, int] = {}
        start_ns = end_ns = None
        stats = src.summary.statistics if src.complete else None
        if stats is not None:
            for cid, n in stats.channel_message_counts.items():
                if cid in src.channels:
                    topic = src.channels[cid].topic
                    counts[topic] = counts.get(topic, 0) + n
            if stats.message_count:
                start_ns, end_ns = stats.message_start_time, stats.message_end_time
        else:
            times = []
            for _schema, channel, msg in src.messages():
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                times.append(msg.log_time)
            start_ns, end_ns = (min(times), max(times)) if times else (None, None)
        schemas = {}
        for ch in src.channels.values():
            counts.setdefault(ch.topic, 0)
            schema = src.schemas.get(ch.schema_id)
            schemas[ch.topic] = schema.name if schema is not None else ""
        total = sum(counts.values())
        start_s, end_s = (None, None) if start_ns is None else (start_ns / 1e9, end_ns / 1e9)
        upto = "no messages" if end_s is None else f"up to t={end_s:.6g} s"
        return {
            "path": str(src.path),
            "complete": src.complete,
            "truncated": not src.complete,
            "status": "complete" if src.complete else f"truncated: recovered {total} messages {upto}",
            "problem": None if src.complete else src.problem,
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
            "duration_s": None if start_s is None else end_s - start_s,
            "chunk_count": stats.chunk_count if stats is not None else None,
            "metadata": src.metadata(),
        }


def iter_messages(path: str | os.PathLike[str], topics: Iterable[str] | None = None
                  ) -> Iterator[tuple[str, str, float, dict[str, Any]]]:
    """Yield ``(topic, schema_name, t_s, message_dict)``, recovering truncated files:
    log-time order for complete files, file (= write) order for recovered ones."""
    with _Source(path) as src:
        for schema, channel, msg in src.messages(topics):
            yield (channel.topic, schema.name if schema is not None else "", msg.log_time / 1e9,
                   src.decode(schema, channel, msg))


def flatten_message(obj: dict[str, Any] | list[Any], prefix: str = "",
                    out: dict[str, Any] | None = None) -> dict[str, Any]:
    """Flatten a message for a table row: nested dicts join keys with ``"."``; lists of
    scalars (or of such lists) expand to ``name.0``, ``name.1``, ...; lists holding dicts,
    and empty lists, stay JSON strings."""
    out = {} if out is None else out
    for key, value in obj.items() if isinstance(obj, dict) else enumerate(obj):
        name = f"{prefix}{key}"
        if isinstance(value, dict) or isinstance(value, list) and _scalar_tree(value):
            flatten_message(value, name + ".", out)
        elif isinstance(value, list):
            out[name] = json.dumps(value, separators=(",", ":"))
        else:
            out[name] = value
    return out


def _scalar_tree(value: list[Any]) -> bool:
    return len(value) > 0 and all(
        _scalar_tree(v) if isinstance(v, list) else not isinstance(v, dict) for v in value)


def read_topic(path: str | os.PathLike[str], topic: str) -> Any:
    """One ``pandas.DataFrame`` row per message of ``topic``: ``t_s`` and the flattened
    fields. Recovers truncated files; an unknown topic is a DataError naming those there."""
    import pandas as pd

    rows: list[dict[str, Any]] = []
    with _Source(path) as src:
        for schema, channel, msg in src.messages([topic]):
            rows.append(flatten_message(src.decode(schema, channel, msg), "",
                                        {"t_s": msg.log_time / 1e9}))
        have = sorted({c.topic for c in src.channels.values()})
        if topic not in have:
            raise DataError(f"{src.path}: no topic {topic!r}; topics available: "
                            f"{', '.join(have) or '(none)'}")
    if not rows:
        return pd.DataFrame({"t_s": pd.Series([], dtype="float64")})
    return pd.DataFrame.from_records(rows)


def validate_file(path: str | os.PathLike[str], max_problems: int = 200) -> list[str]:
    """Check every message: it decodes with its channel's schema (protobuf), matches its
    JSON schema (JSON, validator as the schema's ``$schema`` declares), and a recorder topic
    has its schema. Also reports truncation. At most ``max_problems`` are listed."""
    import jsonschema
    from jsonschema.validators import validator_for

    from hybridnav.recording.writer import TOPIC_SCHEMAS

    problems, validators, counters = [], {}, {}  # validators and counters by channel, topic
    with _Source(path) as src:
        if not src.complete:
            problems.append("file is truncated; validating the recoverable prefix")
        for schema, channel, msg in src.messages():
            topic = channel.topic
            idx = counters[topic] = counters.get(topic, -1) + 1
            name = schema.name if schema is not None else ""
            if idx == 0 and TOPIC_SCHEMAS.get(topic, name) != name:
                problems.append(f"{topic}: schema {name!r}, expected {TOPIC_SCHEMAS[topic]!r}")
            where = f"{topic} message {idx} (t={msg.log_time / 1e9:.9g} s)"
            try:
                obj = src.decode(schema, channel, msg)
            except DataError as e:
                problems.append(f"{where}: {str(e).rsplit(' s ', 1)[-1]}")
                continue
            if channel.message_encoding != "json":
                continue
            if channel.id not in validators:
                validators[channel.id] = None
                try:
                    doc = json.loads(schema.data)
                    cls = validator_for(doc, default=jsonschema.Draft202012Validator)
                    cls.check_schema(doc)
                    validators[channel.id] = cls(doc)
                except Exception as e:  # noqa: BLE001 - no schema, or not a valid one
                    problems.append(f"{topic}: schema {name!r} is not a valid JSON schema: {e}")
            for err in validators[channel.id].iter_errors(obj) if validators[channel.id] else ():
                loc = "/".join(str(p) for p in err.absolute_path) or "(root)"
                problems.append(f"{where}: {name} at {loc}: {err.message}")
        if src.problem and src.problem.startswith("stopped"):
            problems.append(src.problem)
    if len(problems) > max_problems:
        problems[max_problems:] = [f"... and {len(problems) - max_problems} more problems"]
    return problems


def repair_file(path: str | os.PathLike[str], out: str | os.PathLike[str]) -> int:
    """Rewrite the recoverable messages of ``path`` through the SDK as a complete, indexed
    MCAP file ``out`` (written under a temporary name and renamed), so that Foxglove, which
    wants a summary to seek, opens it. Returns the number of messages copied."""
    import foxglove

    target = Path(out)
    tmp = target.with_name(f".{target.name}.tmp-{os.getpid()}")
    n = 0
    try:
        with _Source(path) as src:
            ctx = foxglove.Context()
            with foxglove.open_mcap(tmp, allow_overwrite=True, context=ctx) as w:
                channels: dict[int, Any] = {}
                for schema, channel, msg in src.messages():
                    ch = channels.get(channel.id)
                    if ch is None:
                        sch = None if schema is None else foxglove.Schema(
                            name=schema.name, encoding=schema.encoding, data=schema.data)
                        ch = channels[channel.id] = foxglove.Channel(
                            channel.topic, schema=sch, message_encoding=channel.message_encoding,
                            context=ctx, metadata=dict(channel.metadata))
                    ch.log(msg.data, log_time=msg.log_time)
                    n += 1
                for name, data in src.metadata(raw=True).items():
                    w.write_metadata(name, data)
        os.replace(tmp, target)
    except OSError as e:
        raise DataError(f"{target}: cannot write: {e.strerror or e}") from None
    finally:
        tmp.unlink(missing_ok=True)
    return n
