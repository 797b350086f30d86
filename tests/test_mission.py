"""CheckpointMission (§3.2): when a stop short of a checkpoint gives it up, and when it is
a stall that may pass (issue 21)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from hybridnav.architecture import ArchitectureConfig, CheckpointMission


def _arch(c_p, ticks=5):
    robot = SimpleNamespace(speed_limit_units=20)
    sim = SimpleNamespace(robot=robot, t=1.0, x=0.0, y=0.0, watch=None, watch_min=np.inf)
    return SimpleNamespace(sim=sim, config=ArchitectureConfig(beta=0.8), c_p=np.array(c_p, float),
                           tr_ticks=ticks, watch_started=False)


def test_target_reaching_stop_gives_an_intermediate_checkpoint_up_at_once():
    m = CheckpointMission([(0.1, 0.0), (0.3, 0.0)], 0.005)
    ended = []
    m.on_reached = lambda i, rec: ended.append((i, rec.reached))
    m.after_command(_arch([0.4, 0.4]), (0, 0))  # beta c_p = 0.32 rounds to 0: the module stops
    assert ended == [(0, False)] and m.current.is_goal and not m.done


def test_an_avoidance_stall_waits_before_giving_up():
    m = CheckpointMission([(0.1, 0.0), (0.3, 0.0)], 0.005, stall_ticks=3)
    ended = []
    m.on_reached = lambda i, rec: ended.append(i)
    held = _arch([10.0, 10.0])  # beta c_p would move the robot; the fused command is zero
    m.after_command(held, (0, 0))
    m.after_command(held, (0, 0))
    assert ended == [] and m.stalled == 2
    m.after_command(held, (3, 3))  # the obstacle moved away: the count starts again
    assert m.stalled == 0
    for _ in range(3):
        m.after_command(held, (0, 0))
    assert ended == [0]


def test_a_stall_at_the_goal_ends_the_mission_only_when_it_lasts():
    m = CheckpointMission([(0.3, 0.0)], 0.005, stall_ticks=3)
    held = _arch([10.0, -10.0])
    m.after_command(held, (0, 0))
    assert not m.done
    m.after_command(held, (0, 0))
    m.after_command(held, (0, 0))
    assert m.done and m.stopped_at_goal
    m = CheckpointMission([(0.3, 0.0)], 0.005)
    m.after_command(_arch([0.0, 0.0]), (0, 0))  # the module stopped: the goal ends at once
    assert m.done
