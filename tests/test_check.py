"""hybridnav check: the paper's bands and claims are reported and never set the exit code;
the regression against the reference and the metrics' presence do. The exact JSON shape."""

from __future__ import annotations

import copy
import json

import pytest
import yaml

from hybridnav.analysis import check
from hybridnav.cli import main

SCENARIOS = ["static_obstacle", "moving_obstacle", "changed_environment"]


def good_metrics() -> dict:
    """Metrics meeting every band of configs/paper_targets.yaml and every claim."""
    ind = {"E_final_m": 0.003, "E_final_std_m": 0.0003, "E_50k_m": 0.0032, "E_50k_std_m": 0.0003,
           "P_10mm": 0.96, "P_10mm_std": 0.02, "T_10mm": 9.0, "T_10mm_std": 0.5,
           "d_max_m": 0.16, "d_max_mean_m": 0.155, "d_max_std_m": 0.005, "stopped_frac_final": 0.92}
    ind.update({f"scenario_success_{s}": 1.0 for s in SCENARIOS})
    ind.update({f"scenario_success_rate_{s}": 1.0 for s in SCENARIOS})
    direct = {"E_final_m": 0.008, "E_final_std_m": 0.001, "E_50k_m": 0.0085, "E_50k_std_m": 0.001,
              "P_10mm": 0.7, "P_10mm_std": 0.05, "T_10mm": 17.5, "T_10mm_std": 1.0,
              "d_max_m": 0.11, "d_max_mean_m": 0.11, "d_max_std_m": 0.005}
    return {"meta": {"seeds": [0, 1, 2, 3, 4], "scenarios": SCENARIOS, "scenario_methods": ["indirect"]},
            "methods": {"indirect": ind, "direct": direct}}


def run(tmp_path, metrics, capsys, *extra, targets="configs/paper_targets.yaml", reference=None,
        paper_config="configs/paper.yaml", as_json=True):
    m = tmp_path / "metrics.json"
    m.write_text(json.dumps(metrics))
    ref = tmp_path / "ref"
    ref.mkdir(exist_ok=True)
    (ref / "metrics.json").unlink(missing_ok=True)
    if reference is not None:
        (ref / "metrics.json").write_text(json.dumps(reference))
    rc = main(["check", "--metrics", str(m), "--targets", targets, "--reference", str(ref),
               "--paper-config", paper_config, *(["--json"] if as_json else []), *extra])
    out = capsys.readouterr()
    return rc, (json.loads(out.out) if as_json else out.out + out.err)


def by_name(checks):
    return {c["name"]: c for c in checks}


def paper_fingerprint() -> str:
    from hybridnav.experiments.config import load_experiment

    return load_experiment("configs/paper.yaml").fingerprint()


def test_good_metrics_pass_with_exact_json_shape(tmp_path, capsys):
    rc, checks = run(tmp_path, good_metrics(), capsys)
    assert rc == 0
    assert isinstance(checks, list) and checks
    for c in checks:
        assert tuple(c) == check.CHECK_KEYS
        assert list(c) == ["name", "paper", "measured", "ci_low", "ci_high", "band", "pass", "gate"]
        assert isinstance(c["name"], str) and isinstance(c["band"], str)
        for k in ("paper", "measured", "ci_low", "ci_high"):
            assert c[k] is None or isinstance(c[k], float), (c["name"], k)
        assert c["pass"] is None or isinstance(c["pass"], bool)
        assert isinstance(c["gate"], bool)
    names = by_name(checks)
    evaluated = [c for c in checks if c["pass"] is not None]
    assert all(c["pass"] for c in evaluated), [c for c in evaluated if not c["pass"]]
    assert names["paper:E_final_indirect"]["paper"] == 0.003
    assert names["paper:E_final_indirect"]["measured"] == pytest.approx(0.003)
    assert "claim:scenario_moving_obstacle_indirect_succeeds" in names
    # what gates: the regression and the metrics, never a band, claim or ordering
    for c in checks:
        assert c["gate"] == (check.kind(c) in ("regression", "metric") and c["pass"] is not None), c["name"]
    assert names["metric:all"]["pass"] is True


def test_failing_band_alone_exits_zero(tmp_path, capsys):
    m = good_metrics()
    m["methods"]["indirect"]["E_final_m"] = 0.0046  # band <= 4.5 mm, never widened
    rc, checks = run(tmp_path, m, capsys)
    c = by_name(checks)["paper:E_final_indirect"]
    assert rc == 0 and c["pass"] is False and c["gate"] is False
    assert check.status(c) == "miss"
    m["methods"]["direct"]["T_10mm"] = 25.0  # outside [13, 22] as well
    rc, text = run(tmp_path, m, capsys, as_json=False)
    assert rc == 0 and "miss    paper:T_10mm_direct" in text and "exit 0" in text


