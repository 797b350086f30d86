"""benchmarks/studies/avoidance_memory/avoidance_memory.py: the memory it measures holds a
strong c_o for the given ticks once the readings fall silent, starts every run empty, and
is the robot's own module at hold 0."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from conftest import benchmark_module

from hybridnav.control.avoidance import Avoidance
from hybridnav.experiments.config import load_experiment

ROOT = Path(__file__).resolve().parents[1]


def test_memory_holds_then_lets_go():
    am = benchmark_module("studies/avoidance_memory/avoidance_memory")
    robot = load_experiment(ROOT / "configs" / "paper.yaml").load_robot()
    plain = Avoidance.from_robot(robot)
    assert type(am.memory_avoidance(robot, 0, 10.0)) is Avoidance
    held = am.memory_avoidance(robot, 2, 10.0)
    near = [0, 0, 0, 900, 0, 0, 0, 0]  # front-right 10 deg sensor: a strong c_o
    quiet = [0] * 8
    c = held(near)
    assert np.array_equal(c, plain(near)) and np.max(np.abs(c)) >= 10
    assert np.array_equal(held(quiet), c) and np.array_equal(held(quiet), c)  # two ticks held
    assert np.array_equal(held(quiet), np.zeros(2))  # then silent again
    held(near)
    held.reset()
    assert np.array_equal(held(quiet), np.zeros(2))  # a new run holds nothing
    weak = [0, 0, 0, 0, 0, 0, 0, 30]  # rear-left, faint: below `strong`, never held
    assert np.max(np.abs(held(weak))) < 10 and np.array_equal(held(quiet), np.zeros(2))
