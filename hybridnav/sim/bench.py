"""Benchmark the simulator: real-time factor of the robot loop against a bare PyBullet loop.

(a) The robot loop: a Simulation in the world, a random integer command every 64 physics
    steps (the target-reaching period, 1.024 s) and an IR read every 8 (the avoidance
    period, 0.128 s), stepped in chunks of 8.
(b) The bare loop: the same world built in PyBullet, one Khepera-sized body, and at every
    physics step only what a velocity-driven base needs: read the pose, set the base
    velocity, step.

Prints simulated seconds per wall second of each and their ratio (a / b).

    hybridnav bench sim [--world FILE] [--robot FILE] [--seconds S] [--json]
"""

from __future__ import annotations

import math
import time

import numpy as np

COMMAND_EVERY = 64  # physics steps per target-reaching step (1.024 s at 16 ms)
IR_EVERY = 8  # physics steps per avoidance step (0.128 s at 16 ms)


def robot_loop(world, robot, steps: int, seed: int = 0) -> dict:
    """(a): wall time of the robot loop over ``steps`` physics steps."""
    from hybridnav.sim import Simulation

    lim = robot.speed_limit_units
    rng = np.random.default_rng(seed)
    n_cmd = -(-steps // COMMAND_EVERY)
    cmds = rng.integers(-lim, lim + 1, size=(n_cmd, 2)).tolist()
    with Simulation(world, robot, np.random.default_rng(seed)) as warm:  # outside the timing:
        warm.command(1, 1)  # the compiled kernels' one-off load (hybridnav/sim/_kernels.py)
        warm.step(IR_EVERY)
    with Simulation(world, robot, np.random.default_rng(seed + 1)) as sim:
        t0 = time.perf_counter()
        done, reads = 0, 0
        while done < steps:
            if done % COMMAND_EVERY == 0:
                left, right = cmds[done // COMMAND_EVERY]
                sim.command(left, right)
            k = min(IR_EVERY, steps - done)
            sim.step(k)
            done += k
            sim.read_ir()
            reads += 1
        wall = time.perf_counter() - t0
        return {
            "wall_s": wall, "sim_s": sim.t, "steps": sim.steps, "ir_reads": reads,
            "commands": n_cmd, "physics_steps": sim.physics_steps,
        }


def bare_loop(world, robot, steps: int) -> dict:
    """(b): wall time of pose read + velocity set + step, every physics step."""
    import pybullet as pb

    from hybridnav.sim.world import Arena, yaw_quat

    c = pb.connect(pb.DIRECT)
    try:
        pb.setGravity(0.0, 0.0, 0.0, physicsClientId=c)
        pb.setTimeStep(robot.physics_dt_s, physicsClientId=c)
        Arena(world, c)
        x, y = world.start.xy
        th = math.radians(world.start.heading_deg)
        shape = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=robot.body_radius_m,
                                        height=robot.body_height_m, physicsClientId=c)
        body = pb.createMultiBody(robot.mass_kg, shape,
                                  basePosition=(x, y, 0.5 * robot.body_height_m),
                                  baseOrientation=yaw_quat(th), physicsClientId=c)
        v, w = 0.5 * robot.v_max_m_s, 0.5  # [m/s], [rad/s]: a slow circle
        get_pose, set_vel, step = pb.getBasePositionAndOrientation, pb.resetBaseVelocity, pb.stepSimulation
        t0 = time.perf_counter()
        for _ in range(steps):
            pos, q = get_pose(body, physicsClientId=c)
            yaw = 2.0 * math.atan2(q[2], q[3])
            set_vel(body, (v * math.cos(yaw), v * math.sin(yaw), 0.0), (0.0, 0.0, w),
                    physicsClientId=c)
            step(physicsClientId=c)
        wall = time.perf_counter() - t0
    finally:
        pb.disconnect(physicsClientId=c)
    return {"wall_s": wall, "sim_s": steps * robot.physics_dt_s, "steps": steps}


def measure(world_path, robot_path, seconds: float = 1024.0,
            seed: int = 0) -> dict:
    """Both loops over ``seconds`` of simulated time; the figures as one dict."""
    from hybridnav.core.errors import UserError
    from hybridnav.core.robot import load_robot
    from hybridnav.core.world import load_world

    world, robot = load_world(world_path), load_robot(robot_path)
    if not (math.isfinite(seconds) and seconds > 0):
        raise UserError(f"--seconds: {seconds} (allowed: > 0)")
    steps = max(COMMAND_EVERY, round(seconds / robot.physics_dt_s))
    a = robot_loop(world, robot, steps, seed)
    b = bare_loop(world, robot, steps)
    rtf, bare_rtf = a["sim_s"] / a["wall_s"], b["sim_s"] / b["wall_s"]
    return {
        "rtf": rtf,
        "bare_rtf": bare_rtf,
        "ratio": rtf / bare_rtf,
        "sim_s": a["sim_s"],
        "physics_steps": a["steps"],
        "physics_steps_fraction": a["physics_steps"] / a["steps"],
        "ir_reads": a["ir_reads"],
        "commands": a["commands"],
        "wall_s": a["wall_s"],
        "bare_wall_s": b["wall_s"],
        "world": str(world_path),
        "robot": str(robot_path),
        "dynamics": robot.dynamics,
        "bar": {"rtf_min": 3000.0, "ratio_min": 0.8},
    }


def report(r: dict) -> str:
    ok = r["rtf"] >= r["bar"]["rtf_min"] and r["ratio"] >= r["bar"]["ratio_min"]
    return "\n".join([
        f"world {r['world']}, robot {r['robot']} ({r['dynamics']}), {r['sim_s']:.0f} s simulated",
        f"robot loop: {r['rtf']:,.0f}x real time ({r['wall_s']:.3f} s wall; "
        f"{r['commands']} commands, {r['ir_reads']} IR reads; "
        f"PyBullet stepped {100 * r['physics_steps_fraction']:.1f} % of {r['physics_steps']} steps)",
        f"bare loop:  {r['bare_rtf']:,.0f}x real time ({r['bare_wall_s']:.3f} s wall)",
        f"ratio:      {r['ratio']:.2f} (bar: rtf >= {r['bar']['rtf_min']:,.0f} and ratio >= "
        f"{r['bar']['ratio_min']}: {'met' if ok else 'NOT met'})",
    ])

