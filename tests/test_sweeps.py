"""The sweeps (hybridnav/experiments/sweeps.py, hybridnav sweep, workflow/rules/sweeps.smk)."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import forked_cli
import pandas as pd
import pytest
import yaml
from conftest import copy_workflow

from hybridnav.core.errors import ConfigError
from hybridnav.experiments.sweeps import load_sweeps, own_overrides, point_id, points

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"


def _paper():
    return yaml.safe_load((CONFIGS / "paper.yaml").read_text()), yaml.safe_load(
        (CONFIGS / "robots" / "khepera.yaml").read_text())


def test_the_sweeps_file_lists_the_issue_sweeps():
    sw = load_sweeps(CONFIGS / "sweeps.yaml")
    got = {s.name: (s.keys, s.values) for s in sw.sweeps}
    assert got["lattice"] == (("ekm.rows", "ekm.cols"), (5, 10, 15, 20))
    assert got["beta"][1] == (0.5, 0.65, 0.8, 0.95)
    assert got["period"][1] == (0.512, 1.024, 2.048)
    assert got["wheel_noise"][1] == (0.0, 0.05, 0.1, 0.2)
    assert got["motor_tau"][0] == ("robot_overrides.motor_time_constant_s",)
    assert sw.seeds == (0, 1, 2, 3, 4) and sw.methods == ("indirect", "direct") and not sw.overrides


def test_the_ci_sweeps_are_the_same_sweeps_with_fewer_points():
    full, ci = load_sweeps(CONFIGS / "sweeps.yaml"), load_sweeps(CONFIGS / "sweeps_ci.yaml")
    assert [s.name for s in ci.sweeps] == [s.name for s in full.sweeps]
    for a, b in zip(full.sweeps, ci.sweeps, strict=True):
        assert a.keys == b.keys and set(b.values) <= set(a.values) and len(b.values) == 2
        assert a.label == b.label and a.axis == b.axis


def test_the_experiments_own_values_are_one_shared_point():
    base, robot = _paper()
    pts = points(load_sweeps(CONFIGS / "sweeps.yaml"), base, robot)
    ids = [pid for sweep in pts.values() for _, pid, _ in sweep]
    assert ids.count("base") == 5  # one per sweep, 15², beta 0.8, 1.024 s, 10 %, 0.03 s
    assert len(set(ids)) == 19 - 5 + 1
    assert dict((v, p) for v, p, _ in pts["lattice"])[5] == "ekm.cols-5_ekm.rows-5"
    # a robot override equal to the robot file's value is no change
    assert own_overrides(base, robot, {"robot_overrides.motion_noise": 0.1}) == {}
    assert own_overrides(base, robot, {"robot_overrides.motion_noise": 0.2}) == {"robot_overrides.motion_noise": 0.2}
    assert point_id({}) == "base"


@pytest.mark.parametrize("text, message", [
    ("seeds: [0]\nsweeps: {a: {keys: [x], values: [1]}}\nextra: 1\n", "unknown key"),
    ("seeds: []\nsweeps: {a: {keys: [x], values: [1]}}\n", "seeds"),
    ("seeds: [0]\nsweeps: {a: {keys: [x], values: [one]}}\n", "values: expected a list of numbers"),
    ("seeds: [0]\nsweeps: {a: {keys: [x], values: [1, 1]}}\n", "twice"),
    ("seeds: [0]\nsweeps: {a: {keys: [], values: [1]}}\n", "keys"),
    ("seeds: [0]\nmethods: [both]\nsweeps: {a: {keys: [x], values: [1]}}\n", "methods"),
])
def test_a_bad_sweeps_file_is_named(tmp_path, text, message):
    p = tmp_path / "s.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_sweeps(p)


def test_sweep_config_writes_a_valid_point_config(tmp_path):
    from hybridnav.experiments.config import load_experiment

    out = tmp_path / "points" / "p" / "config.yaml"
    r = forked_cli.run(["sweep", "config", "--base", str(CONFIGS / "ci_small.yaml"),
                        "--set=ekm.rows=5", "--set=ekm.cols=5", "--set=robot_overrides.motion_noise=0.2",
                        "--out", str(out)])
    assert r.returncode == 0, r.stderr
    cfg = load_experiment(out)  # the robot and worlds are found from the new place
    assert (cfg.ekm.rows, cfg.ekm.cols) == (5, 5) and cfg.load_robot().motion_noise == 0.2
    bad = forked_cli.run(["sweep", "config", "--base", str(CONFIGS / "ci_small.yaml"),
                          "--set=ekm.rows=-1", "--out", str(tmp_path / "bad.yaml")])
    assert bad.returncode == 2 and "ekm.rows" in bad.stderr and not (tmp_path / "bad.yaml").exists()


def _fake_eval(path: Path, err: float) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    pd.DataFrame({"target": [0, 1], "x": [0.1, 0.2], "y": [0.0, 0.1], "l_m": [0.1, 0.14],
                  "stopped": [True, True], "reason": ["stopped"] * 2, "final_error_m": [err, 2 * err],
                  "steps": [2, 3], "dist_min_m": [[0.05, err], [0.09, 0.02, 2 * err]],
                  "dist_end_m": [[0.05, err], [0.09, 0.02, 2 * err]]}).to_parquet(path)


def test_sweep_results_write_the_table_the_summary_and_the_figure(tmp_path):
    sweeps = tmp_path / "s.yaml"
    sweeps.write_text("seeds: [0, 1, 2]\nmethods: [indirect]\nsweeps:\n  beta: {keys: [architecture.beta], "
                      "values: [0.5, 0.8], label: beta}\n")
    for pid, base_err in (("architecture.beta-0.5", 0.004), ("base", 0.002)):
        for s in range(3):
            _fake_eval(tmp_path / "points" / pid / "indirect" / f"seed{s}" / "test.parquet", base_err * (1 + 0.1 * s))
    out = tmp_path / "out"
    args = ["sweep", "results", "--sweeps", str(sweeps), "--sweep", "beta", "--points",
            str(tmp_path / "points"), "--point", "0.5=architecture.beta-0.5", "--point", "0.8=base", "--out", str(out)]
    r = forked_cli.run(args)
    assert r.returncode == 0, r.stderr
    table = pd.read_csv(out / "beta.csv")
    assert len(table) == 2 * 3 and set(table["point"]) == {"architecture.beta-0.5", "base"}
    summ = pd.read_csv(out / "beta_summary.csv")
    e = summ[(summ["metric"] == "E_m") & (summ["value"] == 0.8)].iloc[0]
    assert e["ci_low"] <= e["mean"] <= e["ci_high"] and e["mean"] == pytest.approx(0.0033, rel=1e-6)
    numbers = json.loads((out / "beta.json").read_text())
    assert numbers["methods"]["indirect"]["E_m"]["ci_low"][1] == pytest.approx(e["ci_low"], rel=1e-6)
    png = (out / "beta.png").read_bytes()
    assert forked_cli.run(args, fresh=True).returncode == 0  # its own hash seed: no set order in the bytes
    assert (out / "beta.png").read_bytes() == png  # no timestamps: the same bytes
    missing = forked_cli.run(args[:-6] + ["--point", "0.5=architecture.beta-0.5", "--out", str(out)])
    assert missing.returncode == 2 and "no point given" in missing.stderr


def test_the_sweeps_and_baselines_targets_plan_on_the_ci_config(tmp_path):
    """A dry run: the named targets exist, reach REPORT.md, and the paper DAG is unchanged
    by them (its own dry run lists no baseline or sweep job)."""
    d = copy_workflow(tmp_path)
    r = subprocess.run(["snakemake", "-n", "-p", "sweeps", "baselines", "--configfile", "configs/ci_small.yaml"],
                       cwd=d, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-3000:]
    out = r.stdout + r.stderr
    for rule in ("sweep_point_config", "sweep_trial", "sweep_results", "baseline_evaluate",
                 "baseline_scenario", "baselines_compare", "report_md"):
        assert f"rule {rule}:" in out or f"localrule {rule}:" in out, rule
    assert "--sweeps results/sweeps" in out and "--baselines results/baselines/aggregate" in out
    plain = subprocess.run(["snakemake", "-n", "-p", "--configfile", "configs/ci_small.yaml"], cwd=d,
                           capture_output=True, text=True)
    assert plain.returncode == 0
    assert "sweep_trial" not in plain.stdout and "baseline_evaluate" not in plain.stdout
    assert "--baselines" not in plain.stdout
