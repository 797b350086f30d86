"""The scheduler (paper §2.1, §2.5): module rates in simulated time, checkpoint hand-over
at the next target-reaching tick, and the fusion path of Eq. 10."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from hybridnav.architecture import Architecture, CheckpointMission
from hybridnav.core.kinematics import bearing_distance, quantize_command
from hybridnav.experiments import protocols
from hybridnav.sim import Simulation

CONFIG = "configs/paper.yaml"



class TRLog:
    """A logger that records every target-reaching tick: (t, pose, target, applied, c_p)."""

    def __init__(self, sim):
        self.sim = sim
        self.ticks = []

    def log_target_reaching(self, t, arch, target, applied):
        self.ticks.append((t, arch.u_p, target, applied, arch.c_p.copy(), arch.c_o.copy()))

    def log_avoidance(self, t, arch, readings): ...
    def log_event(self, t, level, kind, msg): ...
    def log_world(self, t, arch): ...
    def close(self): ...


def _arch(cfg, sim, mission, **kw):
    ekm = protocols.new_ekm(cfg, "indirect", 0)
    return Architecture(sim, ekm, kw.pop("config", cfg.architecture), mission,
                        rng=np.random.default_rng(0), **kw)


def test_tick_times_are_the_configured_rates(cfg):
    robot, world = cfg.load_robot(), cfg.load_train_world()
    with Simulation(world, robot, np.random.default_rng(1)) as sim:
        arch = _arch(cfg, sim, CheckpointMission([(0.4, 0.3)], 0.005))
        arch.run(time_limit_s=10.0, stop_when_done=False)
        a = cfg.architecture
        n_tr = math.floor(10.0 / a.target_reaching_period_s + 1e-9) + 1  # 0, 1.024, ... 9.216
        n_av = math.floor(10.0 / a.avoidance_period_s - 1e-9) + 1  # 0, 0.128, ... 9.984
        assert n_tr == 10 and n_av == 79
        np.testing.assert_allclose(arch.tick_log, np.arange(n_tr) * a.target_reaching_period_s,
                                   rtol=0, atol=1e-9)
        np.testing.assert_allclose(arch.av_tick_log, np.arange(n_av) * a.avoidance_period_s,
                                   rtol=0, atol=1e-9)
        assert abs(sim.t - 10.0) < 1e-9


def test_rates_come_from_config(cfg):
    robot, world = cfg.load_robot(), cfg.load_train_world()
    a = dataclasses.replace(cfg.architecture, target_reaching_period_s=0.512, avoidance_period_s=0.064)
    with Simulation(world, robot, np.random.default_rng(1)) as sim:
        arch = _arch(cfg, sim, CheckpointMission([(0.4, 0.3)], 0.005), config=a)
        arch.run(time_limit_s=2.0, stop_when_done=False)
        np.testing.assert_allclose(arch.tick_log, np.arange(4) * 0.512, atol=1e-9)
        np.testing.assert_allclose(arch.av_tick_log, np.arange(32) * 0.064, atol=1e-9)


def test_checkpoint_change_is_picked_up_at_the_next_target_reaching_tick(cfg):
    robot, world = cfg.load_robot(), cfg.load_train_world()
    old, new = (0.4, 0.3), (-0.3, -0.4)
    with Simulation(world, robot, np.random.default_rng(2)) as sim:
        log = TRLog(sim)
        mission = CheckpointMission([old], 0.005)
        arch = _arch(cfg, sim, mission, logger=log)
        arch.run(time_limit_s=1.5, stop_when_done=False)  # stops mid-step, at t = 1.504
        assert 1.024 < sim.t < 2.048
        mission.set_checkpoints([new], sim.t)  # the planner hands out a new checkpoint
        u_before = arch.u_p
        arch.run(time_limit_s=0.48, stop_when_done=False)  # t = 1.984: no tick yet
        assert sim.t < 2.048 and arch.u_p == u_before
        arch.run(time_limit_s=0.2, stop_when_done=False)  # through t = 2.048
        times = [t for t, *_ in log.ticks]
        np.testing.assert_allclose(times, [0.0, 1.024, 2.048], atol=1e-9)  # resumed, no extra tick
        assert [tgt for _, _, tgt, *_ in log.ticks] == [old, old, new]
    # u_p at 2.048 points at the new checkpoint from the pose of that tick
    assert log.ticks[2][1] != log.ticks[1][1]


def test_u_p_is_computed_toward_the_new_checkpoint(cfg):
    """At the 2.048 tick, u_p equals bearing_distance(pose at that tick, new point)."""
    robot, world = cfg.load_robot(), cfg.load_train_world()
    new = (-0.3, -0.4)
    with Simulation(world, robot, np.random.default_rng(2)) as sim:
        mission = CheckpointMission([(0.4, 0.3)], 0.005)
        arch = _arch(cfg, sim, mission)
        arch.run(time_limit_s=1.5, stop_when_done=False)
        mission.set_checkpoints([new], sim.t)
        arch.run(time_limit_s=2.048 - sim.t, stop_when_done=False)  # ends at the tick step
        assert abs(sim.t - 2.048) < 1e-9 and arch.tick_log[-1] == pytest.approx(2.048, abs=1e-9)
        # the tick ran at this step before any physics step: the pose is the tick's pose
        assert arch.u_p == pytest.approx(bearing_distance(*sim.pose, *new))


def test_replan_watches_the_new_checkpoint_from_the_moment_it_is_handed_out(cfg):
    """After a replan mid-step, the new checkpoint's closest approach is measured to the new
    point, not carried over from the old target (which was half a metre away)."""
    robot, world = cfg.load_robot(), cfg.load_train_world()
    with Simulation(world, robot, np.random.default_rng(2)) as sim:
        mission = CheckpointMission([(0.4, 0.3)], 0.005)
        arch = _arch(cfg, sim, mission)
        arch.run(time_limit_s=1.5, stop_when_done=False)
        here = (sim.x + 0.01, sim.y)
        arch.planner = lambda start, closed: [here]
        arch.replan()
        assert arch.replans == 1 and mission.current.x == here[0]
        arch.run(time_limit_s=2.048 - sim.t, stop_when_done=False)  # through the next tick
        assert mission.history[0].replaced
        assert mission.current.closest_m < 0.02, mission.current.closest_m


def test_checkpoints_changed_directly_are_not_credited_the_old_watch(cfg):
    """Checkpoints set on the mission by another path than replan (no watch reset): the
    next tick credits the new checkpoint with its distance then, not the old target's."""
    robot, world = cfg.load_robot(), cfg.load_train_world()
    with Simulation(world, robot, np.random.default_rng(2)) as sim:
        mission = CheckpointMission([(0.4, 0.3)], 0.005)
        arch = _arch(cfg, sim, mission)
        arch.run(time_limit_s=1.5, stop_when_done=False)
        far = (sim.x - 0.6, sim.y)  # farther than the old target ever was
        mission.set_checkpoints([far], sim.t)
        arch.run(time_limit_s=2.048 - sim.t, stop_when_done=False)  # through the next tick
        assert mission.current.closest_m == pytest.approx(math.dist(sim.pose[:2], far), abs=0.01)


