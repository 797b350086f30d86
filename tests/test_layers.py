"""The package's layers (hybridnav/__init__.py): every import points down.

Walks the import statements of every module of the package (top-level and inside
functions) and holds three rules:

1. only ``hybridnav/sim/`` imports PyBullet;
2. nothing in ``control/`` or ``planning/`` imports ``sim/`` (control and planning are pure
   maths, testable without a simulator);
3. a package imports only packages of a lower layer (or itself). Entry points
   (``__main__.py``) sit on top of everything.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "hybridnav"

# bottom (0) to top; one entry per sub-package or top-level module of hybridnav
LAYERS = {
    "core": 0, "gym_plugin": 0,
    "sim": 1, "control": 1, "planning": 1, "recording": 1,
    "architecture": 2, "analysis": 2,
    "experiments": 3,
    "figures": 4,
    "envs": 5,
    "commands": 6,
    "cli": 7,
}
PURE = ("control", "planning")  # rule 2


def unit_of(path: Path) -> str:
    """The layer unit of a module file: its sub-package, or its module name at top level."""
    rel = path.relative_to(PACKAGE)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def imports(path: Path) -> list[tuple[int, str]]:
    """(line, dotted name) of every absolute import in a module, wherever it stands."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.append((node.lineno, node.module))
            out += [(node.lineno, f"{node.module}.{a.name}") for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level > 0:
            out.append((node.lineno, "." * node.level + (node.module or "")))
    return out


MODULES = sorted(p for p in PACKAGE.rglob("*.py") if p.name != "__main__.py")


def test_every_unit_has_a_layer():
    units = {unit_of(p) for p in MODULES} - {"__init__"}
    assert units <= set(LAYERS), f"give these a layer in LAYERS: {sorted(units - set(LAYERS))}"


def test_only_sim_imports_pybullet():
    bad = [f"{p.relative_to(PACKAGE.parent)}:{line}" for p in MODULES for line, name in imports(p)
           if name.split(".")[0] == "pybullet" and unit_of(p) != "sim"]
    assert not bad, f"PyBullet imported outside hybridnav/sim: {bad}"


@pytest.mark.parametrize("unit", PURE)
def test_control_and_planning_do_not_import_the_simulator(unit):
    bad = [f"{p.relative_to(PACKAGE.parent)}:{line} imports {name}" for p in MODULES
           if unit_of(p) == unit for line, name in imports(p)
           if name == "hybridnav.sim" or name.startswith("hybridnav.sim.")]
    assert not bad, bad


def test_imports_point_down_the_layers():
    bad = []
    for p in MODULES:
        src = unit_of(p)
        if src == "__init__":  # hybridnav/__init__.py imports nothing of the package
            src_layer = -1
        else:
            src_layer = LAYERS[src]
        for line, name in imports(p):
            if name.startswith("."):
                bad.append(f"{p.relative_to(PACKAGE.parent)}:{line}: relative import {name}")
                continue
            parts = name.split(".")
            if parts[0] != "hybridnav" or len(parts) < 2 or parts[1] == "__version__":
                continue
            dst = parts[1]
            if dst == src or dst not in LAYERS:
                continue
            if LAYERS[dst] >= src_layer:
                bad.append(f"{p.relative_to(PACKAGE.parent)}:{line}: {src} (layer {src_layer}) "
                           f"imports {name} (layer {LAYERS[dst]})")
    assert not bad, "imports that do not point down:\n" + "\n".join(bad)


def test_the_rules_can_fail(tmp_path):
    """The walker sees imports inside functions too (a test that cannot fail holds nothing)."""
    f = tmp_path / "m.py"
    f.write_text("def f():\n    import pybullet\n    from hybridnav.sim import robot\n")
    names = [n for _, n in imports(f)]
    assert "pybullet" in names and "hybridnav.sim.robot" in names
