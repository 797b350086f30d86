"""MCAP recordings of hybridnav runs (JSON + JSON schema, viewable in Foxglove).

* :class:`Recorder` writes a run (``/tf``, ``/robot/pose``, ``/scene``, ``/sensors/ir``,
  ``/log``, ``/controller``) to an MCAP file; see :mod:`hybridnav.recording.writer`.
* :func:`summarize`, :func:`read_topic`, :func:`iter_messages`, :func:`validate_file` and
  :func:`inspect_main` (``hybridnav inspect``) read it back, including files cut off
  mid-write; see :mod:`hybridnav.recording.reader`.

The reader functions are imported lazily (so that ``python -m hybridnav.recording.reader``
runs without a double-import warning, and writing does not import pandas/jsonschema).
"""

from __future__ import annotations

from typing import Any

from hybridnav.recording.provenance import provenance
from hybridnav.recording.schemas_registry import TOPIC_SCHEMAS
from hybridnav.recording.writer import Recorder

_READER_NAMES = (
    "summarize", "read_topic", "iter_messages", "validate_file", "inspect_main", "repair_file",
)

__all__ = ["Recorder", "TOPIC_SCHEMAS", "provenance", *_READER_NAMES]


def __getattr__(name: str) -> Any:
    if name in _READER_NAMES:
        from hybridnav.recording import reader

        return getattr(reader, name)
    raise AttributeError(f"module 'hybridnav.recording' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(list(globals()) + list(_READER_NAMES))
