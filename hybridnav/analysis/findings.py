"""Findings that cannot go stale: the numbers docs/findings.md quotes from the reference run.

**Markup.** A number quoted from the reference run (``results/reference/``) is followed,
with nothing in between, by an HTML comment that says where it comes from, so the
Markdown still reads as plain text on GitHub::

    E 22.5<!--ref metrics.json methods.indirect.E_final_m *1000--> mm
    0.143<!--ref aggregate/neurons_summary.csv [method=indirect] mean(d_max_m)--> m
    ratio 4.4<!--ref metrics.json methods.direct.T_10mm / methods.indirect.T_10mm-->
    8<!--ref aggregate/E.csv [method=indirect, snapshot_step=100000, seed!=0] min(E_m) *1000-->–10 mm

The comment is ``<!--ref FILE EXPR [*SCALE] [floor|ceil]-->``, on one line:

- ``FILE``: a ``.json`` or ``.csv`` file, relative to the reference directory.
- ``EXPR``: ``TERM``, ``TERM / TERM`` or ``TERM - TERM``, both terms read from ``FILE``.
- ``TERM`` of a JSON file: a dotted path of keys (list items by index),
  ``methods.indirect.E_final_m``.
- ``TERM`` of a CSV file: ``[SELECTION] COLUMN`` or ``[SELECTION] AGG(COLUMN)``, ``AGG``
  one of ``mean``, ``min``, ``max``, ``sum``, ``count``. ``SELECTION`` is a
  comma-separated list of ``column=value`` / ``column!=value`` conditions; ``column=a|b``
  takes either value (not in a table row, whose cells ``|`` splits); a value holding
  ``,``, ``]``, ``|`` or spaces goes in single quotes.
  A value compares as a number when both it and the cell are numbers (``0.95`` equals
  ``0.950``), else as text. Without ``AGG`` the selection must hold exactly one row.
- ``*SCALE`` multiplies the value (units: ``*1000`` m to mm, ``*100`` a fraction to %).
- ``floor`` / ``ceil`` round down / up instead of to the nearest, for a bound the text
  states ("the intervals lie within 6–16 mm": the lowest ``floor``, the highest ``ceil``).

``<!--src FILE ...-->`` is the same for a number from a committed study, ``FILE`` relative
to the repository (``benchmarks/studies/output_init/uniform_init/metrics.json``): it is
checked by the same test but left as written when the report is rendered (a study does not
change with the reference run).

**The number's format** is the one the text gives it: as many decimals (22.5: one, 0.83:
two, 5: none), a thousands separator if it has one (5,590), and its minus sign (``−``,
U+2212, the findings' own, or ``-``). A range is two numbers joined by an en dash, each
with its comment.

**Rendering** (``hybridnav report --notes docs/findings.md --notes-reference DIR``,
:func:`render`) replaces every marked number with the reference's value in that format
and drops the comment. A reference that cannot be read (missing file, key, column or row,
a value that is not a finite number, a malformed comment) is a one-line
:class:`~hybridnav.core.errors.DataError` naming the findings file, the line and the
comment. ``tests/test_findings.py`` holds the file as written to the committed reference
(:func:`mismatches`): a hand-written number that disagrees fails it, with the number, its
``file:line``, the reference and both values. The Snakefile declares
:func:`referenced_files` as inputs of the report rule.

Numbers from searches and log analyses that no file of the repository holds in a
selectable form are not marked; their sentence or table names its source
(``benchmarks/studies/ekm_search/tune_ekm_results.csv``, a
``benchmarks/studies/failure_modes/failure_modes.py`` run, ...).
"""

from __future__ import annotations

import csv
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hybridnav.core.errors import DataError

AGGREGATES = {
    "mean": lambda v: sum(v) / len(v),
    "min": min,
    "max": max,
    "sum": sum,
    "count": len,
}
MINUS = "\u2212"  # the findings' minus sign
_COMMENT = re.compile(r"<!--(ref|src)\b(.*?)-->")
_NUMBER = re.compile(r"(?<![\w.,\u2212-])([\u2212-]?(?:\d{1,3}(?:,\d{3})+|\d+)(?:\.\d+)?)$")


