"""Every controller side by side (hybridnav/analysis/compare.py, hybridnav/analysis/beyond_paper.py) on
hand-made test records and scenario summaries."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pandas as pd
import pytest

from hybridnav.analysis.beyond_paper import baselines_section
from hybridnav.analysis.compare import aggregate_controllers
from hybridnav.experiments.config import load_experiment

ROOT = Path(__file__).resolve().parents[1]


def _records(err: float) -> pd.DataFrame:
    return pd.DataFrame({"target": [0, 1], "x": [0.1, 0.2], "y": [0.0, 0.1], "l_m": [0.1, 0.2],
                         "stopped": [True, False], "reason": ["stopped", "step_cap"],
                         "final_error_m": [err, 3 * err], "steps": [2, 3],
                         "dist_min_m": [[0.05, err], [0.09, 0.02, 3 * err]],
                         "dist_end_m": [[0.05, err], [0.09, 0.02, 3 * err]]})


def _summary(success: bool, eff: float | None, contacts: int) -> dict:
    return {"success": success, "contacts": contacts, "contacts_by_body": {"walls": contacts} if contacts else {},
            "final_error_m": 0.001, "path_length_m": 0.8, "path_efficiency": eff, "min_clearance_m": 0.004,
            "time_to_goal_s": 20.0 if eff else None, "smoothness_units": 0.5}


def test_the_table_of_every_controller(tmp_path):
    cfg = dataclasses.replace(load_experiment(ROOT / "configs" / "paper.yaml"), seeds=[0, 1, 2],
                              methods=["indirect"], scenario_methods=["indirect"], baselines=["oracle"],
                              scenarios=["static_obstacle"], epsilons_m=[0.005, 0.01, 0.025])
    final = cfg.snapshot_steps()[-1]
    for s in range(3):
        p = tmp_path / "eval" / "indirect" / f"seed{s}" / f"step{final}.parquet"
        p.parent.mkdir(parents=True)
        _records(0.004 + 0.001 * s).to_parquet(p)
        q = tmp_path / "baselines" / "eval" / "oracle" / f"seed{s}" / "test.parquet"
        q.parent.mkdir(parents=True)
        _records(0.0005).to_parquet(q)
    for base, runs in ((tmp_path / "scen" / "indirect", [_summary(False, None, 2)] * 4),
                       (tmp_path / "baselines" / "scenarios" / "oracle", [_summary(True, 0.9, 0)] * 3
                        + [_summary(False, None, 1)])):
        v = base / "static_obstacle" / "variants" / "variants.json"
        v.parent.mkdir(parents=True)
        v.write_text(json.dumps({"variants": [{"variant": i, **r} for i, r in enumerate(runs)]}))
    out = tmp_path / "agg"
    aggregate_controllers(cfg, tmp_path / "eval", tmp_path / "scen", tmp_path / "baselines", out)
    ctl = pd.read_csv(out / "controllers.csv").set_index("controller")
    assert list(ctl.index) == ["indirect", "oracle"]
    assert ctl.loc["indirect", "E_mean_m"] == pytest.approx((0.008 + 0.010 + 0.012) / 3)  # (e + 3e)/2 a seed
    assert ctl.loc["indirect", "E_ci_low_m"] <= ctl.loc["indirect", "E_mean_m"] <= ctl.loc["indirect", "E_ci_high_m"]
    assert ctl.loc["oracle", "E_mean_m"] == pytest.approx(0.001) and ctl.loc["oracle", "E_ci_low_m"] == pytest.approx(0.001)
    assert ctl.loc["oracle", "success_rate_mean"] == 0.75 and ctl.loc["indirect", "success_rate_mean"] == 0.0
    assert ctl.loc["oracle", "path_efficiency_mean"] == pytest.approx(0.9)  # over the runs at the goal
    assert ctl.loc["indirect", "contacts_mean"] == 2.0
    runs = pd.read_csv(out / "scenario_runs.csv")
    assert len(runs) == 8 and set(runs["contacts_by_body"].dropna()) == {"walls:2", "walls:1"}
    pt = pd.read_csv(out / "controllers_PT_summary.csv")
    assert set(pt["controller"]) == {"indirect", "oracle"} and len(pt) == 2 * 3
    text = baselines_section(out, tmp_path / "figs", tmp_path / "REPORT.md")
    assert "| oracle | 1 [1, 1] |" in text and "75 [" in text


def _rl_runs(root: Path) -> Path:
    """A results/rl tree as `snakemake -j2 rl` leaves it, from the committed reference."""
    ref = ROOT / "results" / "reference" / "rl"
    rl = root / "rl"
    (rl / "report").mkdir(parents=True)
    for name in ("controllers.csv", "ppo_runs.csv", "ppo_vs_steps.png", "ppo_vs_steps.json"):
        (rl / "report" / name).write_bytes((ref / name).read_bytes())
    (rl / "select" / "lr1e-3").mkdir(parents=True)
    (rl / "select" / "choice.json").write_text((ref / "select" / "choice.json").read_text())
    (rl / "select" / "lr1e-3" / "train.json").write_text((ref / "select" / "train_lr1e-3.json").read_text())
    (rl / "ppo_100000" / "seed0").mkdir(parents=True)
    (rl / "ppo_100000" / "seed0" / "train.json").write_text(
        (ref / "ppo_100000" / "train_seed0.json").read_text())
    return rl


def test_the_ppo_section_and_its_reference_copy(tmp_path):
    from hybridnav.analysis.beyond_paper import rl_section
    from hybridnav.analysis.check import update_reference_extras
    from hybridnav.core.errors import DataError

    rl = _rl_runs(tmp_path)
    table = pd.read_csv(rl / "report" / "controllers.csv")
    text = rl_section(rl / "report", tmp_path / "REPORT.md")
    for _, r in table.iterrows():  # every controller, PPO in bold with its steps and wall time
        name = f"**{r['controller']}**" if r["kind"] == "ppo" else r["controller"]
        line = next(x for x in text.splitlines() if x.startswith(f"| {name} |"))
        assert f"| {r['E_mean_m'] * 1000:.3g} [" in line
        if r["kind"] == "ppo":
            assert f"| {int(r['training_steps']):,} | {r['training_wall_s_mean'] / 60:.3g} min |" in line
    assert "(rl/report/ppo_vs_steps.png)" in text
    with pytest.raises(DataError, match="PPO table not found"):
        rl_section(tmp_path / "nowhere", tmp_path / "REPORT.md")
    written = update_reference_extras(tmp_path / "ref", rl=rl)
    got = sorted(str(p.relative_to(tmp_path / "ref")) for p in written)
    assert got == sorted(["rl/controllers.csv", "rl/ppo_runs.csv", "rl/ppo_vs_steps.png",
                          "rl/ppo_vs_steps.json", "rl/select/choice.json",
                          "rl/select/train_lr1e-3.json", "rl/ppo_100000/train_seed0.json"])
    (rl / "select" / "choice.json").unlink()  # a missing file: named, and nothing written
    with pytest.raises(DataError, match="choice.json: not found"):
        update_reference_extras(tmp_path / "ref2", rl=rl)
    assert not (tmp_path / "ref2").exists()


def test_the_ppo_table_has_ekm_plus_beside_the_ekms():
    """The PPO table (hybridnav/envs/ppo.py report) takes EKM+'s rows from the reference's
    EKM+ run (results/reference/extended/metrics.json), its numbers as that run reports them."""
    from hybridnav.envs.ppo import _ekm_plus_rows

    cfg = load_experiment(ROOT / "configs" / "paper.yaml")
    ref = ROOT / "results" / "reference"
    rows = {r["controller"]: r for r in _ekm_plus_rows(ref, cfg)}
    m = json.loads((ref / "extended" / "metrics.json").read_text())
    assert set(rows) == {f"ekm_plus_{k}" for k in m["methods"]}
    d, r = m["methods"]["indirect"], rows["ekm_plus_indirect"]
    assert (r["E_mean_m"], r["stopped_frac_mean"], r["T_10mm_mean"], r["training_steps"]) == \
        (d["E_final_m"], d["stopped_frac_final"], d["T_10mm"], 100000)
    assert r["holdout_E_mean_m"] == m["holdout"]["indirect"]["E_m"]
    rates = [d[f"scenario_success_rate_{s}"] for s in ("changed_environment", "moving_obstacle", "static_obstacle")]
    assert r["success_rate_mean"] == pytest.approx(sum(rates) / 3)
    assert _ekm_plus_rows(ROOT / "configs", cfg) == []  # a reference without an EKM+ run
