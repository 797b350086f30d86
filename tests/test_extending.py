"""The plug-in points of docs/extending.md, through examples/proportional_controller.py:
a target-reaching module and an avoidance module of one's own run through the same
architecture, protocols, metrics and scenarios as the EKM."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from hybridnav.analysis import metrics
from hybridnav.architecture import ArchitectureConfig
from hybridnav.experiments import protocols
from hybridnav.experiments import scenarios as S

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))
from conftest import proportional  # noqa: E402
from proportional_controller import Proportional, scaled_avoidance  # noqa: E402


def test_proportional_controller_passes_the_test_protocol(cfg):
    """The paper's test and metrics accept any TargetReaching module. This one reaches
    every one of 10 test targets within 10 mm and stops (the EKM does not: findings)."""
    test = dataclasses.replace(cfg.test, n_targets=10)
    df = protocols.evaluate(cfg, proportional(cfg), test)
    s = metrics.summary(df, [0.01])
    assert len(df) == 10 and df.stopped.all()
    assert s["P_10mm"] == 1.0 and s["E_m"] < 0.005, s


def test_controller_turns_toward_the_target_and_stops_inside_stop_m(cfg):
    p = proportional(cfg)
    left, right = p.control(0.5, 0.2)[0]  # ahead on the left: right wheel faster, forward
    assert right > left and left + right > 0
    left, right = p.control(-0.5, 0.2)[0]
    assert left > right
    left, right = p.control(3.0, 0.2)[0]  # behind: turns to it on the spot, never backward
    assert left == -right < 0
    left, right = proportional(cfg, reverse=True).control(3.0, 0.2)[0]  # the reverse one backs
    assert left + right < 0
    c, k = p.control(1.0, 0.002)
    assert k == -1 and not c.any()


def test_custom_modules_run_a_scenario_and_are_named_in_the_summary(cfg, tmp_path):
    calls = []
    avoid = scaled_avoidance(cfg.load_robot(), 0.5)

    def counting(readings):
        calls.append(len(readings))
        return avoid(readings)

    world = S.scenario_world(cfg, "static_obstacle")
    s = S.run_scenario(cfg, world, proportional(cfg), seed=0, out_dir=tmp_path,
                       avoidance=counting)
    assert s["model"] == {"method": "proportional", "step": 0}
    assert json.loads((tmp_path / "summary.json").read_text())["success"] == s["success"]
    assert (tmp_path / "run.mcap").stat().st_size > 0
    # avoidance ran at every 0.128 s tick, with the 8 readings
    assert set(calls) == {8} and len(calls) == pytest.approx(s["sim_time_s"] / 0.128, abs=2)
    assert all(s["checkpoints_reached"]) and s["stopped_at_goal"]


def test_a_module_without_method_or_step_is_named_by_its_class(cfg):
    class Still:
        def control(self, alpha, d):
            return np.zeros(2), -1

    world = dataclasses.replace(S.scenario_world(cfg, "static_obstacle"), time_limit_s=3.0)
    s = S.run_scenario(cfg, world, Still(), seed=0)
    assert s["model"] == {"method": "Still", "step": None}
    assert s["path_length_m"] == 0.0 and not s["success"]


def test_cli_runs_a_controller_of_ones_own(tmp_path):
    """`--controller FILE.py:NAME` in place of `--snapshot` / `--model`."""
    import pandas as pd

    from hybridnav.cli import main

    spec = f"{ROOT / 'examples' / 'proportional_controller.py'}:Proportional"
    out = tmp_path / "p.parquet"
    assert main(["evaluate", "--config", str(ROOT / "configs" / "ci_small.yaml"),
                 "--controller", spec, "--out", str(out)]) == 0
    df = pd.read_parquet(out)
    assert len(df) == 10 and set(df.method) == {"proportional"} and df.stopped.all()
    assert (tmp_path / "p.mcap").stat().st_size > 0
    assert main(["scenario", "changed_environment", "--controller", spec,
                 "--out", str(tmp_path / "s")]) == 0
    s = json.loads((tmp_path / "s" / "summary.json").read_text())
    assert s["model"]["method"] == "proportional" and s["replans"] >= 1


def test_controller_file_may_use_dataclasses_and_its_neighbours(tmp_path):
    """A FILE.py is a real module (dataclasses work), can import a module beside it, and
    NAME may be a ready object; no __pycache__ is left beside it."""
    from hybridnav.commands.common import load_controller

    (tmp_path / "gains.py").write_text("GAIN = 40.0\n")
    (tmp_path / "mine.py").write_text(
        "from __future__ import annotations\n"
        "from dataclasses import dataclass\n"
        "import numpy as np\n"
        "from gains import GAIN\n"
        "@dataclass\n"
        "class Mine:\n"
        "    gain: float = GAIN\n"
        "    def control(self, alpha, d):\n"
        "        return np.array([self.gain * d, self.gain * d]), -1\n"
        "ready = Mine(gain=2.0)\n")
    arch = ArchitectureConfig()
    assert load_controller(f"{tmp_path / 'mine.py'}:Mine", arch).gain == 40.0
    assert load_controller(f"{tmp_path / 'mine.py'}:ready", arch).gain == 2.0
    assert not (tmp_path / "__pycache__").exists()


def test_a_controller_gets_the_runs_parameters(tmp_path):
    """The Eq. 10 weight, the target-reaching period and the speed unit are the run's,
    wherever a Proportional is built: `--controller` hands ``architecture.beta``,
    ``architecture.target_reaching_period_s`` and the robot's ``speed_unit_m_s`` to a NAME
    with parameters of those names (the example's class has no default β of its own),
    through hybridnav evaluate and hybridnav scenario alike."""
    from types import SimpleNamespace

    import pandas as pd
    import yaml

    from hybridnav.cli import main
    from hybridnav.commands.common import load_controller

    example = f"{ROOT / 'examples' / 'proportional_controller.py'}:Proportional"
    for beta in (0.6, 0.8):
        assert load_controller(example, ArchitectureConfig(beta=beta)).beta == beta
    c = load_controller(example, ArchitectureConfig(target_reaching_period_s=0.512),
                        SimpleNamespace(speed_unit_m_s=0.004))
    assert (c.period_s, c.unit_m_s) == (0.512, 0.004)
    assert load_controller(example, ArchitectureConfig()).unit_m_s == 0.008  # no robot: its own
    (tmp_path / "kw.py").write_text(
        "from hybridnav.control.baselines import Proportional\n"
        "class Kw(Proportional):\n"
        "    def __init__(self, **kw):\n"
        "        super().__init__(**kw)\n")
    c = load_controller(f"{tmp_path / 'kw.py'}:Kw", ArchitectureConfig(beta=0.6), SimpleNamespace(speed_unit_m_s=0.004))
    assert (c.beta, c.period_s, c.unit_m_s) == (0.6, 1.024, 0.004)  # **kwargs: all three
    with pytest.raises(TypeError, match="beta"):
        Proportional()  # no β of its own to fall back on
    (tmp_path / "mine.py").write_text(
        "from hybridnav.control.baselines import Proportional\n"
        "class Mine(Proportional):\n"
        "    def __init__(self, beta, period_s):\n"
        "        super().__init__(beta=beta, period_s=period_s)\n"
        "        self.method = f'proportional_beta{beta:g}_period{period_s:g}'\n")
    raw = yaml.safe_load((ROOT / "configs" / "ci_small.yaml").read_text())
    raw["architecture"]["beta"] = 0.6
    raw["architecture"]["target_reaching_period_s"] = 0.512
    raw["test"]["n_targets"] = 2
    for k in ("robot", "train_world", "scenario_world"):
        raw[k] = str(ROOT / "configs" / raw[k])
    config = tmp_path / "beta06.yaml"
    config.write_text(yaml.safe_dump(raw))
    spec = f"{tmp_path / 'mine.py'}:Mine"
    out = tmp_path / "p.parquet"
    assert main(["evaluate", "--config", str(config), "--controller", spec, "--out", str(out),
                 "--no-mcap"]) == 0
    assert set(pd.read_parquet(out).method) == {"proportional_beta0.6_period0.512"}
    assert main(["scenario", "static_obstacle", "--config", str(config), "--controller", spec,
                 "--out", str(tmp_path / "s")]) == 0
    s = json.loads((tmp_path / "s" / "summary.json").read_text())
    assert s["model"]["method"] == "proportional_beta0.6_period0.512"


def test_a_failed_run_leaves_its_log_partial(cfg, tmp_path):
    """A run that raises must not leave a log that says it is complete."""
    from hybridnav.experiments.logging import scenario_logger_factory

    class Breaks:
        calls = 0

        def control(self, alpha, d):
            self.calls += 1
            if self.calls > 3:
                raise RuntimeError("my controller broke")
            return np.zeros(2), -1

    world = S.scenario_world(cfg, "static_obstacle")
    log = tmp_path / "run.mcap"
    with pytest.raises(RuntimeError, match="broke"):
        S.simulate(cfg, world, Breaks(), seed=0,
                   logger_factory=scenario_logger_factory(log, cfg, world, "static_obstacle", 0))
    assert not log.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["run.mcap.partial"]


def test_a_winner_index_without_neurons_is_logged_without_them(cfg, tmp_path):
    from hybridnav.experiments.logging import evaluation_logger_factory
    from hybridnav.recording import read_topic

    class Indexed(Proportional):
        def control(self, alpha, d):
            return super().control(alpha, d)[0], 7  # an index, but no w, M or c

    test = dataclasses.replace(cfg.test, n_targets=2)
    log = tmp_path / "ev.mcap"
    header = {"method": "indexed", "step": None, "meta": {}}
    protocols.evaluate(cfg, proportional(cfg, Indexed), test, logger_factory=evaluation_logger_factory(log, cfg, header, "x"))
    df = read_topic(log, "/controller")
    winners = df["winner"].dropna()  # none once the last target has ended
    assert len(winners) > 10 and (winners == 7).all()
