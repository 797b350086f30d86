"""The simulator against closed-form kinematics, the motor model, IR, contacts, determinism."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

import hybridnav.sim.robot as sim_robot
from hybridnav.core.robot import load_robot
from hybridnav.core.world import Wall, WorldConfig, load_world
from hybridnav.sim import Simulation

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


@pytest.fixture(scope="module")
def robot():
    return load_robot(CONFIGS / "robots" / "khepera.yaml")


@pytest.fixture(scope="module")
def quiet(robot):
    """The robot with motion and IR noise off."""
    return dataclasses.replace(robot, motion_noise=0.0, ir=dataclasses.replace(robot.ir, noise=0.0))


@pytest.fixture(scope="module")
def free():
    return load_world(CONFIGS / "worlds" / "free.yaml")


def wall_world(x_center: float, thickness: float = 0.01) -> WorldConfig:
    """A world with one long wall along y at x = x_center (its face at x_center - t/2)."""
    w = Wall(name="w", from_=(x_center, -0.5), to=(x_center, 0.5), thickness_m=thickness)
    return WorldConfig(name="wall", bounds=(-1.0, -1.0, 1.0, 1.0), walls=[w])


def sim_of(world, robot, seed=0, pose=(0.0, 0.0, 0.0)) -> Simulation:
    return Simulation(world, robot, np.random.default_rng(seed), pose=pose)


def ramp_loss(v: float, robot, n: int) -> float:
    """Distance [m] lost against v·t over n physics steps from rest to a command v [m/s].

    Position mode (acceleration limit a): the ramp takes K = v / (a dt) steps, speed k·dv
    during step k; the loss is dt Σ_{k=1..K} (v - k dv) = v (t_K - dt) / 2.
    Speed mode (first-order lag τ): the speed during step k is v (1 - q^k), q = exp(-dt/τ),
    the continuous response sampled at the step's end; the loss is dt v Σ_{k=1..n} q^k.
    """
    dt = robot.physics_dt_s
    if robot.motor_response == "accel_limit":
        t_ramp = v / robot.accel_limit_m_s2
        return 0.5 * v * (t_ramp - dt)
    q = math.exp(-dt / robot.motor_time_constant_s)
    return dt * v * q * (1.0 - q**n) / (1.0 - q)


@pytest.fixture(scope="module", params=["speed_mode", "position_mode"])
def motor(request, quiet):
    """The quiet robot in speed mode (khepera.yaml) and in the position-mode study ramp."""
    if request.param == "speed_mode":
        return quiet
    pm = load_robot(CONFIGS / "robots" / "khepera_position_mode.yaml")
    return dataclasses.replace(pm, motion_noise=0.0, ir=dataclasses.replace(pm.ir, noise=0.0))


# ------------------------------------------------------------------ kinematics


def test_straight_run_matches_closed_form(motor, free):
    units, n = 10, 312  # 4.992 s
    v = units * motor.speed_unit_m_s
    with sim_of(free, motor) as s:
        s.command(units, units)
        s.step(n)
        t = n * motor.physics_dt_s
        assert s.t == pytest.approx(t, abs=1e-12)
        # (speed mode: the lag's last 1e-6 m/s is snapped to the command, < 1e-7 m)
        assert s.x == pytest.approx(v * t - ramp_loss(v, motor, n), abs=1e-7)
        assert s.y == pytest.approx(0.0, abs=1e-12)
        assert s.theta == pytest.approx(0.0, abs=1e-12)


def test_in_place_turn_matches_closed_form(motor, free):
    units, n = 10, 100  # 1.6 s
    v = units * motor.speed_unit_m_s
    with sim_of(free, motor) as s:
        s.command(-units, units)
        s.step(n)
        # each wheel covers the straight-run distance; yaw rate 2v/axle
        arc = v * n * motor.physics_dt_s - ramp_loss(v, motor, n)
        assert s.theta == pytest.approx(2.0 * arc / motor.axle_length_m, abs=1e-6)
        assert math.hypot(s.x, s.y) < 1e-12


def test_arc_radius_matches_closed_form(quiet, free):
    with sim_of(free, quiet) as s:
        s.command(10, 20)
        s.step(60)  # past the response (speed mode: snapped after ~23 steps): a steady arc
        assert s.v_wheels == [10 * quiet.speed_unit_m_s, 20 * quiet.speed_unit_m_s]
        x0, y0, th0 = s.pose
        s.step(100)
        vl, vr = 10 * quiet.speed_unit_m_s, 20 * quiet.speed_unit_m_s
        v, w = 0.5 * (vl + vr), (vr - vl) / quiet.axle_length_m
        t = 100 * quiet.physics_dt_s
        rr = v / w
        assert s.theta - th0 == pytest.approx(w * t, abs=1e-12)
        assert s.x == pytest.approx(x0 + rr * (math.sin(th0 + w * t) - math.sin(th0)), abs=1e-12)
        assert s.y == pytest.approx(y0 - rr * (math.cos(th0 + w * t) - math.cos(th0)), abs=1e-12)


# ------------------------------------------------------------------ motor model


def test_speed_mode_follows_a_first_order_lag(quiet, free):
    """khepera.yaml drives in speed mode: after a step command the wheel speed is the
    continuous first-order response v (1 - exp(-t/τ)) at every physics step's end, it
    never overshoots, and it arrives exactly (a stop command stops the robot)."""
    assert quiet.motor_response == "first_order" and quiet.motor_time_constant_s == 0.03
    v_max, dt, tau = quiet.v_max_m_s, quiet.physics_dt_s, quiet.motor_time_constant_s
    with sim_of(free, quiet) as s:
        s.command(20, 20)
        for k in range(1, 8):
            s.step(1)
            assert s.v_wheels[0] == pytest.approx(v_max * (1 - math.exp(-k * dt / tau)), rel=1e-12)
        assert s.v_wheels[0] > 0.95 * v_max  # 95 % within 0.112 s
        s.step(30)
        assert s.v_wheels == [v_max, v_max] and not s.stopped
        s.command(-20, 20)  # reversing one wheel takes the same few tens of ms
        s.step(2)
        assert -v_max < s.v_wheels[0] < 0.0 < s.v_wheels[1] == v_max
        s.command(0, 0)
        s.step(40)
        assert s.stopped and s.v_wheels == [0.0, 0.0]
        x, y = s.x, s.y
        s.step(10)
        assert (s.x, s.y) == (x, y)


def test_ideal_motor_reaches_any_command_in_one_step(free):
    ideal = load_robot(CONFIGS / "robots" / "khepera_ideal_motor.yaml")
    with sim_of(free, ideal) as s:
        s.command(20, -20)
        s.step(1)
        assert s.v_wheels == [ideal.v_max_m_s, -ideal.v_max_m_s]


def test_position_mode_ramp_takes_configured_time(free):
    pm = load_robot(CONFIGS / "robots" / "khepera_position_mode.yaml")
    quiet = dataclasses.replace(pm, motion_noise=0.0)
    v_max = quiet.v_max_m_s
    k = round(v_max / quiet.accel_limit_m_s2 / quiet.physics_dt_s)
    assert k == 50  # 0.16 m/s / 0.2 m/s² = 0.8 s = 50 steps of 16 ms
    with sim_of(free, quiet) as s:
        s.command(20, 20)
        s.step(k - 1)
        assert s.v_wheels[0] < v_max and s.v_wheels[1] < v_max
        assert s.v_wheels[0] == pytest.approx(v_max * (k - 1) / k, rel=1e-12)
        s.step(1)
        assert s.v_wheels == [v_max, v_max]
        s.step(10)
        assert s.v_wheels == [v_max, v_max]  # never overshoots
        # and down again, to full reverse, in twice the time
        s.command(-20, -20)
        s.step(2 * k - 1)
        assert s.v_wheels[0] > -v_max
        s.step(1)
        assert s.v_wheels == [-v_max, -v_max]


def test_commands_round_to_whole_units_and_clip(quiet, free):
    with sim_of(free, quiet) as s:
        assert s.command(3.4, -2.6) == (3, -3)
        assert s._target == (3 * quiet.speed_unit_m_s, -3 * quiet.speed_unit_m_s)
        assert s.command(0.49, -0.49) == (0, 0)
        assert s.command(0.5, -0.5) == (1, -1)
        assert s.command(25.0, -300.0) == (20, -20)
        assert s.command(float("nan"), 7) == (0, 7)


def test_zero_command_stops_the_robot(quiet, free):
    with sim_of(free, quiet) as s:
        s.command(20, 15)
        s.step(100)
        assert not s.stopped
        s.command(0.3, -0.4)  # rounds to zero
        s.step(52)  # 0.8 s brakes from top speed (+2 steps for float round-off in the ramp)
        assert s.stopped
        assert s.v_wheels == [0.0, 0.0] and s.wheel_speeds == (0.0, 0.0)
        pose = s.pose
        s.step(200)
        assert s.pose == pose


def test_motion_noise_scales_wheel_speeds_within_bounds(robot, free):
    n = robot.motion_noise
    with sim_of(free, robot, seed=3) as s:
        for _ in range(50):
            s.command(10, 10)
            s.step(64)
            for a in s.wheel_speeds:
                assert 10 * robot.speed_unit_m_s * (1 - n) <= a <= 10 * robot.speed_unit_m_s * (1 + n)


# ------------------------------------------------------------------ IR


@pytest.mark.parametrize("gap", [0.002, 0.005, 0.01, 0.02, 0.035])
def test_ir_follows_response_curve(quiet, gap):
    # one ray per sensor: the central ray's distance is then the reading's distance
    r = dataclasses.replace(quiet, ir=dataclasses.replace(quiet.ir, rays_per_sensor=1, aperture_deg=0.0))
    ir = r.ir
    # the front sensors 2 and 3 sit at ±13° on the rim and look at ±10°
    px = r.body_radius_m * math.cos(math.radians(ir.positions_deg[2]))
    t = 0.01
    face = px + gap * math.cos(math.radians(ir.directions_deg[2]))
    world = wall_world(face + 0.5 * t, t)
    with sim_of(world, r) as s:
        readings = s.read_ir()
        for i in (2, 3):
            dist = (face - px) / math.cos(math.radians(ir.directions_deg[i]))
            assert dist == pytest.approx(gap, abs=1e-12)
            assert readings[i] == pytest.approx(s.ir_response(dist), abs=0.05)
        # the side and rear sensors see nothing: background only
        for i in (0, 5, 6, 7):
            assert 0 <= readings[i] <= ir.background_max
            assert readings[i] == int(readings[i])


@pytest.mark.parametrize("gap", [0.005, 0.02])
def test_ir_cone_reads_its_nearest_ray(quiet, gap):
    """A sensor's reading comes from the nearest hit within its cone of rays."""
    ir = quiet.ir
    assert ir.rays_per_sensor > 1 and ir.aperture_deg > 0
    px = quiet.body_radius_m * math.cos(math.radians(ir.positions_deg[2]))
    face = px + gap
    with sim_of(wall_world(face + 0.005, 0.01), quiet) as s:
        readings = s.read_ir()
        half = 0.5 * ir.aperture_deg
        offs = np.linspace(-half, half, ir.rays_per_sensor)
        for i in (2, 3):
            angles = np.radians(ir.directions_deg[i] + offs)
            angles = angles[np.abs(angles) < math.pi / 2]
            dist = ((face - px) / np.cos(angles)).min()
            assert readings[i] == pytest.approx(s.ir_response(dist), abs=0.05)
            assert readings[i] >= s.ir_response(gap / math.cos(math.radians(10.0))) - 0.05


