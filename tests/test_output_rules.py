"""benchmarks/studies/output_rules/output_rules.py (search phase T): the rules minimise
Eq. 7 as they say, and leave Eq. 6 as the EKM has it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import benchmark_module

from hybridnav.control.ekm import EKM, EKMConfig


@pytest.fixture(scope="module")
def rules():
    return benchmark_module("studies/output_rules/output_rules")


def _map(seed: int = 0, **cfg) -> EKM:
    config = dataclasses.replace(EKMConfig(rows=4, cols=5, a_set="count", a_set_k=3,
                                           sigma_start=0.4, sigma_end=0.4, eta_start=0.1,
                                           eta_end=0.1, alpha_scale_rad=1.0), **cfg)
    return EKM(config, "indirect", 20.0, np.random.default_rng(seed))


def _samples(n: int, M_true: np.ndarray, ekm: EKM, rng) -> list[tuple[float, float, np.ndarray]]:
    """Displacements near neuron 7's w and the commands an exactly linear robot gives them."""
    a0, d0 = ekm.w[7]
    out = []
    for _ in range(n):
        va, vd = a0 + rng.normal(0, 0.05), max(0.0, d0 + rng.normal(0, 0.005))
        u = np.array([va / ekm.config.alpha_scale_rad, vd / ekm.config.d_scale_m])
        out.append((va, vd, M_true @ u))
    return out


@pytest.mark.parametrize("rule,par", [("rls", {"lam": 1.0, "p0": 1e6}), ("nlms", {"eps": 1e-3})])
def test_eq6_is_the_ekms(rules, rule, par):
    """The w_i move exactly as EKM._train_numpy moves them; only the M_i differ."""
    a, b = _map(), _map()
    a.train = rules.rule_train(a, rule, **par)
    for va, vd, c in _samples(30, np.array([[3.0, -2.0], [1.0, 4.0]]), a, np.random.default_rng(1)):
        ka = a.train(va, vd, c)
        kb = b._train_numpy(va, vd, c)
        assert ka == kb
    assert np.array_equal(a.w, b.w)
    assert a.step == b.step == 30
    assert not np.array_equal(a.M, b.M)


def test_rls_recovers_a_linear_law(rules):
    """With no forgetting and a weak prior, RLS lands on the least-squares M of the samples
    the neuron won: for commands that are exactly linear in u, the law itself."""
    ekm = _map()
    ekm.train = rules.rule_train(ekm, "rls", lam=1.0, p0=1e8)
    M_true = np.array([[3.0, -2.0], [1.0, 4.0]])
    ks = [ekm.train(va, vd, c) for va, vd, c in _samples(200, M_true, ekm, np.random.default_rng(2))]
    k = max(set(ks), key=ks.count)
    assert np.allclose(ekm.M[k], M_true, atol=1e-3)


def test_nlms_step_is_scale_free(rules):
    """One NLMS step with G = 1 removes the fraction eta |u|²/(eps + |u|²) of the winner's
    error, whatever the size of u (Eq. 8's step would scale with |u|²)."""
    ekm = _map(sigma_start=0.01, sigma_end=0.01)  # the winner alone
    ekm.train = rules.rule_train(ekm, "nlms", eps=1e-12)
    va, vd = ekm.w[7]
    va, vd = va + 1e-3, vd + 1e-4
    c = np.array([5.0, -5.0])
    before = ekm.M.copy()
    k = ekm.train(va, vd, c)
    u = np.array([va / ekm.config.alpha_scale_rad, vd / ekm.config.d_scale_m])
    e0, e1 = c - before[k] @ u, c - ekm.M[k] @ u
    assert np.allclose(e1, (1.0 - 0.1) * e0, rtol=1e-6)


def test_rejects_bad_rule(rules):
    with pytest.raises(ValueError, match="rule must be"):
        rules.rule_train(_map(), "newton")
    direct = EKM(EKMConfig(rows=2, cols=2), "direct", 20.0, np.random.default_rng(0))
    with pytest.raises(ValueError, match="indirect"):
        rules.rule_train(direct, "rls")


def test_verdicts_weigh_each_rule_against_the_pick(rules, tmp_path):
    """A rule lower than the recorded pick by more than a paired SE is flagged for a real
    implementation; one within a SE ties and loses (it is a switch); a worse one is worse."""
    import csv
    import json

    search = tmp_path / "tune.csv"
    cols = ["phase", "config", "set", "overrides", "steps", "seed", "method", "E_mm",
            "E_stopped_mm", "stopped", "P10", "T10", "P25", "T25", "d_max_m", "wall_s"]
    with search.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for seed in (10, 11, 12, 13, 14):
            for method in ("indirect", "direct"):
                w.writerow(["R", "configs/paper.yaml", "validation", json.dumps({}), 100000, seed, method,
                            3.0 + 0.1 * seed, 3.0, 0.8, 1.0, 14.0, 1.0, 12.0, 0.15, 5.0])
    out = tmp_path / "rules.csv"
    spread = {10: 0.0, 11: 0.2, 12: -0.2, 13: 0.1, 14: -0.1}
    with out.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["phase", "config", "rule", "params", "steps", "seed", "method", "E_mm",
                    "E_stopped_mm", "stopped", "P10", "T10", "d_max_m", "wall_s"])
        for name, shift in (("low", -2.0), ("tie", -0.05), ("high", 3.0)):
            for seed in (10, 11, 12, 13, 14):
                w.writerow(["T", "configs/paper.yaml", "nlms", json.dumps({"name": name}), 100000, seed,
                            "indirect", 3.0 + 0.1 * seed + shift + spread[seed], 1.0, 0.5, 1.0, 12.0, 0.15, 1.0])
    t = rules.verdicts(out, search).set_index("setting")
    assert t.loc['nlms {"name": "low"}', "verdict"].startswith("lower by more than 1 SE")
    assert t.loc['nlms {"name": "tie"}', "verdict"] == "tie, loses on switches"
    assert t.loc['nlms {"name": "high"}', "verdict"] == "worse by more than 1 SE"
    assert (t.verdict == "CHOSEN").sum() == 1
