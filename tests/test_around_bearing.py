"""training.around_bearing_max_rad (beyond the paper, pi by default; benchmarks/studies/
ekm_plus/ phase 8): around_robot training checkpoints drawn within a bearing of the robot's
heading. pi is the draw as it was, byte for byte; smaller keeps every checkpoint ahead."""

from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from hybridnav.experiments.protocols import around_targets


def _with(cfg, value):
    return dataclasses.replace(cfg, training=dataclasses.replace(cfg.training, around_bearing_max_rad=value))


def _draw(bearing_max, pose, n=400, seed=3):
    box = [pose]
    return list(itertools.islice(around_targets(np.random.default_rng(seed), (0.0, 0.5), box, bearing_max), n))


def test_pi_is_todays_draw():
    """The old formula, written out: bearing (2a - 1) pi in the world frame, whatever the
    heading (uniform all round is the same draw in every frame)."""
    rng = np.random.default_rng(3)
    old = []
    for a, u in np.concatenate([rng.random((256, 2)), rng.random((256, 2))])[:300]:
        phi = (2.0 * a - 1.0) * math.pi
        old.append((0.1 + 0.5 * u * math.cos(phi), -0.2 + 0.5 * u * math.sin(phi)))
    robot = SimpleNamespace(x=0.1, y=-0.2, theta=2.0)
    assert _draw(math.pi, robot, n=300) == old  # across a batch of 256


def test_the_heading_is_read_when_each_checkpoint_is_drawn():
    """Before the Simulation exists (a start xy in the box) the start heading is used; after,
    the robot's heading at each draw, across the 256-draw batches."""
    start = list(itertools.islice(around_targets(np.random.default_rng(5), (0.1, 0.5), [(0.0, 0.0)],
                                                 math.pi / 4, start_theta=2.5), 50))
    rel = np.arctan2([p[1] for p in start], [p[0] for p in start]) - 2.5
    assert np.abs((rel + math.pi) % (2 * math.pi) - math.pi).max() <= math.pi / 4 + 1e-9
    robot = SimpleNamespace(x=0.0, y=0.0, theta=0.0)
    gen = around_targets(np.random.default_rng(5), (0.1, 0.5), [robot], math.pi / 4)
    for i in range(600):  # the heading turns between draws
        robot.theta = -3.0 + 0.01 * i
        x, y = next(gen)
        rel = math.atan2(y, x) - robot.theta
        assert abs((rel + math.pi) % (2 * math.pi) - math.pi) <= math.pi / 4 + 1e-9, i


def test_smaller_values_keep_every_checkpoint_within_the_bearing_of_the_heading():
    for theta in (0.0, 2.0, -2.8):
        robot = SimpleNamespace(x=0.1, y=-0.2, theta=theta)
        pts = np.array(_draw(math.pi / 2, robot))
        rel = np.arctan2(pts[:, 1] + 0.2, pts[:, 0] - 0.1) - theta
        rel = (rel + math.pi) % (2 * math.pi) - math.pi
        assert np.abs(rel).max() <= math.pi / 2 + 1e-9
        assert np.abs(rel).max() > 1.4  # and the whole half-plane is used
    # all round, the same seed puts about half the checkpoints behind the robot: the test can fail
    pts = np.array(_draw(math.pi, SimpleNamespace(x=0.1, y=-0.2, theta=0.0)))
    assert (pts[:, 0] < 0.1).mean() > 0.4


def test_a_trained_map_differs_only_when_the_key_is_set(cfg, tmp_path):
    """Training with the key at pi gives the snapshot bytes of training without it; pi/2
    trains another map."""
    from hybridnav.experiments.protocols import train

    def run(c, name):
        c = dataclasses.replace(c, training=dataclasses.replace(c.training, steps=600, snapshot_every=600, log_every=0))
        paths = train(c, "indirect", 0, tmp_path / name)
        return Path(paths[-1]).read_bytes()

    base = run(cfg, "base")
    assert run(_with(cfg, math.pi), "pi") == base
    assert run(_with(cfg, math.pi / 2), "ahead") != base