def test_ir_response_curve_shape(quiet):
    with sim_of(wall_world(0.5), quiet) as s:
        ir = quiet.ir
        assert s.ir_response(0.0) == ir.max_reading
        assert s.ir_response(ir.range_m) == 0.0
        ds = np.linspace(0.0, ir.range_m, 20)
        vals = [s.ir_response(d) for d in ds]
        assert all(a > b for a, b in zip(vals, vals[1:], strict=False))
        # IRConfig.distance_m is its inverse (the DWA's obstacle points, the logged ranges)
        assert [ir.distance_m(v) for v in vals] == pytest.approx(list(ds), abs=1e-12)
        assert ir.distance_m(2 * ir.max_reading) == 0.0 and ir.distance_m(-1.0) == ir.range_m


def test_ir_nothing_in_range_reads_background(robot, free):
    far = wall_world(0.2)  # face 0.195 - 0.0275 from the rim: beyond the 5 cm range
    for world in (free, far):
        with sim_of(world, robot, seed=1) as s:
            for _ in range(20):
                s.command(0, 0)
                s.step(8)
                assert all(0 <= v <= robot.ir.background_max for v in s.read_ir())


def test_ir_noise_is_bounded(robot):
    robot = dataclasses.replace(robot, ir=dataclasses.replace(robot.ir, rays_per_sensor=1, aperture_deg=0.0))
    ir = robot.ir
    gap = 0.01
    px = robot.body_radius_m * math.cos(math.radians(ir.positions_deg[2]))
    face = px + gap * math.cos(math.radians(ir.directions_deg[2]))
    with sim_of(wall_world(face + 0.005), robot, seed=5) as s:
        ref = s.ir_response(gap)
        vals = [s.read_ir()[2] for _ in range(200)]
        assert min(vals) >= ref * (1 - ir.noise) - 0.05
        assert max(vals) <= ref * (1 + ir.noise) + 0.05
        assert max(vals) - min(vals) > 0.5 * ref * ir.noise  # the noise is there


