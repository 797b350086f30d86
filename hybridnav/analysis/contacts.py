"""Contacts counted as nuPlan counts collisions: a class for each, and whether it is at fault.

nuPlan's closed-loop metric ``no_ego_at_fault_collisions`` (nuplan-devkit,
``nuplan/planning/metrics/evaluation_metrics/common/no_ego_at_fault_collisions.py`` and its
``CollisionType``) puts every collision of the ego vehicle in one of five classes, tried in
this order: the ego stopped (``stopped_ego``), the other agent stopped (``stopped_track``),
an active agent behind the ego (``active_rear``), the ego's front into an active agent
(``active_front``), and the rest (``active_lateral``). Only collisions "that should have been
prevented if the planner performed properly" count against the ego: there, every
``stopped_track`` and ``active_front`` one, and an ``active_lateral`` one while the ego
straddles lanes.

Here (issue 28's answer to the scenario question) the robot is the ego and:

- a contact with a **static body** (a wall, a box, a door, open or closed) is
  ``stopped_track`` and **at fault**: only the robot moves, so only the robot closed the gap;
- a contact with a **moving obstacle** while the robot was **stationary** (its displacement
  over the :data:`WINDOW_S` before the contact below one speed unit, 8 mm/s, per second) is
  ``stopped_ego`` and **not at fault** (a Khepera is a cylinder: turning on the spot cannot
  close a gap);
- any other contact with a moving obstacle is ``active_rear``, ``active_front`` or
  ``active_lateral`` by where the obstacle's centre was, seen from the robot's heading, at
  the contact: within 60 degrees of the heading front, beyond 120 degrees rear, lateral
  between (the bins of the contact-zone study). It is **not at fault when the obstacle
  closed the gap faster than the robot did** (:func:`closer`: their speeds toward each other
  over the window), and **at fault otherwise**. This rule takes the place of nuPlan's lane
  rule for lateral contacts, which has no counterpart in rooms.
- A contact whose closer cannot be told (an unnamed body, no samples around it) is at fault:
  the benefit of the doubt goes to the obstacle.

Positions come from a run's trajectory table (``t_s``, ``x``, ``y``, ``theta`` and
``<mover>_x``/``<mover>_y`` at every avoidance tick, 0.128 s), interpolated linearly at the
contact and at the window's start (:func:`position_at`, the one interpolation of a
trajectory in time that the scenario code, its plot and this module share).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

#: [s] the window before a contact over which the speeds are measured (one avoidance tick)
WINDOW_S = 0.128
#: the classes, in nuPlan's order
CLASSES = ("stopped_ego", "stopped_track", "active_rear", "active_front", "active_lateral")
#: [deg] bearings from the robot's heading that bound front (below) and rear (above)
FRONT_DEG, REAR_DEG = 60.0, 120.0


def position_at(traj, t: float, cols: tuple[str, str] = ("x", "y")) -> tuple[float | None, float | None]:
    """``cols`` of the trajectory table at time ``t`` [s], interpolated linearly in its
    ``t_s`` (held at the first or last sample outside them); (None, None) without samples
    or without those columns."""
    if traj is None or not len(traj) or not set(cols) <= set(traj.columns):
        return None, None
    ts = traj["t_s"].to_numpy(float)
    return (float(np.interp(t, ts, traj[cols[0]].to_numpy(float))),
            float(np.interp(t, ts, traj[cols[1]].to_numpy(float))))


def _window(traj, t_s: float) -> bool:
    """Whether the trajectory's samples span [t_s - WINDOW_S, t_s]."""
    if traj is None or len(traj) < 2:
        return False
    ts = traj["t_s"].to_numpy(float)
    return ts[0] <= t_s - WINDOW_S and t_s <= ts[-1]


def speeds(traj, t_s: float, body: str) -> tuple[float, float] | None:
    """(the robot's speed toward ``body``, the moving obstacle ``body``'s speed toward the
    robot) [m/s] over the :data:`WINDOW_S` before ``t_s``, along the line between them at the
    window's start; None without the samples."""
    cols = (f"{body}_x", f"{body}_y")
    if not _window(traj, t_s) or not set(cols) <= set(traj.columns):
        return None
    t0 = t_s - WINDOW_S
    (x0, y0), (x1, y1) = position_at(traj, t0), position_at(traj, t_s)
    (mx0, my0), (mx1, my1) = position_at(traj, t0, cols), position_at(traj, t_s, cols)
    gx, gy = mx0 - x0, my0 - y0  # robot -> obstacle at the window's start
    g = math.hypot(gx, gy)
    if g == 0.0:
        return None
    robot = ((x1 - x0) * gx + (y1 - y0) * gy) / (g * WINDOW_S)
    obstacle = -((mx1 - mx0) * gx + (my1 - my0) * gy) / (g * WINDOW_S)
    return robot, obstacle


