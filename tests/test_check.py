"""hybridnav check: exit code, pass/fail and the exact JSON shape."""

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
           "d_max_m": 0.16, "d_max_mean_m": 0.155, "d_max_std_m": 0.005}
    ind.update({f"scenario_success_{s}": 1.0 for s in SCENARIOS})
    ind.update({f"scenario_success_rate_{s}": 1.0 for s in SCENARIOS})
    direct = {"E_final_m": 0.008, "E_final_std_m": 0.001, "E_50k_m": 0.0085, "E_50k_std_m": 0.001,
              "P_10mm": 0.7, "P_10mm_std": 0.05, "T_10mm": 17.5, "T_10mm_std": 1.0,
              "d_max_m": 0.11, "d_max_mean_m": 0.11, "d_max_std_m": 0.005}
    return {"meta": {"seeds": [0, 1, 2, 3, 4], "scenarios": SCENARIOS, "scenario_methods": ["indirect"]},
            "methods": {"indirect": ind, "direct": direct}}


def strict_targets(tmp_path) -> str:
    data = yaml.safe_load(open("configs/paper_targets.yaml"))
    for b in data["bands"]:
        b["strict"] = True
    data.pop("claims", None)  # every claim strict (the default)
    p = tmp_path / "targets.yaml"
    p.write_text(yaml.safe_dump(data))
    return str(p)


def run(tmp_path, metrics, capsys, *extra, targets=None, reference=None):
    m = tmp_path / "metrics.json"
    m.write_text(json.dumps(metrics))
    ref = tmp_path / "ref"
    ref.mkdir(exist_ok=True)
    if reference is not None:
        (ref / "metrics.json").write_text(json.dumps(reference))
    rc = main(["check", "--metrics", str(m), "--targets", targets or strict_targets(tmp_path),
               "--reference", str(ref), "--json", *extra])
    return rc, json.loads(capsys.readouterr().out)


def by_name(checks):
    return {c["name"]: c for c in checks}


def test_good_metrics_pass_with_exact_json_shape(tmp_path, capsys):
    rc, checks = run(tmp_path, good_metrics(), capsys)
    assert rc == 0
    assert isinstance(checks, list) and checks
    for c in checks:
        assert list(c) == ["name", "paper", "measured", "band", "pass", "strict"]
        assert isinstance(c["name"], str) and isinstance(c["band"], str)
        assert c["paper"] is None or isinstance(c["paper"], float)
        assert c["measured"] is None or isinstance(c["measured"], float)
        assert isinstance(c["pass"], bool) and isinstance(c["strict"], bool)
    assert all(c["pass"] for c in checks), [c for c in checks if not c["pass"]]
    names = by_name(checks)
    assert names["paper:E_final_indirect"]["paper"] == 0.003
    assert names["paper:E_final_indirect"]["measured"] == pytest.approx(0.003)
    assert "claim:scenario_moving_obstacle_indirect_succeeds" in names


def test_strict_band_failure_fails_exit(tmp_path, capsys):
    m = good_metrics()
    m["methods"]["indirect"]["E_final_m"] = 0.0046  # band <= 4.5 mm, never widened
    rc, checks = run(tmp_path, m, capsys)
    assert rc != 0
    assert not by_name(checks)["paper:E_final_indirect"]["pass"]


def test_non_strict_band_failure_is_reported_but_passes_exit(tmp_path, capsys):
    m = good_metrics()
    m["methods"]["direct"]["T_10mm"] = 25.0  # outside [13, 22], but strict: false in the file
    rc, checks = run(tmp_path, m, capsys, targets="configs/paper_targets.yaml")
    c = by_name(checks)["paper:T_10mm_direct"]
    assert not c["pass"] and not c["strict"]
    assert rc == 0


@pytest.mark.parametrize("mutate, name", [
    (lambda m: m["methods"]["direct"].update(E_final_m=0.002), "claim:E_indirect_lt_direct"),
    (lambda m: m["methods"]["direct"].update(T_10mm=8.0), "claim:T_10mm_indirect_lt_direct"),
    (lambda m: m["methods"]["indirect"].update(scenario_success_moving_obstacle=0.0),
     "claim:scenario_moving_obstacle_indirect_succeeds"),
    (lambda m: m["methods"]["indirect"].pop("scenario_success_static_obstacle"),
     "claim:scenario_static_obstacle_indirect_succeeds"),
])
def test_qualitative_claim_failure_fails_exit(tmp_path, capsys, mutate, name):
    m = good_metrics()
    mutate(m)
    rc, checks = run(tmp_path, m, capsys)  # claims strict by default
    assert rc != 0
    c = by_name(checks)[name]
    assert not c["pass"] and c["strict"]


