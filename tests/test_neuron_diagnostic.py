"""benchmarks/studies/ideal_map/neuron_diagnostic.py --own-fit-out: the map refitted to
each neuron's own late samples (the probe of search phase T)."""

from __future__ import annotations

import numpy as np
import pandas as pd
from conftest import benchmark_module

from hybridnav.control.ekm import EKM, EKMConfig


def test_own_fit_replaces_only_the_neurons_with_enough_late_samples(tmp_path):
    nd = benchmark_module("studies/ideal_map/neuron_diagnostic")
    ekm = EKM(EKMConfig(rows=3, cols=3, alpha_scale_rad=1.0), "indirect", 20.0, np.random.default_rng(0))
    ekm.step = 100
    before = ekm.M.copy()
    M_true = np.array([[2.0, 5.0], [-1.0, 3.0]])
    rng = np.random.default_rng(1)
    rows = []
    for step in range(100):
        va, vd = rng.normal(0, 0.3), abs(rng.normal(0.05, 0.02))
        u = np.array([va / ekm.config.alpha_scale_rad, vd / ekm.config.d_scale_m])
        c = M_true @ u
        k = 4 if step % 10 else 7  # neuron 4 wins 90 samples, neuron 7 wins 10 (5 of them late)
        rows.append((step, va, vd, c[0], c[1], k))
    rec = pd.DataFrame(rows, columns=["step", "v_alpha", "v_d", "c_p0", "c_p1", "k"])
    out = tmp_path / "own.npz"
    nd.write_own_fit(ekm, {"meta": {"seed": 3}, "step": 100}, rec, late_from=50, few=10, out=out)
    own, header = EKM.load(out)
    assert np.allclose(own.M[4], M_true)
    assert np.array_equal(own.M[7], before[7])  # 5 late samples < few: kept
    others = [i for i in range(9) if i not in (4,)]
    assert np.array_equal(own.M[others], before[others])
    assert np.array_equal(own.w, ekm.w)
    assert header["meta"]["replaced"] == 1 and header["meta"]["seed"] == 3
    assert np.array_equal(ekm.M, before)  # the learned map itself is left as it was


def test_the_diagnostic_reruns_the_training_and_reports(tmp_path, capsys):
    """End to end on a short run: the training is re-run byte for byte, the per-neuron table
    and the own-fit map are written; a snapshot of another config is refused."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    cfg = root / "configs" / "ci_small.yaml"
    out = tmp_path / "t"
    subprocess.run([sys.executable, "-m", "hybridnav", "train", "--config", str(cfg), "--method", "indirect",
                    "--seed", "0", "--out", str(out), "--no-mcap"], check=True, capture_output=True)
    snap = out / "snap_003000.npz"
    nd = benchmark_module("studies/ideal_map/neuron_diagnostic")
    args = ["--snapshot", str(snap), "--config", str(cfg), "--neurons", str(tmp_path / "n.csv"),
            "--json", str(tmp_path / "r.json"), "--own-fit-out", str(tmp_path / "own.npz"), "--few", "3"]
    assert nd.main(args) == 0
    text = capsys.readouterr().out
    assert "is the snapshot's bytes" in text
    table = pd.read_csv(tmp_path / "n.csv")
    assert len(table) == 225 and table["won_all"].sum() == 2999
    assert json.loads((tmp_path / "r.json").read_text())["seed"] == 0
    own, header = EKM.load(tmp_path / "own.npz")
    learned, _ = EKM.load(snap)
    assert header["meta"]["replaced"] > 0 and np.array_equal(own.w, learned.w)
    try:
        nd.main(["--snapshot", str(snap)])  # configs/paper.yaml: not what it was trained with
    except SystemExit as e:
        assert "another config" in str(e)
    else:
        raise AssertionError("a snapshot of another config was accepted")