def closer(traj, t_s: float, body: str | None, movers: Iterable[str]) -> str:
    """Who closed the gap at a contact at ``t_s`` with ``body``: ``"robot"`` if the robot's
    speed toward the body over the :data:`WINDOW_S` before it was at least the moving
    obstacle's speed toward the robot, ``"obstacle"`` if the obstacle closed faster (it drove
    into a robot that stood, moved away or crept). A wall, box or door is always the
    robot's (only the robot moves); ``"?"`` for an unnamed body or without the samples."""
    if body is None:
        return "?"
    if body not in set(movers):
        return "robot"
    return _who(speeds(traj, t_s, body))


def _who(v: tuple[float, float] | None) -> str:
    """The closer of :func:`speeds`' result: the robot on a tie, "?" without speeds."""
    return "?" if v is None else ("robot" if v[0] >= v[1] else "obstacle")


def heading_at(traj, t_s: float) -> float | None:
    """The robot's heading [rad] at ``t_s``, interpolated in the unwrapped ``theta`` column
    (a plain interpolation across ±π would turn the robot round); None without it."""
    if traj is None or not len(traj) or "theta" not in traj.columns:
        return None
    return float(np.interp(t_s, traj["t_s"].to_numpy(float), np.unwrap(traj["theta"].to_numpy(float))))


def classify(traj, t_s: float, body: str | None, movers: Iterable[str],
             stationary_m_s: float) -> dict[str, Any]:
    """One contact's ``{"class", "at_fault", "closer", "robot_speed_m_s",
    "obstacle_speed_m_s"}`` (see the module docstring). ``stationary_m_s``: the robot's speed
    below which it stood (one speed unit, the robot file's ``speed_unit_m_s``). Speeds are
    None where they do not apply or cannot be measured."""
    movers = set(movers)
    out: dict[str, Any] = {"class": "stopped_track", "at_fault": True, "closer": "robot",
                           "robot_speed_m_s": None, "obstacle_speed_m_s": None}
    if body is None or body not in movers:
        if body is None:
            out["closer"] = "?"
        return out
    robot_speed = None
    if _window(traj, t_s):
        (x0, y0), (x1, y1) = position_at(traj, t_s - WINDOW_S), position_at(traj, t_s)
        robot_speed = math.hypot(x1 - x0, y1 - y0) / WINDOW_S
    v = speeds(traj, t_s, body)
    who = _who(v)
    out.update(closer=who, robot_speed_m_s=robot_speed,
               obstacle_speed_m_s=None if v is None else v[1])
    if robot_speed is not None and robot_speed < stationary_m_s:
        out.update({"class": "stopped_ego", "at_fault": False})
        return out
    out["class"] = "active_lateral"
    (x, y), (mx, my) = position_at(traj, t_s), position_at(traj, t_s, (f"{body}_x", f"{body}_y"))
    theta = heading_at(traj, t_s)
    if None not in (x, mx, theta):
        b = abs((math.degrees(math.atan2(my - y, mx - x) - theta) + 180.0) % 360.0 - 180.0)
        out["class"] = ("active_front" if b < FRONT_DEG else "active_rear" if b > REAR_DEG
                        else "active_lateral")
    out["at_fault"] = who != "obstacle"
    return out


def classify_events(contact_events: list[dict], traj, movers: Iterable[str],
                    stationary_m_s: float) -> list[dict]:
    """``contact_events`` (``{"t_s", "body"}`` each) with each one's class and fault
    (:func:`classify`) added, in the same order."""
    movers = set(movers)
    return [{**c, **classify(traj, float(c["t_s"]), c.get("body"), movers, stationary_m_s)}
            for c in contact_events]


def count_by_class(classified: list[dict]) -> dict[str, int]:
    """How many contacts of each class (only the classes that occur, in nuPlan's order)."""
    n = {k: 0 for k in CLASSES}
    for c in classified:
        n[c.get("class", "stopped_track")] = n.get(c.get("class", "stopped_track"), 0) + 1
    return {k: v for k, v in n.items() if v}


def describe(c: dict) -> str:
    """One line for a classified contact, as the MCAP log and the plot say it."""
    fault = "at fault" if c.get("at_fault", True) else "not at fault"
    sp = ""
    if c.get("robot_speed_m_s") is not None and c.get("obstacle_speed_m_s") is not None:
        sp = (f" (robot {c['robot_speed_m_s'] * 1000:.0f} mm/s, obstacle closing "
              f"{c['obstacle_speed_m_s'] * 1000:.0f} mm/s)")
    return f"contact with {c.get('body')} at t = {float(c['t_s']):.2f} s: {c.get('class')}, {fault}{sp}"
