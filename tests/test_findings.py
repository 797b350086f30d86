"""docs/findings.md cannot go stale (issue 18, deliverable 5; hybridnav/analysis/findings.py):
every number it quotes from the reference run carries its reference, is filled in from
results/reference/ when the report is rendered, and must agree with it as written."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest
from conftest import copy_workflow

from hybridnav.analysis import findings
from hybridnav.core.errors import DataError

ROOT = Path(__file__).resolve().parents[1]
FINDINGS = ROOT / "docs" / "findings.md"
REFERENCE = ROOT / "results" / "reference"


def test_every_marked_number_agrees_with_its_file():
    """The number as written equals the reference's value written the same way; a study's
    number (src) equals its committed file's. On a mismatch: the number, file:line, the
    reference and both values."""
    text = FINDINGS.read_text()
    refs = findings.parse(text, "docs/findings.md")
    assert len([r for r in refs if r.kind == "ref"]) >= 100  # the findings quote the reference run
    assert {"metrics.json", "aggregate/E.csv", "baselines/metrics.json", "sensitivity_motor.csv",
            "sweeps/beta_summary.csv"} <= {r.file for r in refs}
    bad = findings.mismatches(text, REFERENCE, "docs/findings.md", ROOT)
    assert not bad, "hand-written numbers disagree with results/reference/:\n" + "\n".join(bad)


E_SPEC = "metrics.json methods.indirect.E_final_m *1000"


def test_the_check_catches_a_planted_wrong_number():
    text = FINDINGS.read_text()
    ref = next(r for r in findings.parse(text) if r.kind == "ref" and r.spec == E_SPEC)
    value = findings.Reference(REFERENCE).value(ref)
    wrong = findings.fmt(value + 1.0, ref.written)
    planted = text[:ref.start] + wrong + text[ref.start + len(ref.written):]
    bad = findings.mismatches(planted, REFERENCE, "docs/findings.md", ROOT)
    assert len(bad) == 1, bad
    msg = bad[0]
    assert msg.startswith(f"docs/findings.md:{ref.line}: {wrong} is written, the reference gives {ref.written}")
    assert ref.comment() in msg and f"{value:.6g}" in msg  # the value, scaled
    src = next(r for r in findings.parse(text) if r.kind == "src")
    other = findings.fmt(findings.Reference(ROOT).value(src) + 1.0, src.written)
    planted = text[:src.start] + other + text[src.start + len(src.written):]
    bad = findings.mismatches(planted, REFERENCE, "docs/findings.md", ROOT)
    assert len(bad) == 1 and f":{src.line}: {other} is written, the file gives {src.written}" in bad[0]


SAMPLE = (
    "E 22.5<!--ref metrics.json methods.indirect.E_final_m *1000--> mm against "
    "62.7<!--ref metrics.json methods.direct.T_10mm--> steps/m, ratio "
    "4.4<!--ref metrics.json methods.direct.T_10mm / methods.indirect.T_10mm-->; at beta 0.8 "
    "7.0<!--ref sweeps/beta_summary.csv [value=0.8, method=indirect, metric=E_m] mean *1000--> mm; "
    "a study's 5.1<!--src benchmarks/studies/output_init/uniform_init/metrics.json "
    "methods.indirect.E_final_m *1000--> mm"
    "<!-- a note to the writer -->\n")


def test_rendering_fills_the_numbers_in_from_the_reference(tmp_path):
    """Against the committed reference the rendered findings are the written ones without
    their comments; against another reference the numbers are that reference's, in the
    format they are written with; a study's number stays as written."""
    text = FINDINGS.read_text()
    same = findings.render(text, REFERENCE)
    assert "<!--" not in same
    assert same == findings._drop_comments(re.sub(r"<!--(?:ref|src)\b.*?-->", "", text, flags=re.S))
    ref = tmp_path / "ref"
    (ref / "sweeps").mkdir(parents=True)
    (ref / "metrics.json").write_text(json.dumps(
        {"methods": {"indirect": {"E_final_m": 0.00514, "T_10mm": 14.1417}, "direct": {"T_10mm": 1234.5678}}}))
    (ref / "sweeps" / "beta_summary.csv").write_text(
        "value,method,metric,mean\n0.8,indirect,E_m,0.0123\n0.8,direct,E_m,0.5\n0.5,indirect,E_m,0.9\n")
    new = findings.render(SAMPLE, ref, "sample.md")
    assert new == ("E 5.1 mm against 1234.6 steps/m, ratio 87.3; at beta 0.8 12.3 mm; "
                   "a study's 5.1 mm\n")  # 1234.5678 / 14.1417 to the written 4.4's one decimal


@pytest.mark.parametrize("x, like, rounding, want", [
    (22.4905, "22.5", "nearest", "22.5"),
    (5593.4, "5,590", "nearest", "5,593"),
    (0.828, "0.83", "nearest", "0.83"),
    (0.1, "0.100", "nearest", "0.100"),
    (8.302, "8", "nearest", "8"),
    (-0.004, "−0.004", "nearest", "−0.004"),
    (-0.004, "-0.004", "nearest", "-0.004"),
    (-0.004, "0.00", "nearest", "0.00"),  # no minus on a zero
    (-0.25, "0.3", "nearest", "−0.2"),  # the findings' minus sign by default
    (15.48, "16", "ceil", "16"),
    (6.13, "6", "floor", "6"),
    (6.000000000001, "6", "ceil", "6"),  # a float product just above 6 is 6
])
def test_format_follows_the_written_number(x, like, rounding, want):
    assert findings.fmt(x, like, rounding) == want


