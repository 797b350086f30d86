"""benchmarks/studies/ekm_search/select_config.py: the selection rule of
tune_ekm_results.md (beside it) groups recorded rows into settings before it weighs them; a
row that changes a hyper-parameter must never be merged into another setting (it would
replace that setting's seeds)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
from conftest import benchmark_module


@pytest.fixture(scope="module")
def sc():
    return benchmark_module("studies/ekm_search/select_config")


def _rows(path: Path, settings: dict[str, tuple[str, dict, float]]) -> None:
    cols = ["phase", "config", "set", "overrides", "steps", "seed", "method", "E_mm",
            "E_stopped_mm", "stopped", "P10", "T10", "P25", "T25", "d_max_m", "wall_s"]
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for phase, over, e in settings.values():
            for seed in (10, 11, 12, 13, 14):
                for method in ("indirect", "direct"):
                    w.writerow([phase, "configs/paper.yaml", "validation", json.dumps(over), 100000,
                                seed, method, e + 0.01 * seed, e, 0.9, 1.0, 12.0, 1.0, 11.0, 0.15, 5.0])


def test_a_shorter_schedule_is_a_setting_of_its_own(sc, tmp_path):
    csv_path = tmp_path / "rows.csv"
    _rows(csv_path, {
        "pick": ("Q", {"ekm.alpha_scale_rad": 1.0, "ekm.eta_end": 0.03}, 3.0),
        "same_schedule": ("R", {"ekm.schedule_steps": 100000}, 3.0),
        "half_schedule": ("R", {"ekm.schedule_steps": 50000}, 9.0),
    })
    t = sc.table(csv_path)
    by = dict(zip(t.setting, t.E, strict=True))
    assert len(t) == 2, t.setting.tolist()  # the explicit 100,000-step schedule is the pick
    assert by["(the rule's pick: configs/paper.yaml)"] == pytest.approx(3.12)
    assert by[json.dumps({"ekm.schedule_steps": 50000})] == pytest.approx(9.12)
    r = sc.apply_rule(t)
    assert r.set_index("setting").loc["(the rule's pick: configs/paper.yaml)", "verdict"] == "CHOSEN"
