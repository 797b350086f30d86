"""architecture.map_unknown_when_stuck (beyond the paper, off by default;
benchmarks/studies/benchmark_validation/ question 7): the unknown obstacles the robot has seen
are told to the planner only when the mission would give up a checkpoint because avoidance
holds the robot or it gets no nearer; the planner replans and the checkpoint is replaced."""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import proportional

from hybridnav.architecture import Architecture, CheckpointMission
from hybridnav.experiments import scenarios as S


def _fake_arch(beta=0.8):
    sim = SimpleNamespace(x=0.0, y=0.0, t=0.0, watch=None, watch_min=math.inf,
                          robot=SimpleNamespace(speed_limit_units=20))
    return SimpleNamespace(sim=sim, watch_started=True, tr_ticks=5, c_p=np.array([5.0, 5.0]),
                           config=SimpleNamespace(beta=beta))


@pytest.mark.parametrize("why", ["no_progress", "stalled"])
def test_the_mission_asks_before_it_gives_a_checkpoint_up(why):
    mission = CheckpointMission([(0.1, 0.0), (0.3, 0.0)], 0.005)
    asked = []
    answers = iter([True, False])
    mission.on_stuck = lambda w: asked.append(w) or next(answers)
    arch = _fake_arch()

    def one_tick():
        mission.target(arch)
        if why == "stalled":
            mission.after_command(arch, (0, 0))  # avoidance cancels a command that would move

    for _ in range(30):
        one_tick()
        if asked == [why]:
            break
    assert asked == [why]
    assert mission.current.x == 0.1 and not mission.history[0].ended_by  # kept: a replan is coming
    for _ in range(30):
        one_tick()
        if len(asked) == 2:
            break
    assert asked == [why, why]
    assert mission.history[0].ended_by == why and not mission.history[0].reached  # given up now
    assert mission.current.x == 0.3


def test_a_stop_commanded_by_target_reaching_is_given_up_without_asking():
    mission = CheckpointMission([(0.1, 0.0), (0.3, 0.0)], 0.005)
    mission.on_stuck = lambda w: pytest.fail("asked")
    arch = _fake_arch()
    arch.c_p = np.array([0.0, 0.0])  # beta c_p rounds to zero: target reaching stops the robot
    mission.target(arch)
    mission.after_command(arch, (0, 0))
    assert mission.history[0].ended_by == "stopped"


def test_a_stop_after_a_stalled_tick_is_given_up_without_asking():
    """A tick where avoidance holds the robot, then one where target reaching itself stops
    it: the stop is labelled as before (stalled) but the hook is not asked."""
    mission = CheckpointMission([(0.1, 0.0), (0.3, 0.0)], 0.005, stall_ticks=3)
    mission.on_stuck = lambda w: pytest.fail("asked")
    arch = _fake_arch()
    mission.target(arch)
    mission.after_command(arch, (0, 0))  # held by avoidance: a stall, wait
    assert mission.stalled == 1 and mission.current.x == 0.1
    arch.c_p = np.array([0.0, 0.0])  # now target reaching commands the stop
    mission.target(arch)
    mission.after_command(arch, (0, 0))
    assert mission.history[0].ended_by == "stalled" and mission.current.x == 0.3


def test_off_by_default_and_left_out_of_the_config(cfg):
    arch = cfg.architecture
    assert arch.map_unknown_when_stuck is False
    assert "map_unknown_when_stuck" not in cfg.as_dict()["architecture"]
    on = dataclasses.replace(cfg, architecture=dataclasses.replace(arch, map_unknown_when_stuck=True))
    assert on.as_dict()["architecture"]["map_unknown_when_stuck"] is True
    assert on.fingerprint() != cfg.fingerprint()


def test_a_planner_of_two_arguments_is_a_one_line_error_with_the_key(cfg):
    from hybridnav.sim import Simulation

    world = S.scenario_world(cfg, "static_obstacle")
    on = dataclasses.replace(cfg.architecture, map_unknown_when_stuck=True)
    with Simulation(world, cfg.load_robot(), np.random.default_rng(0)) as sim:
        with pytest.raises(ValueError, match="map_unknown_when_stuck: the planner must take a third argument"):
            Architecture(sim, proportional(cfg), on, CheckpointMission([world.goal], 0.005),
                         rng=np.random.default_rng(1), planner=lambda start, closed: [world.goal])


class _Stuck:
    """A robot whose mission is stuck at once: the hook as the architecture answers it."""

    def __init__(self, cfg, untold):
        from hybridnav.sim import Simulation

        world = S.scenario_world(cfg, "static_obstacle")
        on = dataclasses.replace(cfg.architecture, map_unknown_when_stuck=True)
        self.calls = []

        def planner(start, closed, seen=frozenset()):
            self.calls.append(frozenset(seen))
            return [world.goal]

        self.sim = Simulation(world, cfg.load_robot(), np.random.default_rng(0)).__enter__()
        self.arch = Architecture(self.sim, proportional(cfg), on, CheckpointMission([(0.0, 0.0), world.goal], 0.005),
                                 rng=np.random.default_rng(1), planner=planner)
        self.arch._seen_untold |= set(untold)

    def close(self):
        self.sim.__exit__(None, None, None)


def test_stuck_with_a_seen_box_tells_the_planner_which_replans_after_the_delay(cfg):
    s = _Stuck(cfg, {"static_box"})
    try:
        assert s.arch.mission.on_stuck("stalled") is True
        assert s.arch.seen_obstacles == {"static_box"} and not s.arch._seen_untold
        told = [e for e in s.arch.events if e["kind"] == "planner_told"]
        assert told and told[0]["obstacles"] == ["static_box"] and told[0]["why"] == "stalled"
        assert s.arch._pending_plan == s.sim.steps + s.arch.plan_delay
        assert s.arch.mission.on_stuck("stalled") is False  # nothing new to tell: give it up
        s.arch._pending_plan = None  # the delay has run out (planner_tick's first half)
        s.arch.replan()
        assert s.calls[-1] == frozenset({"static_box"})
        assert s.arch.mission.history[0].replaced  # the old checkpoints are replaced, not given up
    finally:
        s.close()


def test_stuck_with_nothing_seen_gives_the_checkpoint_up(cfg):
    s = _Stuck(cfg, set())
    try:
        assert s.arch.mission.on_stuck("no_progress") is False
        assert s.arch._pending_plan is None and not s.arch.seen_obstacles
    finally:
        s.close()


def test_a_run_never_stuck_is_the_same_run(cfg):
    """The static-obstacle scenario: the robot sees the unknown box but is never stuck, so
    the key keeps it (an event) and nothing else changes."""
    world = S.scenario_world(cfg, "static_obstacle")
    on = dataclasses.replace(cfg, architecture=dataclasses.replace(cfg.architecture, map_unknown_when_stuck=True))
    off_run = S.simulate(cfg, world, proportional(cfg), seed=0)
    on_run = S.simulate(on, world, proportional(on), seed=0)
    kinds = [e["kind"] for e in on_run.events]
    assert "obstacle_seen" in kinds and "planner_told" not in kinds
    assert [e for e in on_run.events if e["kind"] != "obstacle_seen"] == off_run.events
    assert on_run.trajectory.equals(off_run.trajectory)
    for k in ("success", "checkpoints", "final_error_m", "contacts", "replans"):
        assert on_run.summary[k] == off_run.summary[k]
