"""Contacts counted as nuPlan counts them (hybridnav.analysis.contacts, issue 28)."""

import numpy as np
import pandas as pd
import pytest

from hybridnav.analysis import contacts
from hybridnav.experiments.scenarios import classified_contacts, failure_analysis

UNIT = 0.008  # [m/s] one Khepera speed unit


def track(robot_v=(0.0, 0.0), mover_v=(0.0, 0.0), mover_at=(0.05, 0.0), theta=0.0, t_end=1.0):
    """A trajectory table sampled every 0.128 s: the robot from (0, 0) at robot_v [m/s]
    with heading theta, the mover 'circler' from mover_at at mover_v, both straight."""
    t = np.arange(0.0, t_end + 1e-9, contacts.WINDOW_S)
    return pd.DataFrame({
        "t_s": t, "x": robot_v[0] * t, "y": robot_v[1] * t, "theta": np.full_like(t, theta),
        "circler_x": mover_at[0] + mover_v[0] * t, "circler_y": mover_at[1] + mover_v[1] * t,
    })


def test_a_static_body_is_stopped_track_and_at_fault_even_for_a_standing_robot():
    traj = track()
    for body in ("walls", "static_box", "door_1"):
        c = contacts.classify(traj, 0.5, body, {"circler"}, UNIT)
        assert (c["class"], c["at_fault"], c["closer"]) == ("stopped_track", True, "robot")


def test_a_mover_driving_into_a_standing_robot_is_stopped_ego_and_not_at_fault():
    traj = track(mover_v=(-0.03, 0.0))
    c = contacts.classify(traj, 0.5, "circler", {"circler"}, UNIT)
    assert c["class"] == "stopped_ego" and c["at_fault"] is False
    assert c["robot_speed_m_s"] == pytest.approx(0.0)
    assert c["obstacle_speed_m_s"] == pytest.approx(0.03)


def test_creeping_just_above_one_speed_unit_is_not_stationary():
    # the robot moves 9 mm/s away from the mover, the mover closes at 30 mm/s from behind
    traj = track(robot_v=(0.009, 0.0), mover_v=(0.03, 0.0), mover_at=(-0.05, 0.0))
    c = contacts.classify(traj, 0.5, "circler", {"circler"}, UNIT)
    assert c["class"] == "active_rear" and c["at_fault"] is False and c["closer"] == "obstacle"
    slow = contacts.classify(track(robot_v=(0.007, 0.0), mover_v=(0.03, 0.0), mover_at=(-0.05, 0.0)),
                             0.5, "circler", {"circler"}, UNIT)
    assert slow["class"] == "stopped_ego"


def test_the_robot_driving_into_a_mover_ahead_is_active_front_and_at_fault():
    traj = track(robot_v=(0.05, 0.0), mover_v=(0.0, 0.01), mover_at=(0.08, 0.0))
    c = contacts.classify(traj, 0.5, "circler", {"circler"}, UNIT)
    assert c["class"] == "active_front" and c["at_fault"] is True and c["closer"] == "robot"


def test_a_lateral_contact_is_at_fault_only_when_the_robot_closed_faster():
    # mover to the left (bearing 90 deg); the robot drifts toward it at 20 mm/s
    robot = contacts.classify(track(robot_v=(0.0, 0.02), mover_v=(0.01, 0.0), mover_at=(0.0, 0.06)),
                              0.5, "circler", {"circler"}, UNIT)
    assert robot["class"] == "active_lateral" and robot["at_fault"] is True
    # the mover closes from the left at 30 mm/s while the robot drives on at 20 mm/s
    mover = contacts.classify(track(robot_v=(0.02, 0.0), mover_v=(0.02, -0.03), mover_at=(0.0, 0.06)),
                              0.5, "circler", {"circler"}, UNIT)
    assert mover["class"] == "active_lateral" and mover["at_fault"] is False


def test_without_the_samples_a_contact_with_a_mover_is_at_fault():
    traj = track(mover_v=(-0.03, 0.0))
    c = contacts.classify(traj, 0.05, "circler", {"circler"}, UNIT)  # before the window's start
    assert c["closer"] == "?" and c["at_fault"] is True
    assert contacts.classify(traj, 0.5, None, {"circler"}, UNIT)["at_fault"] is True
    assert contacts.closer(None, 0.5, "circler", {"circler"}) == "?"


def test_closer_agrees_with_classify():
    traj = track(robot_v=(0.02, 0.0), mover_v=(-0.03, 0.0), mover_at=(0.1, 0.0))
    assert contacts.closer(traj, 0.5, "circler", {"circler"}) == "obstacle"
    assert contacts.classify(traj, 0.5, "circler", {"circler"}, UNIT)["closer"] == "obstacle"


