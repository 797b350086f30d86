"""MCAP recordings of hybridnav runs through the Foxglove SDK: :class:`Recorder` writes a
run (:mod:`~hybridnav.recording.writer`; :mod:`~hybridnav.recording.live` also serves it
live), :mod:`~hybridnav.recording.reader` reads it back, also cut off mid-write (mcap, pandas
and jsonschema imported only when needed). ``hybridnav inspect`` is the command line on top.
"""

from hybridnav.core.provenance import provenance  # the metadata's versions and git revision
from hybridnav.recording.reader import (
    iter_messages,
    read_topic,
    repair_file,
    summarize,
    validate_file,
)
from hybridnav.recording.writer import TOPIC_SCHEMAS, Recorder

__all__ = ["Recorder", "TOPIC_SCHEMAS", "provenance", "summarize", "read_topic", "iter_messages",
           "validate_file", "repair_file"]