# ------------------------------------------------------------------ contacts


@pytest.mark.parametrize("dynamics", ["planar", "wheels"])
def test_robot_stops_at_wall_and_counts_one_contact(quiet, dynamics):
    r = dataclasses.replace(quiet, dynamics=dynamics)
    t = 0.01
    face = 0.2
    with sim_of(wall_world(face + 0.5 * t, t), r) as s:
        s.command(20, 20)
        s.step(300)  # 4.8 s at up to 0.16 m/s: would travel 0.7 m through the wall
        assert s.x == pytest.approx(face - r.body_radius_m, abs=1e-3)
        assert abs(s.y) < 1e-3
        assert s.contacts == 1
        assert s.contact_events[0][1] == "walls"
        s.command(-20, -20)  # back off and hit it again: a second contact
        s.step(100)
        assert s.x < face - r.body_radius_m - 0.05
        s.command(20, 20)
        s.step(200)
        assert s.contacts == 2


def test_contacts_name_the_box_or_cylinder_they_are_with(quiet):
    from hybridnav.core.world import Box, Cylinder

    world = WorldConfig(name="objects", bounds=(-1.0, -1.0, 1.0, 1.0), walls=[],
                        boxes=[Box(name="crate", center=(0.2, 0.0), size=(0.04, 0.04))],
                        cylinders=[Cylinder(name="post", center=(-0.2, 0.0), radius_m=0.02)])
    with sim_of(world, quiet) as s:
        s.command(20, 20)
        s.step(200)
        assert s.x == pytest.approx(0.18 - quiet.body_radius_m, abs=1e-3)
        s.command(-20, -20)
        s.step(400)
        assert s.x == pytest.approx(-0.18 + quiet.body_radius_m, abs=1e-3)
        assert [body for _, body in s.contact_events] == ["crate", "post"]