@pytest.mark.parametrize("mutate, name", [
    (lambda m: m["methods"]["direct"].update(E_final_m=0.002), "claim:E_indirect_lt_direct"),
    (lambda m: m["methods"]["direct"].update(T_10mm=8.0), "claim:T_10mm_indirect_lt_direct"),
    (lambda m: m["methods"]["direct"].update(P_10mm=0.99), "claim:P_10mm_indirect_ge_direct"),
    (lambda m: m["methods"]["indirect"].update(scenario_success_moving_obstacle=0.0),
     "claim:scenario_moving_obstacle_indirect_succeeds"),
])
def test_failing_claim_alone_exits_zero(tmp_path, capsys, mutate, name):
    m = good_metrics()
    mutate(m)
    rc, checks = run(tmp_path, m, capsys)
    c = by_name(checks)[name]
    assert rc == 0 and c["pass"] is False and c["gate"] is False


@pytest.mark.parametrize("mutate, name, what", [
    (lambda m: m["methods"]["direct"].pop("T_10mm"), "metric:direct.T_10mm", "missing"),
    (lambda m: m["methods"]["indirect"].update(E_final_m=None), "metric:indirect.E_final_m", "not finite"),
    (lambda m: m["methods"]["indirect"].update(E_50k_m=float("nan")), "metric:indirect.E_50k_m", "not finite"),
    (lambda m: m["methods"]["indirect"].pop("scenario_success_static_obstacle"),
     "metric:indirect.scenario_success_static_obstacle", "missing"),
])
def test_missing_or_non_finite_metric_exits_non_zero(tmp_path, capsys, mutate, name, what):
    m = good_metrics()
    mutate(m)
    rc, checks = run(tmp_path, m, capsys)
    c = by_name(checks)[name]
    assert rc != 0 and c["pass"] is False and c["gate"] is True and what in c["band"]
    assert "metric:all" not in by_name(checks)


def test_a_band_of_a_method_not_run_is_not_evaluated(tmp_path, capsys):
    """A user's config with one method: the other method's bands and the orderings are not
    run, which is neither a failure nor a missing metric."""
    m = good_metrics()
    del m["methods"]["direct"]
    rc, checks = run(tmp_path, m, capsys)
    names = by_name(checks)
    assert rc == 0
    assert names["paper:E_final_direct"]["pass"] is None and "not run" in names["paper:E_final_direct"]["band"]
    assert names["paper:E_final_indirect"]["pass"] is True
    assert not any(n.startswith("claim:E_") for n in names)


def test_regression_trips_on_a_few_per_cent(tmp_path, capsys):
    """The DAG is deterministic: the reference is met exactly by a rerun, and a change of
    a few per cent fails the exit (issue 12: the old 3-sigma tolerances could not fail)."""
    ref = good_metrics()
    ref["meta"]["config_fingerprint"] = "aaaa"  # a user's own reference of their config
    rc, checks = run(tmp_path, copy.deepcopy(ref), capsys, reference=ref)
    reg = [c for c in checks if c["name"].startswith("regression:")]
    assert rc == 0 and len(reg) >= 10 and all(c["pass"] and c["gate"] for c in reg)
    for key, small, big in (("E_final_m", 0.00305, 0.0032),   # 0.05 mm ok, 0.2 mm (7 %) not
                            ("T_10mm", 9.1, 9.5),             # 0.1 ok, 0.5 steps/m (5.6 %) not
                            ("P_10mm", 0.965, 0.93),          # 0.005 ok, 0.03 not
                            ("stopped_frac_final", 0.905, 0.85),
                            ("scenario_success_rate_static_obstacle", 1.0, 0.9)):
        m = copy.deepcopy(ref)
        m["methods"]["indirect"][key] = small
        rc, checks = run(tmp_path, m, capsys, reference=ref)
        assert rc == 0 and by_name(checks)[f"regression:indirect.{key}"]["pass"], key
        m["methods"]["indirect"][key] = big
        rc, checks = run(tmp_path, m, capsys, reference=ref)
        c = by_name(checks)[f"regression:indirect.{key}"]
        assert rc != 0 and c["pass"] is False and c["gate"], key


