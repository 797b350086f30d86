"""The whole DAG on configs/ci_small.yaml in a temporary copy of the workflow, with the
named targets beyond the paper, `baselines` and `sweeps` (configs/sweeps_ci.yaml), built
in the same run: this is their reduced run in CI (.ci/run runs pytest)."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pandas as pd
import pytest
from conftest import copy_workflow, job_counts

from hybridnav.analysis import aggregate, check

ROOT = Path(__file__).resolve().parents[1]


def _not_ready(command: str) -> bool:
    r = subprocess.run(["hybridnav", command, "--help"], capture_output=True, text=True)
    return r.returncode != 0 or "not implemented yet" in r.stdout + r.stderr


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    missing = [c for c in ("scenario", "figures") if _not_ready(c)]
    if missing:
        pytest.skip(f"'hybridnav {' / '.join(missing)}' not implemented yet: the DAG cannot finish")
    tmp = copy_workflow(tmp_path_factory.mktemp("dag"), reference=True)
    r = subprocess.run(["snakemake", "-j2", "all", "baselines", "sweeps", "--configfile", "configs/ci_small.yaml"],
                       cwd=tmp, capture_output=True, text=True)
    # The whole DAG completes: the paper's bands and claims never fail the check, and the
    # reduced config has nothing to regress against (results/reference/ is configs/paper.yaml's).
    if r.returncode != 0:
        pytest.fail(f"snakemake failed:\n{r.stdout[-3000:]}\n{r.stderr[-6000:]}")
    return tmp


def test_every_figure_and_the_report(run_dir):
    res = run_dir / "results"
    for n in range(1, 10):
        for ext in ("png", "pdf", "json"):
            assert (res / "figures" / f"fig{n}.{ext}").is_file(), f"fig{n}.{ext}"
    text = (res / "REPORT.md").read_text()
    assert "![Fig. 4](figures/fig4.png)" in text
    assert "E_final_indirect" in text


def test_every_run_has_its_mcap_log(run_dir):
    """Training, every evaluation and every scenario write a complete MCAP log."""
    from hybridnav.recording import summarize

    res = run_dir / "results"
    train = sorted((res / "train").glob("*/seed*/train.mcap"))
    evals = sorted((res / "eval").glob("*/seed*/step*.parquet"))
    assert len(train) == 2 * 2 and len(evals) == 2 * 2 * 4  # methods x seeds (x snapshots)
    for p in train + [e.with_suffix(".mcap") for e in evals]:
        s = summarize(p)
        assert s["complete"] and s["message_counts"]["/controller"] > 0, p
    assert len(list((res / "scenarios").glob("*/*/run.mcap"))) >= 3


def test_every_dag_log_opens_with_the_plain_mcap_reader_and_every_message_decodes(run_dir):
    """Each log of the DAG: mcap's own reader (CRCs checked) reads every message, and with
    the protobuf decoders of mcap-protobuf-support (what the Foxglove SDK's readers use),
    plus json for /controller, every message decodes."""
    import json as _json

    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    from hybridnav.recording import TOPIC_SCHEMAS, summarize

    class Json:
        def decoder_for(self, encoding, schema):
            return _json.loads if encoding == "json" else None

    logs = sorted((run_dir / "results").rglob("*.mcap"))
    assert len(logs) >= 2 * 2 + 2 * 2 * 4 + 3
    for p in logs:
        with open(p, "rb") as f:
            n = sum(1 for _ in make_reader(f, validate_crcs=True).iter_messages())
        with open(p, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory(), Json()])
            decoded = [(ch.topic, sch.name, m) for sch, ch, _, m in reader.iter_decoded_messages()]
        assert n == len(decoded) == summarize(p)["message_count"] > 0, p
        assert all(TOPIC_SCHEMAS[t] == name for t, name, _ in decoded), p


def test_aggregate_tables(run_dir):
    agg = run_dir / "results" / "aggregate"
    cols = {"E": aggregate.E_COLUMNS, "E_summary": aggregate.E_SUMMARY_COLUMNS,
            "PT": aggregate.PT_COLUMNS, "PT_summary": aggregate.PT_SUMMARY_COLUMNS,
            "neurons": aggregate.NEURON_COLUMNS, "neurons_summary": aggregate.NEURON_SUMMARY_COLUMNS,
            "scenarios": aggregate.SCENARIO_COLUMNS}
    for name, c in cols.items():
        assert list(pd.read_csv(agg / f"{name}.csv").columns) == c, name
    e = pd.read_csv(agg / "E.csv")
    assert len(e) == 2 * 2 * 4  # methods x seeds x snapshots (0, 1000, 2000, 3000)
    assert len(pd.read_csv(agg / "neurons.csv")) == 2 * 2 * 15 * 15
    sc = pd.read_csv(agg / "scenarios.csv")
    assert len(sc) == 3 and set(sc["method"]) == {"indirect"}
    assert (sc["n_variants"] == 2).all()
    m = json.loads((agg / "metrics.json").read_text())
    assert set(m["methods"]) == {"indirect", "direct"} and m["meta"]["E_50k_step"] == 1000
    # the final maps on the holdout targets: a row per trial, a summary per method
    h = pd.read_csv(agg / "holdout.csv")
    assert list(h.columns) == aggregate.HOLDOUT_COLUMNS and len(h) == 2 * 2
    assert set(m["holdout"]) == {"indirect", "direct"} and m["meta"]["holdout_seed"] == 4711
    for meth in ("indirect", "direct"):
        assert m["holdout"][meth]["E_m"] == pytest.approx(h[h["method"] == meth]["E_m"].mean())
        assert {"E_ci_low_m", "E_ci_high_m", "P_10mm_ci_low"} <= m["holdout"][meth].keys()  # as methods'
    assert "### The same numbers on a second target set" in (run_dir / "results" / "REPORT.md").read_text()


def test_check_json_shape(run_dir):
    checks = json.loads((run_dir / "results" / "check.json").read_text())
    assert checks and all(tuple(c) == check.CHECK_KEYS for c in checks)
    # ci_small is not configs/paper.yaml: no regression against the paper's reference
    reg = [c for c in checks if c["name"].startswith("regression:")]
    assert [c["name"] for c in reg] == ["regression:config"] and reg[0]["pass"] is None
    assert "nothing to regress against" in (run_dir / "results" / "check.txt").read_text()


def test_report_opens_with_the_scorecard_and_fills_in_the_findings(run_dir):
    from hybridnav.analysis import findings

    text = (run_dir / "results" / "REPORT.md").read_text()
    sections = [ln for ln in text.splitlines() if ln.startswith("## ")]
    assert sections[0].startswith("## Scorecard") and sections[1].startswith("## Findings")
    assert "<!--ref" not in text
    rendered = findings.render((ROOT / "docs" / "findings.md").read_text(), ROOT / "results" / "reference")
    assert rendered.strip() in text


def test_ekm_plus_runs_beside_the_faithful_run_with_its_section(run_dir):
    """EKM+ (what configs/extended.yaml's ekm, training and architecture blocks change in
    configs/paper.yaml's, over the run's config) through the same rules into
    results/extended/, and its section after the faithful scorecard and findings."""
    import yaml

    res = run_dir / "results"
    ext = yaml.safe_load((res / "extended" / "config.yaml").read_text())
    faithful = yaml.safe_load((res / "config.yaml").read_text())
    shipped = yaml.safe_load((ROOT / "configs" / "extended.yaml").read_text())
    paper = yaml.safe_load((ROOT / "configs" / "paper.yaml").read_text())
    blocks = ("ekm", "training", "architecture")
    for b in blocks:
        changed = {k: v for k, v in shipped[b].items() if paper[b].get(k, object()) != v}
        assert ext[b] == {**faithful[b], **changed}, b
        assert (ext[b] != faithful[b]) == bool(changed), b
    assert ext["ekm"] != faithful["ekm"]
    same = blocks + ("robot", "train_world", "scenario_world")  # paths: relative to results/extended/
    assert {k: v for k, v in ext.items() if k not in same} == \
        {k: v for k, v in faithful.items() if k not in same + ("baselines", "sweeps")}
    m_ext = json.loads((res / "extended" / "aggregate" / "metrics.json").read_text())
    m = json.loads((res / "aggregate" / "metrics.json").read_text())
    assert m_ext["meta"]["config_fingerprint"] != m["meta"]["config_fingerprint"]
    for n in range(1, 10):
        assert (res / "extended" / "figures" / f"fig{n}.png").is_file()
    assert (res / "extended" / "check.txt").is_file()  # the EKM+ gate ran, and passed
    text = (res / "REPORT.md").read_text()
    sections = [ln for ln in text.splitlines() if ln.startswith("## ")]
    assert sections[:3] == [sections[0], sections[1], "## Beyond the paper: EKM+"], sections
    assert "### Issue 27's bars (indirect EKM+)" in text
    assert "![EKM+: the static-obstacle run](extended/figures/fig7.png)" in text


def test_extended_none_leaves_ekm_plus_out(run_dir):
    r = subprocess.run(["snakemake", "-n", "--configfile", "configs/ci_small.yaml", "--config", "extended=none",
                        "-R", "report_md"], cwd=run_dir, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    counts = job_counts(r.stdout + r.stderr)
    assert counts.get("report_md") == 1 and not any(k.startswith("ekm_plus") for k in counts), counts


def test_dry_run_after_completion_has_nothing_but_the_check(run_dir):
    r = subprocess.run(["snakemake", "-n", "--configfile", "configs/ci_small.yaml"], cwd=run_dir,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = r.stdout + r.stderr
    for rule in ("train", "evaluate", "aggregate", "figures"):
        assert f"rule {rule}:" not in out, out[-3000:]



def test_seeds_override_runs_only_the_new_seed(run_dir):
    r = subprocess.run(["snakemake", "-n", "--configfile", "configs/ci_small.yaml",
                        "--config", "seeds=[0,1,2]"], cwd=run_dir, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    counts = job_counts(r.stdout + r.stderr)
    assert counts["train"] == 2  # seed 2 of both methods; seeds 0 and 1 are not rerun
    assert counts["evaluate"] == 2  # one job per trial tests all of its snapshots
    assert "scenario" not in counts  # the scenarios use the first seed only


def test_the_baselines_target_built_the_table_and_the_figure(run_dir):
    res = run_dir / "results"
    ctl = pd.read_csv(res / "baselines" / "aggregate" / "controllers.csv")
    assert list(ctl["controller"]) == ["indirect", "direct", "proportional", "oracle", "dwa"]
    for col in ("E_mean_m", "E_ci_low_m", "P_10mm_mean", "T_25mm_ci_high", "success_rate_mean",
                "contacts_mean", "path_efficiency_mean", "time_to_goal_s_mean"):
        assert col in ctl.columns, col
    oracle = ctl.set_index("controller").loc["oracle"]
    assert oracle["P_10mm_mean"] == 1.0 and oracle["E_mean_m"] < 0.002  # the physical limit
    runs = pd.read_csv(res / "baselines" / "aggregate" / "scenario_runs.csv")
    assert len(runs[runs["controller"] == "dwa"]) == 3 * 2  # scenarios x variants
    for ext in ("png", "pdf", "json"):
        assert (res / "baselines" / "figures" / f"baselines_pt.{ext}").is_file()
    fig = json.loads((res / "baselines" / "figures" / "baselines_pt.json").read_text())
    assert set(fig["controllers"]) == set(ctl["controller"])
    text = (res / "REPORT.md").read_text()
    assert "## Every controller on the paper's protocols" in text
    assert "![P and T of every controller](baselines/figures/baselines_pt.png)" in text
    assert "| oracle |" in text


def test_the_sweeps_target_built_one_csv_and_figure_per_sweep(run_dir):
    from hybridnav.experiments.sweeps import load_sweeps

    res = run_dir / "results"
    sw = load_sweeps(run_dir / "configs" / "sweeps_ci.yaml")
    for s in sw.sweeps:
        table = pd.read_csv(res / "sweeps" / f"{s.name}.csv")
        assert len(table) == len(s.values) * len(sw.methods) * len(sw.seeds), s.name
        assert set(table["value"]) == set(s.values)
        for ext in ("png", "pdf", "json"):
            assert (res / "sweeps" / f"{s.name}.{ext}").is_file()
    # the experiment's own values are one point, trained once for every sweep
    assert (res / "sweeps" / "points" / "base" / "config.yaml").is_file()
    text = (res / "REPORT.md").read_text()
    assert "## Sweeps" in text and "![sweep lattice](sweeps/lattice.png)" in text


def test_the_metrics_carry_bootstrap_intervals_and_the_orderings(run_dir):
    agg = run_dir / "results" / "aggregate"
    m = json.loads((agg / "metrics.json").read_text())
    ind = m["methods"]["indirect"]
    assert "E_final_ci_low_m" in ind and "P_10mm_ci_high" in ind and "d_max_ci_low_m" in ind
    assert {"stopped_frac_final", "stopped_frac_final_ci_low", "stopped_frac_final_std"} <= set(ind)
    # seed_values: the per-seed values whose means are the headline metrics
    sv = m["seed_values"]["indirect"]
    assert set(sv) == set(aggregate.SEED_VALUE_KEYS)
    for key, vals in sv.items():
        assert len(vals) == m["meta"]["n_seeds"]
        assert sum(vals) / len(vals) == pytest.approx(ind[key]), key
    assert set(m["orderings"]) == {"E_indirect_lt_direct", "P_10mm_indirect_gt_direct", "T_10mm_indirect_lt_direct"}
    checks = json.loads((run_dir / "results" / "check.json").read_text())
    names = {c["name"] for c in checks}
    assert {"ordering_ci:E_indirect_lt_direct", "ordering_ci:T_10mm_indirect_lt_direct"} <= names
    assert not any(c["gate"] for c in checks if c["name"].startswith("ordering_ci:"))
    summ = pd.read_csv(agg / "PT_summary.csv")
    assert {"P_ci_low", "T_ci_high"} <= set(summ.columns)
