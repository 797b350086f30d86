"""The JSON schemas shipped with :mod:`hybridnav.recording` and the topic -> schema table.

The Foxglove schemas (``foxglove.*.json``) are verbatim copies of the official
foxglove-sdk JSON schemas (MIT licence, see ``schemas/LICENSE``); the schema name recorded
in MCAP is the file's ``title`` (e.g. ``foxglove.FrameTransform``), which is what Foxglove
uses to recognise a well-known message type. ``hybridnav.ControllerState.json`` is ours.
"""

from __future__ import annotations

import json
from functools import cache
from importlib import resources
from typing import Any

#: Default schema for each topic written by :class:`hybridnav.recording.Recorder`.
TOPIC_SCHEMAS: dict[str, str] = {
    "/tf": "foxglove.FrameTransform",
    "/robot/pose": "foxglove.PoseInFrame",
    "/scene": "foxglove.SceneUpdate",
    "/sensors/ir": "foxglove.LaserScan",
    "/log": "foxglove.Log",
    "/controller": "hybridnav.ControllerState",
}


def available_schemas() -> list[str]:
    """Names of the schemas bundled in ``hybridnav/recording/schemas/``."""
    root = resources.files("hybridnav.recording").joinpath("schemas")
    return sorted(p.name[: -len(".json")] for p in root.iterdir() if p.name.endswith(".json"))


@cache
def schema_bytes(name: str) -> bytes:
    """The bundled schema ``name`` as compact UTF-8 JSON (what is stored in the MCAP file)."""
    root = resources.files("hybridnav.recording").joinpath("schemas")
    res = root.joinpath(f"{name}.json")
    if not res.is_file():
        raise KeyError(f"no bundled JSON schema named {name!r}; have {available_schemas()}")
    doc = json.loads(res.read_text(encoding="utf-8"))
    if doc.get("title") != name:
        raise RuntimeError(f"bundled schema {name}.json has title {doc.get('title')!r}")
    return json.dumps(doc, separators=(",", ":")).encode("utf-8")


def schema_dict(name: str) -> dict[str, Any]:
    """The bundled schema ``name`` as a parsed JSON document."""
    return json.loads(schema_bytes(name))


def has_timestamp(name: str) -> bool:
    """Whether messages of schema ``name`` carry a top-level ``timestamp`` field."""
    return "timestamp" in schema_dict(name).get("properties", {})