def test_no_tunnelling_through_thin_wall_at_top_speed(quiet):
    t = 0.002  # thinner than one step at top speed (2.56 mm)
    face = 0.1
    with sim_of(wall_world(face + 0.5 * t, t), quiet) as s:
        s.command(20, 20)
        s.step(200)
        assert s.x < face - quiet.body_radius_m + 1e-3
        assert s.contacts == 1


# ------------------------------------------------------------------ the free-space shortcut


def drive(s: Simulation, seq) -> list[tuple[float, float, float]]:
    out = []
    for left, right, n in seq:
        s.command(left, right)
        for _ in range(n // 8):
            s.step(8)
            out.append(s.pose)
    return out


SEQUENCE = [(20, 20, 64), (5, 15, 128), (-10, 10, 64), (20, 18, 192), (-7, -20, 64), (0, 0, 64)]


def test_free_space_shortcut_is_exact(quiet, free, monkeypatch):
    far = wall_world(50.0)
    with sim_of(free, quiet) as s:
        fast = drive(s, SEQUENCE)
        assert s.physics_steps == 0
    # a horizon below the contact margin: no step is ever trusted to the shortcut
    monkeypatch.setattr(sim_robot, "CLEARANCE_HORIZON_M", 1e-3)
    with sim_of(far, quiet) as s:
        slow = drive(s, SEQUENCE)
        assert s.physics_steps == s.steps
        assert s.contacts == 0
    assert len(fast) == len(slow)
    for a, b in zip(fast, slow, strict=True):
        assert math.hypot(a[0] - b[0], a[1] - b[1]) < 1e-9
        assert abs(a[2] - b[2]) < 1e-9


def test_shortcut_near_and_far_from_a_wall_agree(robot, monkeypatch):
    """Noise on, driving into a wall and along it: the shortcut in free space and PyBullet
    near the wall give the same trajectory and contacts as PyBullet at every step."""
    seq = [(10, 10, 256), (12, 8, 128), (-10, -5, 64), (0, 0, 64)]
    world = wall_world(0.25)
    with sim_of(world, robot, seed=9) as s:
        mixed = drive(s, seq)
        assert 0 < s.physics_steps < s.steps
        contacts = s.contacts
        assert contacts >= 1
    monkeypatch.setattr(sim_robot, "CLEARANCE_HORIZON_M", 1e-3)
    with sim_of(world, robot, seed=9) as s:
        forced = drive(s, seq)
        assert s.physics_steps == s.steps
        assert s.contacts == contacts
    for a, b in zip(mixed, forced, strict=True):
        assert math.hypot(a[0] - b[0], a[1] - b[1]) < 1e-9


# ------------------------------------------------------------------ determinism


def rollout(world, robot, seed: int):
    cmds = np.random.default_rng(123).integers(-20, 21, size=(12, 2))
    poses, irs = [], []
    with sim_of(world, robot, seed=seed, pose=(-0.36, -0.12, 0.0)) as s:
        for left, right in cmds:
            s.command(int(left), int(right))
            for _ in range(8):
                s.step(8)
                irs.append(tuple(s.read_ir()))
            poses.append(s.pose)
        return poses, irs, s.contacts


def test_same_seed_same_trajectory_other_seed_differs(robot):
    world = load_world(CONFIGS / "worlds" / "three_rooms.yaml")
    a = rollout(world, robot, 0)
    b = rollout(world, robot, 0)
    c = rollout(world, robot, 1)
    assert a == b
    assert a[0] != c[0]
    assert a[1] != c[1]


# ------------------------------------------------------------------ wheels dynamics


def test_planar_and_wheels_agree_over_ten_seconds(quiet, free):
    seq = [(20, 20, 192), (5, 15, 128), (-10, 10, 64), (15, 15, 128), (20, 12, 64), (0, 0, 49)]
    assert sum(n for *_, n in seq) * quiet.physics_dt_s == pytest.approx(10.0, abs=0.02)
    ends, lengths = {}, {}
    for dyn in ("planar", "wheels"):
        r = dataclasses.replace(quiet, dynamics=dyn)
        with sim_of(free, r) as s:
            path = [s.pose]
            for left, right, n in seq:
                s.command(left, right)
                for _ in range(n):
                    s.step(1)
                    path.append(s.pose)
            ends[dyn] = s.pose
            lengths[dyn] = sum(math.dist(p[:2], q[:2]) for p, q in zip(path, path[1:], strict=False))
            assert s.contacts == 0  # the floor is not an obstacle
            if dyn == "wheels":
                assert s.physics_steps == s.steps
    travelled = lengths["planar"]
    assert travelled > 0.8
    gap = math.dist(ends["planar"][:2], ends["wheels"][:2])
    assert gap <= 0.1 * travelled
    assert lengths["wheels"] == pytest.approx(travelled, rel=0.1)


def test_wheels_straight_run_and_ir(quiet):
    r = dataclasses.replace(quiet, dynamics="wheels")
    gap = 0.01
    px = r.body_radius_m * math.cos(math.radians(r.ir.positions_deg[2]))
    face = px + gap * math.cos(math.radians(r.ir.directions_deg[2]))
    with sim_of(wall_world(face + 0.005), r) as s:
        s.step(10)  # settle on the floor
        assert abs(s.x) < 1e-3 and abs(s.theta) < 1e-2
        assert s.read_ir()[2] == pytest.approx(s.ir_response(gap), rel=0.1)
        assert s.contacts == 0


def test_a_mover_is_placed_at_the_current_step_inside_one_long_call(robot):
    """Inside one step(n) call the clearance between free stretches is measured with the
    movers where they are at that step, not where they were when the call began: a robot
    standing in a mover's way is touched however the steps are split into calls."""
    from hybridnav.core.world import MovingObstacle

    m = MovingObstacle(name="m", center=(0.0, 0.0), radius_m=0.1, speed_m_s=0.05)
    world = WorldConfig(name="mover", bounds=(-1.0, -1.0, 1.0, 1.0), moving_obstacles=[m])
    pose = (0.1 * math.cos(0.7), 0.1 * math.sin(0.7), 0.0)
    events = []
    for per in (188, 8, 1):
        sim = sim_of(world, robot, pose=pose)
        sim.command(0, 0)
        for _ in range(188 // per):
            sim.step(per)
        sim.step(188 % per)
        events.append(sim.contact_events)
    assert events[0] == events[1] == events[2] and len(events[0]) == 1