def test_fusion_without_obstacles_is_beta_c_p(cfg):
    """Eq. 10 in the deployed path: no obstacle in IR range -> c_o = 0 -> c = round(0.8 c_p)."""
    robot, world = cfg.load_robot(), cfg.load_train_world()
    a = dataclasses.replace(cfg.architecture, beta=0.8)
    with Simulation(world, robot, np.random.default_rng(3)) as sim:
        log = TRLog(sim)
        # an untrained map with large outputs, so that rounding and clipping are exercised
        ekm = protocols.new_ekm(cfg, "indirect", 0)
        ekm.M *= 20.0
        targets = [(0.3, 0.2), (-0.2, 0.3), (0.0, -0.3)]
        arch = Architecture(sim, ekm, a, CheckpointMission(targets, 0.005), rng=np.random.default_rng(0),
                            logger=log)
        arch.run(time_limit_s=8.0, stop_when_done=False)
    assert len(log.ticks) >= 8
    lim = robot.speed_limit_units
    for _t, _u, _tgt, applied, c_p, c_o in log.ticks:
        assert np.all(c_o == 0.0)
        assert applied == tuple(quantize_command(0.8 * c, lim) for c in c_p)
    assert any(applied != (0, 0) for *_, applied, _cp, _co in log.ticks)
