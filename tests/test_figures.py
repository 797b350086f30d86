"""Figures 1-9: every file is written, the numbers files hold the synthetic inputs'
values, missing inputs fail early with the file's name, and a rerun is byte-identical."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hybridnav.cli import main as cli
from hybridnav.control.ekm import EKM, EKMConfig
from hybridnav.experiments.config import load_experiment
from hybridnav.figures import common, scenario_plot

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs/paper.yaml"
STEPS = [0, 1000, 2000]
E_VALUES = {  # method -> seed -> E per snapshot [m]
    "indirect": {0: [0.02, 0.006, 0.003], 1: [0.03, 0.008, 0.005]},
    "direct": {0: [0.02, 0.010, 0.008], 1: [0.04, 0.012, 0.010]},
}
EPS = [0.005, 0.01, 0.025]
NEW_CP = (0.10, 0.12)  # the replanned checkpoint of the synthetic Fig. 9 run
OLD_CP = (0.17, -0.11)


def _aggregate(d: Path) -> None:
    d.mkdir(parents=True)
    rows, summ = [], []
    for m, seeds in E_VALUES.items():
        for s, es in seeds.items():
            for step, e in zip(STEPS, es, strict=True):
                rows.append({"method": m, "seed": s, "snapshot_step": step, "E_m": e, "E_stopped_m": e,
                             "stopped_frac": 1.0, "P_10mm": 0.9, "T_10mm": 10.0})
        arr = np.array(list(seeds.values()))
        for i, step in enumerate(STEPS):
            summ.append({"method": m, "snapshot_step": step, "E_mean_m": arr[:, i].mean(),
                         "E_std_m": arr[:, i].std(ddof=1), "E_min_m": arr[:, i].min(),
                         "E_max_m": arr[:, i].max(), "n_seeds": len(seeds)})
    pd.DataFrame(rows).to_csv(d / "E.csv", index=False)
    pd.DataFrame(summ).to_csv(d / "E_summary.csv", index=False)
    pt, pts = [], []
    for m, base in (("indirect", 0.9), ("direct", 0.7)):
        for i, eps in enumerate(EPS):
            for s in (0, 1):
                pt.append({"method": m, "seed": s, "eps_m": eps, "P": base + 0.02 * i + 0.01 * s, "T": 9.0 + s})
            pts.append({"method": m, "eps_m": eps, "P_mean": base + 0.02 * i + 0.005, "P_std": 0.007,
                        "T_mean": 9.5 if i else float("nan"), "T_std": 0.7})
    pd.DataFrame(pt).to_csv(d / "PT.csv", index=False)
    pd.DataFrame(pts).to_csv(d / "PT_summary.csv", index=False)
    neurons = []
    for m, dmax in (("direct", 0.11), ("indirect", 0.16)):
        for s in (1, 0):  # seed 0 must be chosen although listed second
            for k in range(9):
                neurons.append({"method": m, "seed": s, "neuron": k, "row": k // 3, "col": k % 3,
                                "alpha_rad": -3.0 + 0.75 * k, "d_m": dmax * k / 8 * (1.0 if s == 0 else 0.5)})
    pd.DataFrame(neurons).to_csv(d / "neurons.csv", index=False)
    pd.DataFrame([{"method": "direct", "seed": 0, "d_max_m": 0.11},
                  {"method": "indirect", "seed": 0, "d_max_m": 0.16}]).to_csv(d / "neurons_summary.csv", index=False)
    pd.DataFrame([{"method": "indirect", "scenario": "static_obstacle", "success": True, "contacts": 0}]).to_csv(
        d / "scenarios.csv", index=False)


def _run(d: Path, scenario: str, *, dict_replaced: bool, shift: float = 0.0) -> None:
    d.mkdir(parents=True)
    t = np.round(np.arange(0, 20.0, 0.128), 9)
    x = -0.36 + 0.72 * t / t[-1]
    y = -0.12 + 0.08 * np.sin(t / 3.0) + shift
    traj = pd.DataFrame({"t_s": t, "x": x, "y": y, "theta": np.full_like(t, 0.1)})
    if scenario == "moving_obstacle":
        phi = math.pi / 2 + 0.03 / 0.08 * t
        traj["circler_x"] = 0.08 * np.cos(phi)
        traj["circler_y"] = -0.02 + 0.08 * np.sin(phi)
    traj.to_parquet(d / "trajectory.parquet", index=False)
    first = [[-0.17, 0.0], list(OLD_CP), [0.36, -0.04]]
    events = [{"t_s": 3.0, "kind": "checkpoint", "message": "reached 0"}]
    summary = {"scenario": scenario, "first_plan": first, "checkpoints": first, "checkpoints_reached": [True] * 3,
               "replaced_checkpoints": [], "stopped_at_goal": True, "success": True, "contacts": 0}
    if scenario == "changed_environment":
        summary["enabled"] = ["lower_door"]
        summary["checkpoints"] = [first[0], list(NEW_CP), first[2]]
        summary["replaced_checkpoints"] = (
            [{"xy": list(OLD_CP), "closest_m": 0.1, "reached": False}] if dict_replaced else [list(OLD_CP)])
        events += [{"t_s": 3.0, "kind": "door", "message": "door lower_door closes", "door": "lower_door",
                    "open": False},
                   {"t_s": 3.256, "kind": "replan", "message": "new checkpoints",
                    "checkpoints": [list(NEW_CP), [0.36, -0.04]]}]
    (d / "summary.json").write_text(json.dumps(summary))
    (d / "events.json").write_text(json.dumps(events))


def _snapshot(path: Path) -> None:
    ekm = EKM(EKMConfig(rows=3, cols=4), "indirect", 20.0, np.random.default_rng(3))
    ekm.w[:, 1] = np.linspace(0.0, 0.15, 12)
    ekm.save(path, meta={"seed": 0})


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    root = tmp_path_factory.mktemp("fig_inputs")
    _aggregate(root / "aggregate")
    for scen in scenario_plot.SCENARIO_OF_FIGURE.values():
        _run(root / "scenarios" / "indirect" / scen, scen, dict_replaced=True)
    _run(root / "scenarios" / "direct" / "static_obstacle", "static_obstacle", dict_replaced=False, shift=0.01)
    _snapshot(root / "snap.npz")
    return root


def _figures(inputs: Path, out: Path, *extra: str) -> int:
    return cli(["figures", "--config", str(CONFIG), "--aggregate", str(inputs / "aggregate"),
                "--scenarios", str(inputs / "scenarios"), "--snapshot", str(inputs / "snap.npz"),
                "--out", str(out), *extra])


@pytest.fixture(scope="module")
def built(inputs, tmp_path_factory):
    out = tmp_path_factory.mktemp("figs")
    assert _figures(inputs, out) == 0
    return out


def _numbers(out: Path, n: int) -> dict:
    return json.loads((out / f"fig{n}.json").read_text())


def test_all_27_files(built):
    names = sorted(p.name for p in built.iterdir())
    assert names == sorted(f"fig{n}.{ext}" for n in range(1, 10) for ext in ("png", "pdf", "json"))
    assert all((built / n).stat().st_size > 0 for n in names)


def test_fig4_means_and_seeds(built):
    got = _numbers(built, 4)["methods"]
    assert set(got) == set(E_VALUES)
    for m, seeds in E_VALUES.items():
        arr = np.array(list(seeds.values()))
        assert got[m]["snapshot_step"] == STEPS
        assert got[m]["E_mean_m"] == pytest.approx(arr.mean(axis=0), rel=1e-8)
        assert got[m]["E_std_m"] == pytest.approx(arr.std(axis=0, ddof=1), rel=1e-8)
        assert got[m]["seeds"]["1"]["E_m"] == pytest.approx(seeds[1])


def test_fig5_eps_and_nan(built):
    ind = _numbers(built, 5)["methods"]["indirect"]
    assert ind["eps_m"] == pytest.approx(EPS)
    assert ind["P_mean"] == pytest.approx([0.905, 0.925, 0.945])
    assert ind["T_mean"][0] is None and ind["T_mean"][1] == 9.5  # NaN -> null, not plotted


def test_fig3_z_matches_config(built):
    robot = load_experiment(CONFIG).load_robot()
    got = _numbers(built, 3)
    assert got["Z"] == robot.avoidance_Z
    assert [s["direction_deg"] for s in got["sensors"]] == robot.ir.directions_deg
    lines = got["lines"]
    assert len(lines) == 16
    assert all(ln["dotted"] == (ln["z"] < 0) for ln in lines)


def test_fig6_first_seed_and_dmax(built):
    got = _numbers(built, 6)["methods"]
    assert got["direct"]["seed"] == 0 and got["indirect"]["seed"] == 0
    assert got["direct"]["d_max_m"] == pytest.approx(0.11)
    assert got["indirect"]["d_max_m"] == pytest.approx(0.16)
    assert got["indirect"]["n_neurons"] == 9


def test_fig1_rates_from_config(built):
    cfg = load_experiment(CONFIG)
    mods = _numbers(built, 1)["modules"]
    assert mods["target_reaching"]["period_s"] == cfg.architecture.target_reaching_period_s
    assert mods["obstacle_avoidance"]["period_s"] == cfg.architecture.avoidance_period_s
    assert mods["planning"]["delay_s"] == cfg.architecture.planner_delay_s
    assert mods["fusion"]["beta"] == cfg.architecture.beta
    assert mods["homeostatic"]["period_s"] == cfg.load_robot().physics_dt_s


def test_fig2_commands_are_M_w(built, inputs):
    ekm, _ = EKM.load(inputs / "snap.npz")
    got = _numbers(built, 2)
    scale = np.array([1 / ekm.config.alpha_scale_rad, 1 / ekm.config.d_scale_m])
    want = np.einsum("nij,nj->ni", ekm.M, ekm.w * scale)
    assert np.array(got["c"]) == pytest.approx(want, rel=1e-8)
    assert len(got["highlighted"]) == 2


def test_fig9_new_and_replaced_checkpoints(built):
    got = _numbers(built, 9)
    cps = got["checkpoints"]
    assert cps["new"] == [list(NEW_CP)]
    assert cps["replaced"] == [list(OLD_CP)]
    assert list(OLD_CP) not in cps["kept"]
    assert got["doors"]["lower_door"]["open_at_end"] is False
    assert got["world"]["doors"][0]["closed"] is True


def test_fig8_mover_and_fig7_overlay(built):
    f8 = _numbers(built, 8)
    assert f8["movers"][0]["name"] == "circler"
    assert len(f8["movers"][0]["t_s"]) == scenario_plot.N_MOVER_BODIES
    f7 = _numbers(built, 7)
    assert f7["overlay"]["method"] == "direct"
    assert f7["world"]["boxes"][0]["name"] == "static_box"
    # body outlines every 1.024 s over a 20 s run
    assert len(f7["outlines"]["t_s"]) == 20
    assert f8["overlay"] is None


def test_rerun_is_byte_identical(inputs, built, tmp_path):
    assert _figures(inputs, tmp_path) == 0
    for p in sorted(built.iterdir()):
        assert (tmp_path / p.name).read_bytes() == p.read_bytes(), p.name


def test_list_form_replaced_checkpoints(tmp_path):
    cfg = load_experiment(CONFIG)
    _run(tmp_path / "indirect" / "changed_environment", "changed_environment", dict_replaced=False)
    got = scenario_plot.make(9, cfg, tmp_path, tmp_path / "out")
    assert got["checkpoints"]["replaced"] == [list(OLD_CP)]


def test_missing_input_names_file_and_writes_nothing(inputs, tmp_path, capsys):
    out = tmp_path / "out"
    rc = cli(["figures", "--config", str(CONFIG), "--aggregate", str(tmp_path / "nowhere"),
              "--scenarios", str(inputs / "scenarios"), "--snapshot", str(inputs / "snap.npz"), "--out", str(out)])
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "nowhere/E.csv" in err
    assert not out.exists()


def test_only_selected(inputs, tmp_path):
    assert _figures(inputs, tmp_path, "--only", "3", "1") == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        f"fig{n}.{e}" for n in (1, 3) for e in ("png", "pdf", "json"))
    assert _figures(inputs, tmp_path, "--only", "10") == 2


def test_figure_script_main(inputs, tmp_path):
    from hybridnav.figures import fig4

    assert fig4.main(["--aggregate", str(inputs / "aggregate"), "--out", str(tmp_path)]) == 0
    assert (tmp_path / "fig4.json").is_file()
    assert fig4.main(["--aggregate", str(tmp_path / "none"), "--out", str(tmp_path)]) == 2


def test_round_sig_and_clean():
    assert common.round_sig(1.23456789012345) == 1.23456789
    assert common.round_sig(float("nan")) is None
    assert common.clean({"a": np.float32(0.5), "b": (np.int64(2),), "c": np.array([1.0, 2.0])}) == {
        "a": 0.5, "b": [2], "c": [1.0, 2.0]}
    text = common.dumps({"b": 1, "a": 2})
    assert text.index('"a"') < text.index('"b"')
