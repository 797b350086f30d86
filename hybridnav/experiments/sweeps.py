"""Parameter sweeps (``snakemake -j2 sweeps``): the sweeps file and its points.

A sweeps file (``configs/sweeps.yaml``) lists named sweeps; each sets one or more dotted
keys of the experiment config (the one in use: ``results/config_run.yaml``) to each of its
values, and every point is trained and tested with every seed and method of the file::

    seeds: [0, 1, 2, 3, 4]
    methods: [indirect, direct]
    overrides: {}                 # dotted keys set at every point (a reduced study)
    sweeps:
      lattice: {keys: [ekm.rows, ekm.cols], values: [5, 10, 15, 20], label: "lattice side"}

A point's *own* overrides are those that differ from the experiment (a robot override
equal to the robot file's value, or a key set to the value it already has, drops out), so
the experiment's own values are one point, ``base``, shared by every sweep that contains
them, and trained once. Other points are named by their overrides (``ekm.cols-5_ekm.rows-5``).
Pure Python (no PyBullet): the Snakefile imports this module at parse time.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hybridnav.core.config import read_yaml
from hybridnav.core.errors import ConfigError

BASE_POINT = "base"
TOP_KEYS = {"seeds", "methods", "overrides", "sweeps"}
SWEEP_KEYS = {"keys", "values", "label", "axis"}


@dataclass(frozen=True)
class Sweep:
    """One sweep: ``keys`` (dotted config keys, each set to the value) over ``values``."""

    name: str
    keys: tuple[str, ...]
    values: tuple[Any, ...]
    label: str = ""
    axis: str = "linear"  # "linear" or "log2" (the figure's x axis)


@dataclass(frozen=True)
class SweepsConfig:
    seeds: tuple[int, ...]
    methods: tuple[str, ...]
    overrides: dict[str, Any] = field(default_factory=dict)
    sweeps: tuple[Sweep, ...] = ()

    def get(self, name: str) -> Sweep:
        for s in self.sweeps:
            if s.name == name:
                return s
        raise ConfigError(f"sweep {name!r} is not in the sweeps file (allowed: "
                          f"{', '.join(s.name for s in self.sweeps)})")


def load_sweeps(path: str | Path) -> SweepsConfig:
    """Load and validate a sweeps file; ConfigError naming the file and the key."""
    p = Path(path)
    data = read_yaml(p, "sweeps file")
    extra = set(data) - TOP_KEYS
    if extra:
        raise ConfigError(f"{p}: unknown key(s) {sorted(extra)} (allowed: {sorted(TOP_KEYS)})")
    seeds = data.get("seeds")
    if (not isinstance(seeds, list) or not seeds or len(set(seeds)) != len(seeds)
            or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds)):
        raise ConfigError(f"{p}: seeds: {seeds!r} (allowed: a list of distinct integers >= 0)")
    methods = data.get("methods", ["indirect", "direct"])
    if (not isinstance(methods, list) or not methods
            or not all(m in ("indirect", "direct") for m in methods) or len(set(methods)) != len(methods)):
        raise ConfigError(f"{p}: methods: {methods!r} (allowed: a list of indirect, direct)")
    overrides = data.get("overrides") or {}
    if not isinstance(overrides, dict) or not all(isinstance(k, str) for k in overrides):
        raise ConfigError(f"{p}: overrides: expected a mapping of dotted keys to values")
    raw = data.get("sweeps")
    if not isinstance(raw, dict) or not raw:
        raise ConfigError(f"{p}: sweeps: expected a mapping of sweep names to {{keys, values}}")
    sweeps = []
    for name, spec in raw.items():
        where = f"{p}: sweeps.{name}"
        if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", name):
            raise ConfigError(f"{where}: a sweep name is letters, digits and _ (got {name!r})")
        if not isinstance(spec, dict) or set(spec) - SWEEP_KEYS:
            raise ConfigError(f"{where}: expected a mapping with keys {sorted(SWEEP_KEYS)}")
        keys, values = spec.get("keys"), spec.get("values")
        if not isinstance(keys, list) or not keys or not all(isinstance(k, str) and k for k in keys):
            raise ConfigError(f"{where}.keys: expected a list of dotted config keys")
        if (not isinstance(values, list) or not values
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                           for v in values)):
            raise ConfigError(f"{where}.values: expected a list of numbers")
        if len(set(values)) != len(values):
            raise ConfigError(f"{where}.values: {values} has a value twice")
        axis = spec.get("axis", "linear")
        if axis not in ("linear", "log2"):
            raise ConfigError(f"{where}.axis: {axis!r} (allowed: linear, log2)")
        sweeps.append(Sweep(name, tuple(keys), tuple(values), str(spec.get("label", name)), axis))
    return SweepsConfig(tuple(seeds), tuple(methods), dict(overrides), tuple(sweeps))


def _get(d: dict, dotted: str):
    cur: Any = d
    for part in dotted.split("."):
        if not isinstance(cur, dict) or part not in cur:
            return _MISSING
        cur = cur[part]
    return cur


_MISSING = object()


def set_dotted(d: dict, dotted: str, value) -> None:
    """Set ``d[a][b][c] = value`` for ``a.b.c``, making the mappings on the way."""
    parts = dotted.split(".")
    cur = d
    for part in parts[:-1]:
        nxt = cur.get(part)
        if not isinstance(nxt, dict):
            nxt = {}
            cur[part] = nxt
        cur = nxt
    cur[parts[-1]] = value


def apply(base: dict, overrides: dict[str, Any]) -> dict:
    """A deep copy of ``base`` with the dotted ``overrides`` set."""
    import copy

    out = copy.deepcopy(base)
    for k, v in overrides.items():
        set_dotted(out, k, v)
    return out


def _same(a, b) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=0.0)
    return a == b


def own_overrides(base: dict, robot: dict, overrides: dict[str, Any]) -> dict[str, Any]:
    """The overrides that change ``base`` (the experiment config as a dict; ``robot`` the
    robot file's dict, for ``robot_overrides.*`` keys), sorted by key."""
    out = {}
    for k, v in sorted(overrides.items()):
        cur = _get(base, k)
        if cur is _MISSING and k.startswith("robot_overrides."):
            cur = _get(robot, k[len("robot_overrides."):])
        if cur is _MISSING or not _same(cur, v):
            out[k] = v
    return out


def _fmt(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def point_id(own: dict[str, Any]) -> str:
    """A point's directory name: ``base`` or its own overrides, ``key-value`` joined by ``_``."""
    if not own:
        return BASE_POINT
    return "_".join(f"{k}-{_fmt(v)}" for k, v in sorted(own.items()))


def points(sweeps: SweepsConfig, base: dict, robot: dict) -> dict[str, list[tuple[Any, str, dict]]]:
    """Per sweep, ``[(value, point id, its own overrides), ...]`` in the file's order."""
    out = {}
    for s in sweeps.sweeps:
        out[s.name] = []
        for v in s.values:
            own = own_overrides(apply(base, sweeps.overrides), robot, {k: v for k in s.keys})
            out[s.name].append((v, point_id(own), own))
    return out