def _one(text: str, tmp_path: Path) -> str:
    ref = tmp_path / "ref"  # the committed reference's files, and a table with an empty cell
    ref.mkdir()
    (ref / "metrics.json").symlink_to(REFERENCE / "metrics.json")
    (ref / "aggregate").symlink_to(REFERENCE / "aggregate")
    (ref / "nan.csv").write_text("method,seed,E_stopped_mm\ndirect,1,\ndirect,2,3.5\n")
    with pytest.raises(DataError) as e:
        findings.render(text, ref, "notes.md")
    msg = str(e.value)
    assert "\n" not in msg
    return msg


@pytest.mark.parametrize("text, where, what", [
    ("E 1.0<!--ref nope.json methods.x-->", "notes.md:1:", "file not found"),
    ("x\nE 1.0<!--ref metrics.json methods.indirect.E_fnal_m-->", "notes.md:2:", "no key 'methods.indirect.E_fnal_m'"),
    ("E 1.0<!--ref aggregate/E.csv [method=indirect] E_m-->", "notes.md:1:", "holds 55 rows, not 1"),
    ("E 1.0<!--ref aggregate/E.csv [method=nobody] mean(E_m)-->", "notes.md:1:", "holds no row"),
    ("E 1.0<!--ref aggregate/E.csv [method=indirect] mean(E_mx)-->", "notes.md:1:", "no column 'E_mx'"),
    ("E 1.0<!--ref nan.csv [method=direct, seed=1] E_stopped_mm-->", "notes.md:1:", "not a finite number"),
    ("E x<!--ref metrics.json methods.indirect.E_final_m-->", "notes.md:1:", "no number right before"),
    ("E 1.0<!--ref metrics.json methods.indirect.E_final_m *k-->", "notes.md:1:", "after '*'"),
    ("E 1.0<!--ref metrics.json-->", "notes.md:1:", "expected 'FILE EXPR"),
    ("E 1.0<!--ref E.txt a-->", "notes.md:1:", "a .json or .csv file"),
    ("E 1.0<!--ref metrics.json methods.indirect.E_final_m\n-->", "notes.md:1:", "without its '-->'"),
    ("| a | 1.0<!--ref aggregate/E.csv [method=indirect|direct] max(E_m)--> |", "notes.md:1:", "splits the cell"),
])
def test_a_bad_reference_is_a_one_line_data_error(tmp_path, text, where, what):
    msg = _one(text, tmp_path)
    assert msg.startswith(where) and what in msg, msg


def _report_args(tmp_path, capsys, *extra: str) -> list[str]:
    """`hybridnav report` on a copy of the reference's tables and a check of them."""
    from hybridnav.cli import main

    agg = tmp_path / "aggregate"
    shutil.copytree(REFERENCE / "aggregate", agg)
    shutil.copy(REFERENCE / "metrics.json", agg / "metrics.json")
    assert main(["check", "--metrics", str(agg / "metrics.json"), "--write", str(tmp_path / "check.json")]) in (0, 1)
    capsys.readouterr()
    return ["report", "--aggregate", str(agg), "--figures", str(REFERENCE / "figures"), "--check",
            str(tmp_path / "check.json"), *extra, "--out", str(tmp_path / "REPORT.md")]


def test_report_command_fills_in_the_findings_and_names_a_bad_reference(tmp_path, capsys):
    from hybridnav.cli import main

    notes = tmp_path / "notes.md"
    notes.write_text(f"## Notes\n\nE 1.0<!--ref {E_SPEC}--> mm\n")
    e_mm = json.loads((REFERENCE / "metrics.json").read_text())["methods"]["indirect"]["E_final_m"] * 1000
    args = _report_args(tmp_path, capsys, "--benchmarks", str(tmp_path / "none"), "--notes", str(notes))
    assert main(args) == 0
    text = (tmp_path / "REPORT.md").read_text()
    assert f"E {findings.fmt(e_mm, '1.0')} mm" in text and "<!--ref" not in text
    assert text.index("## Scorecard") < text.index("## Notes") < text.index("## The checks")
    other = tmp_path / "other_ref"
    other.mkdir()
    assert main(args + ["--notes-reference", str(other)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{notes}:3:" in err and "metrics.json: file not found" in err


def test_the_report_rule_reads_the_files_the_findings_quote(tmp_path):
    """The Snakefile declares every file the findings quote as an input of report_md (so
    a refreshed reference renders REPORT.md again), and passes --notes-reference."""
    copy_workflow(tmp_path, reference=True)
    r = subprocess.run(["snakemake", "-n", "-p", "results/REPORT.md", "--configfile", "configs/ci_small.yaml"],
                       cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-3000:]
    out = r.stdout + r.stderr
    block = out[out.index("rule report_md:"):]
    block = block[:block.index("output:")]
    for f in findings.referenced_files(FINDINGS):
        assert f"results/reference/{f}" in block, f
    assert "--notes-reference results/reference" in out


def test_report_without_the_reference_names_it_and_how_to_get_it_back(tmp_path, capsys):
    """A results/ removed whole (the committed reference with it): one line that says so."""
    from hybridnav.cli import main

    gone = tmp_path / "results" / "reference"
    args = _report_args(tmp_path, capsys, "--notes", str(FINDINGS), "--notes-reference", str(gone))
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(gone) in err and "git checkout -- results/reference" in err
    assert not (tmp_path / "REPORT.md").exists()