def test_claim_marked_non_strict_is_reported_but_passes_exit(tmp_path, capsys):
    m = good_metrics()
    m["methods"]["indirect"]["scenario_success_static_obstacle"] = 0.0
    data = yaml.safe_load(open(strict_targets(tmp_path)))
    data["claims"] = {"scenario_static_obstacle_indirect_succeeds": {"strict": False}}
    t = tmp_path / "t2.yaml"
    t.write_text(yaml.safe_dump(data))
    rc, checks = run(tmp_path, m, capsys, targets=str(t))
    c = by_name(checks)["claim:scenario_static_obstacle_indirect_succeeds"]
    assert rc == 0 and not c["pass"] and not c["strict"]


def test_repo_targets_keep_ordering_claims_strict():
    claims = check.load_claims("configs/paper_targets.yaml")
    for name in ("E_indirect_lt_direct", "P_10mm_indirect_ge_direct", "T_10mm_indirect_lt_direct"):
        assert claims[name] is True


def test_regression_trips_on_a_few_per_cent(tmp_path, capsys):
    """The DAG is deterministic: the reference is met exactly by a rerun, and a change of
    a few per cent fails (issue 12: the old 3-sigma tolerances could not fail)."""
    ref = good_metrics()
    rc, checks = run(tmp_path, copy.deepcopy(ref), capsys, reference=ref)
    reg = [c for c in checks if c["name"].startswith("regression:")]
    assert rc == 0 and len(reg) >= 10 and all(c["pass"] and c["strict"] for c in reg)
    for key, small, big in (("E_final_m", 0.00305, 0.0032),   # 0.05 mm ok, 0.2 mm (7 %) not
                            ("T_10mm", 9.1, 9.5),             # 0.1 ok, 0.5 steps/m (5.6 %) not
                            ("P_10mm", 0.965, 0.93),          # 0.005 ok, 0.03 not
                            ("scenario_success_rate_static_obstacle", 1.0, 0.9)):
        m = copy.deepcopy(ref)
        m["methods"]["indirect"][key] = small
        rc, checks = run(tmp_path, m, capsys, reference=ref)
        assert rc == 0 and by_name(checks)[f"regression:indirect.{key}"]["pass"], key
        m["methods"]["indirect"][key] = big
        rc, checks = run(tmp_path, m, capsys, reference=ref)
        c = by_name(checks)[f"regression:indirect.{key}"]
        assert rc != 0 and not c["pass"] and c["strict"], key


def test_regression_skipped_against_a_reference_of_another_config(tmp_path, capsys):
    """A reduced or changed config is not compared with the paper run's reference: one
    non-strict check says so."""
    ref = good_metrics()
    ref["meta"]["config_fingerprint"] = "aaaa"
    m = copy.deepcopy(ref)
    m["meta"]["config_fingerprint"] = "bbbb"
    m["methods"]["indirect"]["T_10mm"] = 10.5  # would trip the regression check
    rc, checks = run(tmp_path, m, capsys, reference=ref)
    reg = [c for c in checks if c["name"].startswith("regression:")]
    assert rc == 0 and [c["name"] for c in reg] == ["regression:config"]
    assert not reg[0]["pass"] and not reg[0]["strict"] and "aaaa" in reg[0]["band"]
    m["meta"]["config_fingerprint"] = "aaaa"
    rc, checks = run(tmp_path, m, capsys, reference=ref)
    assert rc != 0 and not by_name(checks)["regression:indirect.T_10mm"]["pass"]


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
    m["methods"]["direct"]["E_final_m"] = 0.001
    out = tmp_path / "check.json"
    rc, checks = run(tmp_path, m, capsys, "--write", str(out))
    assert rc != 0
    assert json.loads(out.read_text()) == checks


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


def test_bad_targets_file_is_a_user_error(tmp_path, capsys):
    p = tmp_path / "t.yaml"
    p.write_text("bands:\n  - {name: x, measure: nope, of: [a.b], max: 1, strict: false}\n")
    m = tmp_path / "m.json"
    m.write_text(json.dumps(good_metrics()))
    assert main(["check", "--metrics", str(m), "--targets", str(p)]) == 2
    assert "measure" in capsys.readouterr().err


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
