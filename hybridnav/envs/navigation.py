"""``hybridnav/Navigation-v0``: the scenarios of §3.2 as an env.

A view of ``scenarios.simulate`` (the project's scenario run: planner, checkpoints, doors,
moving obstacles, avoidance, fusion), run unchanged in a greenlet (hybridnav/envs/_loop.py).
The policy is the target-reaching module: it sees the planner's current checkpoint as
(alpha, d) and the eight IR readings, and gives c_p. docs/gym.md has the details.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hybridnav.analysis import metrics
from hybridnav.core.kinematics import bearing_distance
from hybridnav.core.world import WorldConfig, load_world
from hybridnav.envs._loop import Loop, command, mm
from hybridnav.envs.common import DEFAULT_CONFIG, experiment, max_distance_m, plot_image
from hybridnav.experiments import scenarios as S

AVOIDANCE = ("fused", "policy")


def no_avoidance(readings) -> np.ndarray:
    """The avoidance module when avoidance is left to the policy: c_o = 0 always."""
    return np.zeros(2)


class NavigationEnv(gym.Env):
    """One episode is one scenario run, from the world's start to the goal.

    ``world``: a world file or WorldConfig (default: the config's scenario world, the three
    rooms). ``scenario``: a registered scenario (static_obstacle, moving_obstacle,
    changed_environment): its elements enabled, and each ``reset`` draws one of its seeded
    variants (``scenarios.variant_worlds``, so ``reset(seed=s)`` runs the very variant 0 of
    ``hybridnav scenario NAME --variants 1 --seed s``). ``avoidance``: ``"fused"`` (Eq. 9
    fused by Eq. 10, as the paper) or ``"policy"`` (c_o = 0: the policy avoids).
    ``end_on_contact``: a contact ends the episode (the rest of the run is driven with
    c_p = 0 to its end, so that the project's summary and log are complete).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 1}

    def __init__(self, config=DEFAULT_CONFIG, world=None, scenario: str | None = None,
                 avoidance: str = "fused", end_on_contact: bool = True, step_cost_mm: float = 1.0,
                 contact_cost_mm: float = 500.0, render_mode: str | None = None):
        if avoidance not in AVOIDANCE:
            raise ValueError(f"avoidance: {avoidance!r} (allowed: {', '.join(AVOIDANCE)})")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: {render_mode!r} (allowed: None, rgb_array)")
        self.cfg = experiment(config)
        if scenario is not None:
            self.scenario = S.get_scenario(scenario)  # unknown: a UserError naming the choices
        else:
            self.scenario = None
        if world is None:
            base = S.scenario_world(self.cfg, scenario) if scenario else self.cfg.load_scenario_world()
        else:
            base = world if isinstance(world, WorldConfig) else load_world(world)
            if self.scenario is not None:
                base = self.scenario.world(base)
        self.world, self.name = base, scenario or base.name
        self.avoidance, self.end_on_contact = avoidance, bool(end_on_contact)
        self.step_cost_mm, self.contact_cost_mm = float(step_cost_mm), float(contact_cost_mm)
        self.render_mode = render_mode
        self.c_star = self.cfg.c_star()
        robot = self.cfg.load_robot()
        n_ir = len(robot.ir.positions_deg)
        self.action_space = spaces.Box(-self.c_star, self.c_star, (2,), np.float64)
        high = np.r_[math.pi, max_distance_m(base), np.full(n_ir, robot.ir.max_reading)]
        self.observation_space = spaces.Box(np.r_[-math.pi, 0.0, np.zeros(n_ir)], high,
                                            (2 + n_ir,), np.float64)
        self._loop: Loop | None = None
        self._pending = None
        self.summary: dict | None = None  # the run's summary.json once it has ended
        self.run_world, self.run_seed = base, 0

    def _obs(self, alpha, d) -> np.ndarray:
        return np.r_[alpha, d, self._loop.hooks.readings].astype(np.float64)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.close()
        # a seed is the variant seed itself; later resets draw theirs from the env's generator
        s = int(seed) if seed is not None else int(self.np_random.integers(2**31 - 1))
        sampler = self.scenario.sample if self.scenario is not None else S.noise_only
        self.run_world, _params, self.run_seed = next(S.variant_worlds(self.world, sampler, 1, s))
        mcap = (options or {}).get("mcap")
        inner = None
        if mcap is not None:
            from hybridnav.experiments.logging import scenario_logger_factory

            inner = scenario_logger_factory(str(mcap), self.cfg, self.run_world, self.name,
                                            self.run_seed)
        avoid = no_avoidance if self.avoidance == "policy" else None
        world, seed, name, cfg = self.run_world, self.run_seed, self.name, self.cfg

        def run(module, factory):
            return S.simulate(cfg, world, module, seed=seed, name=name, logger_factory=factory,
                              avoidance=avoid)

        self.summary = None
        self._loop = Loop(run, inner, readings=True)
        self._pending = self._loop.start()
        _, alpha, d = self._pending
        self._target = self._loop.hooks.arch.mission.current
        self._contacts, self._steps = 0, 0
        return self._obs(alpha, d), {"distance_m": d, "seed": self.run_seed}

    def step(self, action):
        if self._pending is None:
            raise RuntimeError("step() before reset(), or after the episode ended: call reset()")
        c_p = command(action, self.c_star)
        hooks, cp = self._loop.hooks, self._target
        before = math.hypot(hooks.sim.x - cp.x, hooks.sim.y - cp.y)
        msg = self._loop.send(c_p)
        self._steps += 1
        sim = hooks.sim
        reward = mm(before - math.hypot(sim.x - cp.x, sim.y - cp.y)) - self.step_cost_mm
        new = sim.contact_events[self._contacts:]
        self._contacts = len(sim.contact_events)
        reward -= self.contact_cost_mm * len(new)
        info = {"steps": self._steps, "contacts": self._contacts}
        if new:
            bodies = [b for _, b in new]
            info["contact"] = {"bodies": bodies, "class": sorted(metrics.contacts_by_body(bodies))}
        terminated = truncated = False
        if new and self.end_on_contact and msg[0] == "tick":
            while msg[0] == "tick":  # the rest of the run at c_p = 0: a complete summary and log
                msg = self._loop.send(np.zeros(2))
            terminated = True
        if msg[0] == "end":
            run = msg[1]
            self.summary = run.summary
            goal = self.run_world.goal
            alpha, d = bearing_distance(sim.x, sim.y, sim.theta, goal[0], goal[1])
            if not terminated:
                terminated = run.summary["end_reason"] == "done"
                truncated = not terminated
                if run.summary["stopped_pursuing_goal"]:
                    reward -= mm(run.summary["final_error_m"])
            info.update(summary=run.summary, is_success=bool(run.summary["success"]))
            self._pending = None
        else:
            _, alpha, d = msg
            self._pending = msg
            self._target = hooks.arch.mission.current
        info["distance_m"] = d
        return self._obs(alpha, d), float(reward), terminated, truncated, info

    def render(self):
        if self.render_mode != "rgb_array" or self._loop is None:
            return None
        from hybridnav.figures import run_plot

        summary = self.summary
        arch = self._loop.hooks.arch
        probe = arch.logger  # the scenario's probe: the trajectory so far
        import pandas as pd

        traj = pd.DataFrame(probe.rows)
        if summary is None:  # mid-run: the project's summary of the run so far
            sim = self._loop.hooks.sim
            summary = S.summarise(self.name, self.run_world, self.run_seed, self._loop,
                                  [(c.x, c.y) for c in arch.mission.history if c.handed_at_s == 0.0], arch.mission,
                                  arch, sim, traj, probe.min_clearance, "running", 0.0,
                                  events=list(arch.events))
            summary["scenario"] = f"{self.name} so far (t = {sim.t:.1f} s, the outcome if it ended now)"

        def draw(d):
            S.write_json(summary, d / "summary.json")
            S.write_parquet(traj, d / "trajectory.parquet")
            S.write_json(list(arch.events), d / "events.json")
            run_plot.plot(d, self.cfg)

        return plot_image(draw)

    def close(self):
        if self._loop is not None:
            self._loop.abandon()
        self._loop, self._pending = None, None
