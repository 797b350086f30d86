"""architecture.avoidance_rear_gain (beyond the paper, 1 by default; benchmarks/studies/
ekm_plus/ phase 9): the columns of Z of the backward-facing sensors times the gain; 1 is the
robot file's Z and leaves every run as it was."""

from __future__ import annotations

import dataclasses

import numpy as np
from conftest import proportional

from hybridnav.control.avoidance import Avoidance, rear_columns
from hybridnav.experiments import scenarios as S


def _with(cfg, gain):
    return dataclasses.replace(cfg, architecture=dataclasses.replace(cfg.architecture, avoidance_rear_gain=gain))


def test_only_the_rear_sensors_columns_are_scaled(cfg):
    robot = cfg.load_robot()
    assert rear_columns(robot) == [6, 7]  # the Khepera's two sensors at 180 degrees
    base, on = Avoidance.from_robot(robot), Avoidance.from_robot(robot, rear_gain=3.0)
    np.testing.assert_array_equal(on.Z[:, :6], base.Z[:, :6])
    np.testing.assert_array_equal(on.Z[:, 6:], 3.0 * base.Z[:, 6:])
    front = [0, 0, 500, 500, 0, 0, 0, 0]
    rear = [0, 0, 0, 0, 0, 0, 700, 0]
    np.testing.assert_array_equal(on(front), base(front))  # an obstacle ahead: the same c_o
    np.testing.assert_allclose(on(rear), 3.0 * base(rear))  # behind: three times it
    assert base(rear)[0] > 0  # rear-right pushes the left wheel forward: the test can fail


def test_rear_means_a_negative_forward_component():
    """Oblique sensors: 91 deg and -135 deg face backward, 90 deg (sideways) and 45 deg do not."""
    from types import SimpleNamespace

    robot = SimpleNamespace(ir=SimpleNamespace(directions_deg=[90, 91, 45, -135, -90, 180, 0]))
    assert rear_columns(robot) == [1, 3, 5]


def test_the_architecture_uses_it_and_leaves_a_passed_module_alone(cfg):
    from hybridnav.architecture import Architecture, CheckpointMission
    from hybridnav.sim.robot import Simulation

    robot, world = cfg.load_robot(), cfg.load_train_world()
    on = _with(cfg, 2.0)
    with Simulation(world, robot, np.random.default_rng(0)) as sim:
        def arch(**kw):
            return Architecture(sim, proportional(on), on.architecture, CheckpointMission([(0.4, 0.3)], 0.005),
                                rng=np.random.default_rng(0), **kw)

        np.testing.assert_array_equal(arch().avoid.Z, Avoidance.from_robot(robot, rear_gain=2.0).Z)
        mine = Avoidance.from_robot(robot)
        assert arch(avoidance=mine).avoid is mine and np.array_equal(mine.Z, Avoidance.from_robot(robot).Z)


def test_a_run_that_backs_toward_a_wall_changes(cfg):
    """The reversing proportional controller backs toward a checkpoint 2 mm short of the
    west wall of the scenarios' world: its rear sensors see the wall, and with their
    weights doubled the robot ends elsewhere; with the gain at 1 it ends where the robot
    file's Z puts it."""
    from hybridnav.architecture import Architecture, CheckpointMission
    from hybridnav.experiments.baselines import make_baseline
    from hybridnav.sim.robot import Simulation

    robot, world = cfg.load_robot(), S.scenario_world(cfg, "static_obstacle")

    def end(c):
        with Simulation(world, robot, np.random.default_rng(0)) as sim:
            arch = Architecture(sim, make_baseline(c, "proportional_reverse")[0], c.architecture,
                                CheckpointMission([(-0.4675, -0.12)], 0.005), rng=np.random.default_rng(0))
            seen = []
            arch._log_avoidance = lambda t, a, r, pose=None: seen.append(max(r[6:]))
            arch.run(time_limit_s=8.0, stop_when_done=False)
            return sim.pose, max(seen)

    base, rear_seen = end(cfg)
    assert rear_seen > robot.ir.background_max  # the rear sensors read the wall: the test can fail
    assert end(_with(cfg, 1.0))[0] == base
    assert end(_with(cfg, 2.0))[0] != base