@dataclass(frozen=True)
class Ref:
    """One marked number: where it is, what it says, and the comment's spec."""

    source: str  # the findings file, as named to the user
    line: int  # 1-based
    kind: str  # "ref": the reference run (filled in when rendered); "src": a committed study
    written: str  # the number as written, e.g. "22.5", "5,590", "−0.004"
    spec: str  # what follows "ref" in the comment
    start: int  # span of number + comment in the text
    end: int

    @property
    def file(self) -> str:
        return self.spec.split()[0] if self.spec.split() else ""

    def where(self) -> str:
        return f"{self.source}:{self.line}"

    def comment(self) -> str:
        return f"<!--{self.kind} {self.spec}-->"

    def error(self, what: str) -> DataError:
        return DataError(f"{self.where()}: {self.comment()}: {what}")


def parse(text: str, source: str = "docs/findings.md") -> list[Ref]:
    """Every marked number of ``text``; DataError for a comment with no number before it."""
    refs = []
    for m in _COMMENT.finditer(text):
        line = text.count("\n", 0, m.start()) + 1
        spec = m.group(2).strip()
        before = text[text.rfind("\n", 0, m.start()) + 1:m.start()]
        if before.lstrip().startswith("|") and "|" in m.group(0):
            raise DataError(f"{source}:{line}: <!--{m.group(1)} {spec}-->: a '|' in a table row splits "
                            "the cell (GitHub's tables): select without alternatives there")
        n = _NUMBER.search(before)
        if n is None:
            raise DataError(f"{source}:{line}: <!--{m.group(1)} {spec}-->: no number right before the comment")
        refs.append(Ref(source, line, m.group(1), n.group(1), spec, m.start() - len(n.group(1)), m.end()))
    for i, ln in enumerate(text.splitlines(), start=1):
        opened = ln.count("<!--ref") + ln.count("<!--src")
        if opened and opened != len(_COMMENT.findall(ln)):
            raise DataError(f"{source}:{i}: a '<!--ref' or '<!--src' comment without its '-->' on the same line")
    return refs


def referenced_files(path: str | Path) -> list[str]:
    """The files (relative to the reference directory) that a findings file marks numbers
    from, sorted: the report rule's inputs."""
    p = Path(path)
    return sorted({r.file for r in parse(p.read_text(), str(p)) if r.kind == "ref"})


def fmt(x: float, like: str, rounding: str = "nearest") -> str:
    """``x`` written the way ``like`` is: its decimals, thousands separator, minus sign;
    rounded to the nearest (or ``floor`` / ``ceil``) at that precision."""
    body = like.lstrip(MINUS + "-")
    decimals = len(body.partition(".")[2])
    if rounding != "nearest":
        step = 10.0 ** decimals
        # round(·, 9) first: 6.000000000001 from a product of floats is 6, not 7, by ceil
        x = (math.floor if rounding == "floor" else math.ceil)(round(x * step, 9)) / step
    s = f"{abs(x):{',' if ',' in body else ''}.{decimals}f}"
    if x < 0 and float(s.replace(",", "")) != 0:
        s = ("-" if like.startswith("-") else MINUS) + s
    return s


# ------------------------------------------------------------------- reading the reference