def test_other_config_against_a_reference_of_another_config_exits_zero_and_says_so(tmp_path, capsys):
    """A reduced or user's config is not compared with the paper run's reference: one
    regression:config item, not evaluated (pass None), says so; nothing fails."""
    ref = good_metrics()
    ref["meta"]["config_fingerprint"] = "aaaa"
    m = copy.deepcopy(ref)
    m["meta"]["config_fingerprint"] = "bbbb"
    m["methods"]["indirect"]["T_10mm"] = 10.5  # would trip the regression check
    rc, checks = run(tmp_path, m, capsys, reference=ref)
    reg = [c for c in checks if c["name"].startswith("regression:")]
    assert rc == 0 and [c["name"] for c in reg] == ["regression:config"]
    assert reg[0]["pass"] is None and not reg[0]["gate"] and "aaaa" in reg[0]["band"]
    assert "nothing to regress against" in reg[0]["band"]
    rc, text = run(tmp_path, m, capsys, reference=ref, as_json=False)
    assert rc == 0 and "skip    regression:config" in text and "nothing to regress against" in text
    m["meta"]["config_fingerprint"] = "aaaa"  # the same config: compared, and it trips
    rc, checks = run(tmp_path, m, capsys, reference=ref)
    assert rc != 0 and not by_name(checks)["regression:indirect.T_10mm"]["pass"]


def test_other_config_without_any_reference_exits_zero_and_says_so(tmp_path, capsys):
    m = good_metrics()
    m["meta"]["config_fingerprint"] = "bbbb"
    rc, text = run(tmp_path, m, capsys, as_json=False)
    assert rc == 0 and "skip    regression:reference" in text and "nothing to regress against" in text


def test_paper_run_with_a_stale_or_missing_reference_exits_non_zero(tmp_path, capsys):
    """A run of the shipped configs/paper.yaml (its fingerprint, computed from the
    checkout's file) must regress against a reference of the same config."""
    fp = paper_fingerprint()
    ref = good_metrics()
    ref["meta"]["config_fingerprint"] = "0123456789abcdef"  # made with an older paper.yaml
    m = copy.deepcopy(ref)
    m["meta"]["config_fingerprint"] = fp
    rc, checks = run(tmp_path, m, capsys, reference=ref)
    c = by_name(checks)["regression:config"]
    assert rc != 0 and c["pass"] is False and c["gate"] and "stale" in c["band"]
    assert f"0123456789abcdef != this run's {fp}" in c["band"]  # the two fingerprints, said to differ
    rc, checks = run(tmp_path, m, capsys)  # no reference at all
    c = by_name(checks)["regression:reference"]
    assert rc != 0 and c["pass"] is False and c["gate"]
    ref["meta"]["config_fingerprint"] = fp  # a fresh reference: compared, passes
    rc, checks = run(tmp_path, m, capsys, reference=ref)
    assert rc == 0 and by_name(checks)["regression:indirect.E_final_m"]["pass"]
    # recognised by the fingerprint of the file given as the paper config, not by a name:
    # with another file as the paper config this run is not the paper run
    rc, checks = run(tmp_path, m, capsys, paper_config="configs/ci_small.yaml")
    assert rc == 0 and by_name(checks)["regression:reference"]["pass"] is None


def test_paper_config_that_does_not_exist_is_a_user_error(tmp_path, capsys):
    m = tmp_path / "m.json"
    m.write_text(json.dumps(good_metrics()))
    assert main(["check", "--metrics", str(m), "--paper-config", str(tmp_path / "nope.yaml")]) == 2
    assert "nope.yaml" in capsys.readouterr().err


def test_check_of_the_committed_reference(capsys):
    """hybridnav check on results/reference/metrics.json against itself: every regression
    metric is met exactly and the exit is 0; and the reference is that of the shipped
    configs/paper.yaml (otherwise a run of it fails its check as stale: refresh the
    reference with a full run, workflow/README.md)."""
    ref = json.loads(open("results/reference/metrics.json").read())
    rc = main(["check", "--metrics", "results/reference/metrics.json", "--json"])
    checks = json.loads(capsys.readouterr().out)
    reg = [c for c in checks if c["name"].startswith("regression:")]
    assert ref["meta"]["config_fingerprint"] == paper_fingerprint(), (
        "results/reference/ was made with another config than configs/paper.yaml: it is stale "
        "(snakemake -j2 baselines sweeps reference after a full run)")
    assert rc == 0
    assert len(reg) >= 20 and all(c["pass"] for c in reg)
    assert by_name(checks)["metric:all"]["pass"]


