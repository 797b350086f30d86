"""Typed configuration loaded from YAML, validated, with one-line errors.

Configs are frozen dataclasses. :func:`load_yaml` reads a file into one, checking every
key against the dataclass fields:

- unknown key, missing required key, wrong type, NaN/inf, value out of range, or a
  value not among the allowed choices raise :class:`~hybridnav.core.errors.ConfigError` with
  a message ``<file>: <dotted.key>: <what is wrong> (allowed: ...)``;
- ranges and choices live in the field metadata (``field(metadata=rng(min=0))``).

This module only holds the machinery. Each config class sits where a reader of the thing it
configures looks first: ``RobotConfig`` (a robot file) in :mod:`hybridnav.core.robot` and
``WorldConfig`` (a world file) in :mod:`hybridnav.core.world` (the simulator, the
controllers and the planner all read them, so they sit below all three), ``EKMConfig`` in
:mod:`hybridnav.control.ekm`, ``ArchitectureConfig`` in :mod:`hybridnav.architecture`, and
the experiment that composes them (``ExperimentConfig``, with the training and test
protocols' ``TrainingConfig`` and ``TestConfig``) in :mod:`hybridnav.experiments.config`.

Defaults: every default of a config class is the shipped value (configs/paper.yaml and the
robot and world files it names; README "Configs and formats"), held equal by
tests/test_config.py, so an object built without the config is the paper run's. A value
each robot or world has its own has no default. Changing a default is safe for recorded
results (fingerprints, snapshot headers and summaries hold every key) except for a field
with ``omit_default``: its default is part of what was recorded and never changes.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from pathlib import Path
from typing import Any, Literal, TypeVar, get_args, get_origin

import yaml

from hybridnav.core.errors import ConfigError

T = TypeVar("T")


def rng(
    min: float | None = None,
    max: float | None = None,
    gt: float | None = None,
    lt: float | None = None,
    min_len: int | None = None,
    doc: str = "",
    omit_default: bool = False,
) -> dict[str, Any]:
    """Field metadata: inclusive ``min``/``max``, exclusive ``gt``/``lt``, list ``min_len``.

    ``omit_default``: :func:`to_dict` leaves the field out while it holds its default. For
    a key added after results were recorded: a config that does not use it keeps the
    fingerprint, the snapshot headers and the summaries it had (reading fills the default
    in again)."""
    return {"min": min, "max": max, "gt": gt, "lt": lt, "min_len": min_len, "doc": doc,
            "omit_default": omit_default}


def _allowed(meta: dict[str, Any]) -> str:
    parts = []
    if meta.get("gt") is not None:
        parts.append(f"> {meta['gt']}")
    if meta.get("min") is not None:
        parts.append(f">= {meta['min']}")
    if meta.get("lt") is not None:
        parts.append(f"< {meta['lt']}")
    if meta.get("max") is not None:
        parts.append(f"<= {meta['max']}")
    return " and ".join(parts)


def _type_name(tp: Any) -> str:
    origin = get_origin(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in get_args(tp))
    if origin in (list, tuple):
        args = get_args(tp)
        inner = _type_name(args[0]) if args else "any"
        if origin is tuple and args and args[-1] is not Ellipsis:
            return f"a list of {len(args)} {inner}"
        return f"a list of {inner}"
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_type_name(a) for a in get_args(tp) if a is not type(None))
    if dataclasses.is_dataclass(tp):
        return "a mapping"
    return {int: "an integer", float: "a number", bool: "true or false", str: "a string"}.get(
        tp, getattr(tp, "__name__", str(tp))
    )


def _check_range(value: Any, meta: dict[str, Any], where: str) -> None:
    if not meta:
        return
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        bad = (
            (meta.get("min") is not None and value < meta["min"])
            or (meta.get("max") is not None and value > meta["max"])
            or (meta.get("gt") is not None and value <= meta["gt"])
            or (meta.get("lt") is not None and value >= meta["lt"])
        )
        if bad:
            raise ConfigError(f"{where}: {value!r} is out of range (allowed: {_allowed(meta)})")
    if isinstance(value, (list, tuple)):
        if meta.get("min_len") is not None and len(value) < meta["min_len"]:
            raise ConfigError(
                f"{where}: needs at least {meta['min_len']} item(s), got {len(value)}"
            )
        if any(meta.get(k) is not None for k in ("min", "max", "gt", "lt")):
            for i, v in enumerate(value):
                if isinstance(v, (int, float)):
                    _check_range(v, {**meta, "min_len": None}, f"{where}[{i}]")


def convert(tp: Any, value: Any, where: str, meta: dict[str, Any] | None = None) -> Any:
    """Convert a YAML value to type ``tp``, raising ConfigError naming ``where``."""
    meta = meta or {}
    origin = get_origin(tp)
    if tp is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        args = get_args(tp)
        if value is None and type(None) in args:
            return None
        errors = []
        for a in args:
            if a is type(None):
                continue
            try:
                return convert(a, value, where, meta)
            except ConfigError as e:
                errors.append(str(e))
        if len(errors) == 1:  # an optional value (X | None): X's own message, e.g. its range
            raise ConfigError(errors[0])
        raise ConfigError(f"{where}: expected {_type_name(tp)}, got {value!r}")
    if origin is Literal:
        if value not in get_args(tp):
            raise ConfigError(f"{where}: {value!r} is not allowed (allowed: {_type_name(tp)})")
        return value
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a mapping, got {value!r}")
        return from_dict(tp, value, where)
    if origin in (list, tuple):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where}: expected {_type_name(tp)}, got {value!r}")
        args = get_args(tp)
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(value) != len(args):
                raise ConfigError(f"{where}: expected {_type_name(tp)}, got {value!r}")
            out = tuple(convert(a, v, f"{where}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True)))
        else:
            inner = args[0] if args else Any
            out = [convert(inner, v, f"{where}[{i}]") for i, v in enumerate(value)]
            out = tuple(out) if origin is tuple else out
        _check_range(out, meta, where)
        return out
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a mapping, got {value!r}")
        return dict(value)
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            else:
                raise ConfigError(f"{where}: expected an integer, got {value!r}")
        _check_range(value, meta, where)
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f"{where}: {value!r} is not a finite number")
        _check_range(value, meta, where)
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    raise TypeError(f"unsupported config type {tp!r} at {where}")  # programming error


def from_dict(cls: type[T], data: dict[str, Any], where: str) -> T:
    """Build dataclass ``cls`` from ``data``; ``where`` prefixes messages (``file: key``)."""
    hints = typing.get_type_hints(cls)
    # A field named ``from_`` is spelled ``from`` in YAML (Python keywords).
    fields = {f.name.rstrip("_"): f for f in dataclasses.fields(cls) if f.init}
    sep = "." if not where.endswith(": ") else ""
    for key in data:
        if key not in fields:
            allowed = ", ".join(sorted(fields))
            raise ConfigError(f"{where}{sep}{key}: unknown key (allowed: {allowed})")
    kwargs = {}
    for name, f in fields.items():
        key_where = f"{where}{sep}{name}"
        if name in data:
            kwargs[f.name] = convert(hints[f.name], data[name], key_where, dict(f.metadata))
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{key_where}: missing required key")
    obj = cls(**kwargs)
    validate = getattr(obj, "validate", None)
    if validate is not None:
        validate(where.rstrip(": ").rstrip("."))
    return obj


# libyaml's safe loader (shipped in PyYAML's wheels): the same documents, 10x faster than
# the pure-Python one, which took ~0.3 s of every job's start-up
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def read_yaml(path: str | Path, what: str = "file") -> dict[str, Any]:
    """Read a YAML mapping, raising ConfigError for a missing file ("{path}: {what} not
    found"), bad YAML or a top level that is not a mapping."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: {what} not found")
    try:
        data = yaml.load(path.read_text(), Loader=_YAML_LOADER)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        line = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"{path}: not valid YAML{line}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level")
    return data


def load_yaml(cls: type[T], path: str | Path, overrides: dict[str, Any] | None = None) -> T:
    """Load ``path`` into dataclass ``cls``; ``overrides`` are merged over the top level."""
    data = read_yaml(path)
    if overrides:
        data = {**data, **overrides}
    return from_dict(cls, data, f"{path}: ")


def to_dict(obj: Any) -> Any:
    """Plain-Python (YAML/JSON-able) form of a config dataclass."""
    if dataclasses.is_dataclass(obj):
        return {f.name.rstrip("_"): to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)
                if not (f.metadata.get("omit_default") and getattr(obj, f.name) == f.default)}
    if isinstance(obj, (list, tuple)):
        return [to_dict(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_dict(v) for k, v in obj.items()}
    return obj
