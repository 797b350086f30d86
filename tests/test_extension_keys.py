"""The keys beyond the paper that the EKM+ search added (benchmarks/studies/ekm_plus/,
phases 6-9): each holds the paper's behaviour by default and is left out of the config's
dict there (the faithful fingerprint and reference unchanged); set, it is in the dict and
moves the fingerprint; a value out of its range is a one-line ConfigError naming it. What
each key does is tested in its own file (test_avoidance_gain.py, test_reverse_speed_cap.py,
test_around_bearing.py, test_avoidance_rear_gain.py)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

# (block, key, the paper's value, a value that turns it on, values out of range)
KEYS = [
    ("architecture", "avoidance_gain", 1.0, 1.5, [0.0]),
    ("architecture", "reverse_speed_cap_units", 0.0, 4.0, [-1.0]),
    ("training", "around_bearing_max_rad", math.pi, math.pi / 2, [0.0, -1.0, 3.5]),
    ("architecture", "avoidance_rear_gain", 1.0, 2.0, [0.0]),
]


@pytest.mark.parametrize("block,key,default,on_value,bad", KEYS, ids=[k[1] for k in KEYS])
def test_the_paper_by_default_and_left_out_of_the_config(cfg, block, key, default, on_value, bad):
    assert getattr(getattr(cfg, block), key) == default
    assert key not in cfg.as_dict()[block]
    on = dataclasses.replace(cfg, **{block: dataclasses.replace(getattr(cfg, block), **{key: on_value})})
    assert on.as_dict()[block][key] == on_value
    assert on.fingerprint() != cfg.fingerprint()


@pytest.mark.parametrize("block,key,value", [(b, k, v) for b, k, _, _, bad in KEYS for v in bad])
def test_a_value_out_of_range_is_a_one_line_config_error(block, key, value):
    from hybridnav.core.errors import ConfigError
    from hybridnav.experiments.config import load_experiment

    root = Path(__file__).resolve().parents[1]
    with pytest.raises(ConfigError, match=key):
        load_experiment(root / "configs" / "paper.yaml", {block: {key: value}})