class _Spec:
    """A parsed ``FILE EXPR [*SCALE]``."""

    def __init__(self, ref: Ref):
        self.ref, s = ref, ref.spec
        parts = s.split(None, 1)
        if len(parts) < 2:
            raise ref.error("expected 'FILE EXPR [*SCALE] [floor|ceil]'")
        self.file, rest = parts[0], parts[1]
        self.kind = Path(self.file).suffix.lower()
        if self.kind not in (".json", ".csv"):
            raise ref.error(f"{self.file}: a .json or .csv file expected")
        self.pos, self.text = 0, rest
        self.terms: list[Any] = [self._term()]
        self.op = None
        self._ws()
        if self._peek() in ("/", "-"):
            self.op = self.text[self.pos]
            self.pos += 1
            self._ws()
            self.terms.append(self._term())
            self._ws()
        self.scale, self.rounding = 1.0, "nearest"
        if self._peek() == "*":
            m = re.compile(r"\*\s*([0-9.eE+-]+)").match(self.text, self.pos)
            if m is None:
                raise ref.error("expected a number after '*'")
            try:
                self.scale = float(m.group(1))
            except ValueError:
                raise ref.error(f"scale {m.group(1)!r} is not a number") from None
            self.pos = m.end()
            self._ws()
        m = re.compile(r"(floor|ceil)\b").match(self.text, self.pos)
        if m is not None:
            self.rounding = m.group(1)
            self.pos = m.end()
            self._ws()
        if self.pos != len(self.text):
            raise ref.error(f"unexpected {self.text[self.pos:]!r}")

    def _ws(self) -> None:
        while self.pos < len(self.text) and self.text[self.pos].isspace():
            self.pos += 1

    def _peek(self) -> str:
        return self.text[self.pos] if self.pos < len(self.text) else ""

    def _term(self):
        self._ws()
        if self.kind == ".json":
            m = re.compile(r"[\w-]+(?:\.[\w-]+)*").match(self.text, self.pos)
            if m is None:
                raise self.ref.error("expected a dotted key path")
            self.pos = m.end()
            return m.group(0).split(".")
        conds = []
        if self._peek() == "[":
            self.pos += 1
            conds = self._selection()
            self._ws()
        m = re.compile(r"(?:(mean|min|max|sum|count)\(\s*([^()\s]+)\s*\)|([^\s()/*\[\]]+))").match(self.text, self.pos)
        if m is None:
            raise self.ref.error("expected COLUMN or AGG(COLUMN) after the selection")
        self.pos = m.end()
        return conds, m.group(1), m.group(2) or m.group(3)

    def _selection(self) -> list[tuple[str, str, list[str]]]:
        conds = []
        cond = re.compile(r"\s*([^\s=!,\]]+)\s*(!=|=)\s*")
        value = re.compile(r"'([^']*)'|([^,\]|']*)")
        while True:
            m = cond.match(self.text, self.pos)
            if m is None:
                raise self.ref.error("expected column=value in the selection")
            self.pos = m.end()
            alts = []
            while True:
                v = value.match(self.text, self.pos)
                self.pos = v.end()
                alts.append(v.group(1) if v.group(1) is not None else v.group(2).strip())
                if self._peek() != "|":
                    break
                self.pos += 1
            conds.append((m.group(1), m.group(2), alts))
            self._ws()
            if self._peek() == ",":
                self.pos += 1
                continue
            if self._peek() == "]":
                self.pos += 1
                return conds
            raise self.ref.error("expected ',' or ']' in the selection")


def _same(cell: str, value: str) -> bool:
    try:
        return float(cell) == float(value)
    except ValueError:
        return cell.strip() == value