def test_position_at_interpolates_and_holds_at_the_ends():
    traj = track(robot_v=(0.1, 0.0))
    assert contacts.position_at(traj, 0.064) == pytest.approx((0.0064, 0.0))
    assert contacts.position_at(traj, 99.0)[0] == pytest.approx(traj["x"].iloc[-1])
    assert contacts.position_at(traj.iloc[:0], 0.5) == (None, None)
    assert contacts.position_at(traj, 0.5, ("nope_x", "nope_y")) == (None, None)


def test_count_by_class_keeps_nupans_order_and_drops_zeros():
    cs = [{"class": "active_front"}, {"class": "stopped_ego"}, {"class": "active_front"}]
    assert list(contacts.count_by_class(cs).items()) == [("stopped_ego", 1), ("active_front", 2)]


def _summary(events, movers=("circler",)):
    return {"contact_events": events, "checkpoints": [[0.3, 0.0]], "checkpoints_reached": [True],
            "checkpoint_distances_m": [0.001], "stopped_pursuing_goal": True, "stopped_at_goal": True,
            "final_error_m": 0.001, "end_reason": "done", "sim_time_s": 1.0,
            "run_setup": {"world": {"moving_obstacles": [{"name": m} for m in movers]}}}


def test_a_contact_not_at_fault_is_no_failure_cause_and_an_old_summary_is_classified():
    traj = track(mover_v=(-0.03, 0.0))
    old = _summary([{"t_s": 0.5, "body": "circler"}, {"t_s": 0.6, "body": "walls"}])
    cl = classified_contacts(old, traj)
    assert [c["class"] for c in cl] == ["stopped_ego", "stopped_track"]
    fa = failure_analysis({**old, "success": False}, [], traj)
    assert [c["kind"] for c in fa["failure_causes"]] == ["contact"]
    assert fa["failure_causes"][0]["body"] == "walls"
    only_mover = _summary([{"t_s": 0.5, "body": "circler"}])
    assert failure_analysis({**only_mover, "success": True}, [], traj)["failure"] is None


def test_describe_says_class_fault_and_speeds():
    c = contacts.classify(track(mover_v=(-0.03, 0.0)), 0.5, "circler", {"circler"}, UNIT)
    line = contacts.describe({"t_s": 0.5, "body": "circler", **c})
    assert "stopped_ego, not at fault" in line and "obstacle closing 30 mm/s" in line


def test_the_proportional_controllers_circler_contacts_are_not_at_fault(tmp_path):
    """The scenario question (issue 28): in the DAG's first moving-obstacle variants the
    circler drives into the proportional controller; those runs succeed, every contact
    is kept with its class in summary.json and in the MCAP log."""
    from hybridnav.experiments.baselines import make_baseline
    from hybridnav.experiments.config import load_experiment
    from hybridnav.experiments.scenarios import run_variants
    from hybridnav.recording.reader import read_topic

    cfg = load_experiment("configs/paper.yaml")
    module, avoidance = make_baseline(cfg, "proportional")
    res = run_variants(cfg, "moving_obstacle", module, 5, seed=0, out_dir=tmp_path,
                       avoidance=avoidance)
    hit = [v for v in res["variants"] if v["contacts"]]
    assert [v["variant"] for v in hit] == [2, 4]  # the reference's runs with circler contacts
    for v in hit:
        assert v["success"] and v["contacts_at_fault"] == 0 and v["failure"] is None
        assert all(c["body"] == "circler" and c["closer"] == "obstacle" for c in v["contact_events"])
        assert sum(v["contacts_by_class"].values()) == v["contacts"]
        log = read_topic(tmp_path / f"variant_{v['variant']:03d}" / "run.mcap", "/log")
        lines = " ".join(log["message"].astype(str))
        assert "contact with circler" in lines and "not at fault" in lines


def test_the_heading_is_interpolated_across_the_wrap():
    # the robot faces -x (theta ±π, wrapping between samples); the mover closes from +x:
    # behind it, so active_rear (a plain interpolation of ±π would give ~0: active_front)
    traj = track(robot_v=(-0.02, 0.0), mover_v=(-0.05, 0.0), mover_at=(0.06, 0.0))
    traj["theta"] = np.where(np.arange(len(traj)) % 2, -3.13, 3.13)
    c = contacts.classify(traj, 0.448, "circler", {"circler"}, UNIT)  # midway between samples
    assert c["class"] == "active_rear" and c["at_fault"] is False