def test_intervals_of_the_bands_and_claims(tmp_path, capsys):
    """Every band and claim has its 95 % interval where the numbers give one: a value's own
    (metrics.json), a ratio's or a relative change's bootstrapped over seed_values (seeds
    of one method paired), a claim's from the orderings; none for one seed's map."""
    m = good_metrics()
    ind, dirc = m["methods"]["indirect"], m["methods"]["direct"]
    ind.update(E_final_ci_low_m=0.0025, E_final_ci_high_m=0.0035)
    m["seed_values"] = {
        "indirect": {"E_final_m": [0.0028, 0.0031, 0.0030, 0.0029, 0.0032],
                     "E_50k_m": [0.0030, 0.0033, 0.0031, 0.0032, 0.0034]},
        "direct": {"E_final_m": [0.007, 0.009, 0.008, 0.0075, 0.0085]},
    }
    m["orderings"] = {"E_indirect_lt_direct": {"metric": "E_final_m", "diff": 0.005, "ci_low": 0.004,
                                               "ci_high": 0.006, "meaning": "mean(direct) - mean(indirect)"}}
    dirc["E_final_m"], ind["E_final_m"] = 0.008, 0.003
    ind["E_50k_m"] = 0.0032
    rc, checks = run(tmp_path, m, capsys)
    names = by_name(checks)
    assert (names["paper:E_final_indirect"]["ci_low"], names["paper:E_final_indirect"]["ci_high"]) == (0.0025, 0.0035)
    r = names["paper:E_final_ratio"]
    assert r["ci_low"] < r["measured"] < r["ci_high"] and r["measured"] == pytest.approx(0.008 / 0.003)
    s = names["paper:E_stabilised_indirect"]
    assert s["ci_low"] is not None and s["ci_low"] <= s["measured"] <= s["ci_high"]
    assert names["paper:d_max_indirect_gt_direct"]["ci_low"] is None  # the first seed's map
    assert names["paper:T_10mm_ratio"]["ci_low"] is None  # no per-seed T here
    c = names["claim:E_indirect_lt_direct"]
    assert (c["ci_low"], c["ci_high"]) == (0.004, 0.006)


def test_repo_targets_have_no_strict_and_no_ratchet():
    text = open("configs/paper_targets.yaml").read()
    assert "NEVER widen a band" in text
    assert "strict" not in text and "ratchet" not in text
    data = yaml.safe_load(text)
    assert set(data) == {"bands"}


@pytest.mark.parametrize("body, word", [
    ("bands:\n  - {name: x, measure: value, of: [a.b], max: 1, strict: true}\n", "strict"),
    ("bands: []\nclaims:\n  E_indirect_lt_direct: {strict: true}\n", "claims"),
    ("bands:\n  - {name: x, measure: nope, of: [a.b], max: 1}\n", "measure"),
])
def test_bad_targets_file_is_a_user_error(tmp_path, capsys, body, word):
    p = tmp_path / "t.yaml"
    p.write_text(body)
    m = tmp_path / "m.json"
    m.write_text(json.dumps(good_metrics()))
    assert main(["check", "--metrics", str(m), "--targets", str(p)]) == 2
    err = capsys.readouterr().err
    assert word in err and len(err.strip().splitlines()) == 1


def test_config_fingerprint_follows_the_robot_file_not_the_paths(tmp_path):
    from hybridnav.experiments.config import load_experiment

    a = load_experiment("configs/paper.yaml")
    assert a.fingerprint() == load_experiment("configs/paper.yaml").fingerprint()
    b = load_experiment("configs/paper.yaml", {"robot_overrides": {"motion_noise": 0.05}})
    c = load_experiment("configs/paper.yaml", {"robot": str(a.path(a.robot).resolve())})
    assert b.fingerprint() != a.fingerprint() == c.fingerprint()
    # the training log's decimation changes no result (test_training), so not the experiment
    training = yaml.safe_load(open("configs/paper.yaml"))["training"]
    d = load_experiment("configs/paper.yaml", {"training": {**training, "log_every": 1}})
    e = load_experiment("configs/paper.yaml", {"training": {**training, "step_cap": 31}})
    assert d.fingerprint() == a.fingerprint() != e.fingerprint()


def test_write_even_when_failing(tmp_path, capsys):
    m = good_metrics()
    m["methods"]["direct"].pop("E_final_m")
    out = tmp_path / "check.json"
    rc, checks = run(tmp_path, m, capsys, "--write", str(out))
    assert rc != 0
    assert json.loads(out.read_text()) == checks
    rc, _ = run(tmp_path, m, capsys, "--exit-zero")
    assert rc == 0