class Reference:
    """The files of a reference directory, each read once."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self._cache: dict[str, Any] = {}

    def _load(self, ref: Ref, name: str) -> Any:
        if name not in self._cache:
            p = self.root / name
            if not p.is_file():
                raise ref.error(f"{p}: file not found")
            try:
                if p.suffix.lower() == ".json":
                    self._cache[name] = json.loads(p.read_text())
                else:
                    with p.open(newline="") as f:
                        self._cache[name] = list(csv.DictReader(f))
            except (OSError, ValueError, csv.Error) as e:
                raise ref.error(f"{p}: cannot read ({e})") from e
        return self._cache[name]

    def value(self, ref: Ref) -> float:
        """The number the comment names, scaled; DataError (one line) when it cannot."""
        return self.evaluate(ref)[0]

    def text(self, ref: Ref) -> str:
        """The number the comment names, written the way the text writes it."""
        x, spec = self.evaluate(ref)
        return fmt(x, ref.written, spec.rounding)

    def evaluate(self, ref: Ref) -> tuple[float, _Spec]:
        spec = _Spec(ref)
        data = self._load(ref, spec.file)
        vals = [self._json(ref, spec.file, data, t) if spec.kind == ".json" else self._csv(ref, spec.file, data, t)
                for t in spec.terms]
        x = vals[0]
        if spec.op == "/":
            if vals[1] == 0:
                raise ref.error("division by zero")
            x = vals[0] / vals[1]
        elif spec.op == "-":
            x = vals[0] - vals[1]
        return x * spec.scale, spec

    def _json(self, ref: Ref, name: str, data: Any, path: list[str]) -> float:
        x = data
        for i, k in enumerate(path):
            if isinstance(x, dict) and k in x:
                x = x[k]
            elif isinstance(x, list) and k.isdigit() and int(k) < len(x):
                x = x[int(k)]
            else:
                raise ref.error(f"{self.root / name}: no key {'.'.join(path[:i + 1])!r}")
        return self._number(ref, x, ".".join(path))

    def _csv(self, ref: Ref, name: str, rows: list[dict], term) -> float:
        conds, agg, col = term
        if rows and col not in rows[0]:
            raise ref.error(f"{self.root / name}: no column {col!r}")
        for c, _, _ in conds:
            if rows and c not in rows[0]:
                raise ref.error(f"{self.root / name}: no column {c!r}")
        sel = [r for r in rows
               if all(any(_same(r[c], v) for v in alts) == (op == "=") for c, op, alts in conds)]
        if agg is None:
            if len(sel) != 1:
                raise ref.error(f"{self.root / name}: the selection holds {len(sel)} rows, not 1 "
                                "(add a condition or an aggregate)")
            return self._number(ref, sel[0][col], col)
        if not sel:
            raise ref.error(f"{self.root / name}: the selection holds no row")
        if agg == "count":
            return float(len(sel))
        return float(AGGREGATES[agg]([self._number(ref, r[col], col) for r in sel]))

    @staticmethod
    def _number(ref: Ref, x: Any, what: str) -> float:
        try:
            v = float(x) if not isinstance(x, bool) else math.nan
        except (TypeError, ValueError):
            v = math.nan
        if not math.isfinite(v):
            raise ref.error(f"{what} is {x!r}, not a finite number")
        return v


def render(text: str, reference_dir: str | Path, source: str = "docs/findings.md") -> str:
    """``text`` with every ``ref`` number replaced by the reference's value, formatted as
    written, and every ``ref`` / ``src`` comment dropped (a ``src`` number stays as written)."""
    ref_dir = Reference(reference_dir)
    out, last = [], 0
    for r in parse(text, source):
        out += [_drop_comments(text[last:r.start]), ref_dir.text(r) if r.kind == "ref" else r.written]
        last = r.end
    return "".join(out) + _drop_comments(text[last:])


def _drop_comments(text: str) -> str:
    """Without its other HTML comments (the markup's own documentation, notes to the
    writer): a comment that fills its lines goes with them."""
    text = re.sub(r"(?m)^[ \t]*<!--(?!ref\b|src\b).*?-->[ \t]*\n", "", text, flags=re.S)
    return re.sub(r"<!--(?!ref\b|src\b).*?-->", "", text, flags=re.S)


def mismatches(text: str, reference_dir: str | Path, source: str = "docs/findings.md",
               repository: str | Path = ".") -> list[str]:
    """One message per marked number that differs from its file's value as formatted:
    ``ref`` numbers against ``reference_dir``, ``src`` numbers against ``repository``."""
    roots = {"ref": Reference(reference_dir), "src": Reference(repository)}
    out = []
    for r in parse(text, source):
        got = roots[r.kind].text(r)
        if got != r.written:
            x = roots[r.kind].value(r)
            out.append(f"{r.where()}: {r.written} is written, the {'reference' if r.kind == 'ref' else 'file'} "
                       f"gives {got} ({r.comment()} in {roots[r.kind].root}: {x:.6g})")
    return out