def test_paper_targets_file_bands():
    bands = {b["name"]: b for b in check.load_targets("configs/paper_targets.yaml")}
    assert bands["E_final_indirect"]["max"] == 0.0045
    assert (bands["E_final_direct"]["min"], bands["E_final_direct"]["max"]) == (0.005, 0.012)
    assert bands["E_final_ratio"]["min"] == 1.8
    assert bands["E_stabilised_direct"]["max"] == bands["E_stabilised_indirect"]["max"] == 0.3
    assert bands["P_10mm_indirect"]["min"] == 0.9
    assert (bands["T_10mm_indirect"]["min"], bands["T_10mm_indirect"]["max"]) == (6.5, 11.5)
    assert (bands["T_10mm_direct"]["min"], bands["T_10mm_direct"]["max"]) == (13.0, 22.0)
    assert bands["T_10mm_ratio"]["min"] == 1.4


def test_report_wall_time_counts_only_the_latest_dag_run(tmp_path):
    """Benchmark files left by an earlier run (jobs up to date this time) must not stretch
    the reported DAG wall time: it once read 202.6 min for a 4.7-min run."""
    import os

    from hybridnav.analysis.report import RUN_GAP_S, wall_times

    def job(name, start, seconds):
        f = tmp_path / "bench" / f"{name}.tsv"
        f.parent.mkdir(exist_ok=True)
        f.write_text(f"s\th:m:s\n{seconds}\t0:00:{seconds:02d}\n")
        os.utime(f, (start + seconds, start + seconds))

    t0 = 1_700_000_000.0
    job("old_a", t0, 20)  # an earlier run
    job("old_b", t0 + 10, 30)
    new = t0 + 12_000
    job("new_a", new, 40)  # this run: overlapping jobs, then one after a short pause
    job("new_b", new + 5, 50)
    job("new_c", new + 55 + RUN_GAP_S / 2, 10)
    w = wall_times(tmp_path / "bench")
    assert w["jobs"] == 3 and w["job_seconds"] == 100 and w["earlier_jobs"] == 2
    assert w["dag_seconds"] == pytest.approx(55 + RUN_GAP_S / 2 + 10)
    assert wall_times(tmp_path / "nothing") is None


def test_report_commit_is_the_logs_git_revision(tmp_path):
    """The report's commit and a log's git_revision come from one place
    (hybridnav/core/provenance.py), so they name the same revision."""
    from hybridnav.analysis.report import git_commit
    from hybridnav.core.provenance import git_revision

    rev, dirty = git_revision()
    assert git_commit() in (rev, rev + " (with uncommitted changes)")
    assert git_commit(tmp_path) == "unknown (not a git checkout)"


def test_holdout_intervals_are_spelt_as_the_methods_and_the_old_spelling_still_reads():
    """metrics.json's holdout names its intervals as methods does (before the unit suffix:
    E_ci_low_m, docs/formats.md); REPORT.md's holdout table reads a reference written with
    the spelling of before (E_m_ci_low) to the same text."""
    import pandas as pd

    from hybridnav.analysis.aggregate import HOLDOUT_KEYS, holdout_summary
    from hybridnav.analysis.report import holdout_section

    rows = [["indirect", s, 0.004 + 0.001 * s, 0.003, 0.8, 0.9 + 0.02 * s, 14.0 - s] for s in range(3)]
    summary = holdout_summary(pd.DataFrame(rows, columns=["method", "seed", *HOLDOUT_KEYS]))
    d = summary["indirect"]
    assert {"E_ci_low_m", "E_ci_high_m", "E_stopped_ci_low_m", "P_10mm_ci_low", "stopped_frac_ci_high"} <= d.keys()
    assert not any(k.endswith("_m_ci_low") or k.endswith("_m_ci_high") for k in d)
    assert d["E_ci_low_m"] < d["E_m"] < d["E_ci_high_m"]
    new = holdout_section({"meta": {"holdout_seed": 4711}, "holdout": summary})
    old_d = {}
    for k, v in d.items():
        for part in ("low", "high"):
            if k.endswith(f"_ci_{part}_m"):
                k = k.replace(f"_ci_{part}_m", f"_m_ci_{part}")
        old_d[k] = v
    assert "E_m_ci_low" in old_d
    assert holdout_section({"meta": {"holdout_seed": 4711}, "holdout": {"indirect": old_d}}) == new
    assert "| indirect | holdout | 5 [4, 6] | 80 [80, 80] | 0.92 [0.9, 0.94] | 13 [12, 14] |" in new
