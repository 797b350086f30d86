"""``hybridnav/TargetReaching-v0``: the task of §3.1 in the obstacle-free world.

The env is a view of the project's 50-target test (``protocols.evaluate``), run unchanged
in a greenlet (hybridnav/envs/_loop.py): the same simulator, robot file, 1.024 s
target-reaching step, avoidance, fusion (Eq. 10), integer commands and stopping rule.
docs/gym.md has the observation, action, reward and termination.
"""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hybridnav.core.kinematics import bearing_distance
from hybridnav.envs._loop import Loop, command, mm
from hybridnav.envs.common import DEFAULT_CONFIG, experiment, max_distance_m, plot_image
from hybridnav.experiments import protocols

TARGET_SETS = ("test", "validation", "holdout")


def observation(alpha: float, d: float) -> np.ndarray:
    """The observation of a target at bearing alpha [rad] and distance d [m]."""
    return np.array([alpha, d], dtype=np.float64)


def record(rec) -> dict:
    """An ended target as the test table's row has it (protocols.records_frame)."""
    return {"target": rec.index, "x": rec.x, "y": rec.y, "l_m": rec.l_m, "stopped": rec.stopped,
            "reason": rec.reason, "final_error_m": rec.final_error_m, "steps": len(rec.dist_min_m),
            "dist_min_m": list(rec.dist_min_m), "dist_end_m": list(rec.dist_end_m),
            "final_x_m": rec.final_x_m, "final_y_m": rec.final_y_m}


class TargetReachingEnv(gym.Env):
    """One episode is one target. The robot carries over from one target to the next, as in
    the test: ``reset()`` hands out the next target of the run from where the robot rests;
    ``reset(seed=...)`` starts a new run from the world's start.

    ``target_set``: None (default) draws each run's targets uniform in the test region from
    the env's seeded generator; ``"test"``, ``"validation"`` or ``"holdout"`` runs that
    fixed set of the config in order (then the noise seed is ``noise_seed``, as
    ``hybridnav evaluate --seed``), and the run after its last target starts over.
    ``step_cost_mm``: the reward's cost of a step [mm]. ``run_targets``: targets per run of
    drawn targets.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 1}

    def __init__(self, config=DEFAULT_CONFIG, target_set: str | None = None, noise_seed: int = 0,
                 step_cost_mm: float = 1.0, run_targets: int = 1000,
                 render_mode: str | None = None):
        if target_set is not None and target_set not in TARGET_SETS:
            raise ValueError(f"target_set: {target_set!r} (allowed: None, {', '.join(TARGET_SETS)})")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: {render_mode!r} (allowed: None, rgb_array)")
        if int(noise_seed) < 0 or int(run_targets) < 1:
            raise ValueError("noise_seed must be >= 0 and run_targets >= 1")
        self.cfg = experiment(config)
        self.target_set, self.noise_seed = target_set, int(noise_seed)
        self.step_cost_mm, self.run_targets = float(step_cost_mm), int(run_targets)
        self.render_mode = render_mode
        self.c_star = self.cfg.c_star()
        self.action_space = spaces.Box(-self.c_star, self.c_star, (2,), np.float64)
        d_max = max_distance_m(self.cfg.load_train_world())
        self.observation_space = spaces.Box(np.array([-math.pi, 0.0]), np.array([math.pi, d_max]),
                                            (2,), np.float64)
        self._loop: Loop | None = None
        self._pending = None  # the run's next tick (the next target's first), or None
        self.records: list = []  # the run's ended targets (hybridnav.architecture.TargetRecord)
        self._d = math.nan
        self._steps = 0

    # ------------------------------------------------------------------ the run
    def _new_run(self, mcap=None) -> None:
        self.close()
        cfg = self.cfg
        if self.target_set is None:
            test = dataclasses.replace(cfg.test, seed=int(self.np_random.integers(2**31 - 1)),
                                       n_targets=1 if mcap else self.run_targets)
            seed = 0
        else:
            test, seed = getattr(cfg, self.target_set), self.noise_seed
            if mcap:
                test = dataclasses.replace(test, n_targets=1)
        inner = None
        if mcap is not None:
            from hybridnav.experiments.logging import evaluation_logger_factory

            header = {"method": "policy", "step": None, "meta": {"seed": seed}}
            inner = evaluation_logger_factory(str(mcap), cfg, header, "gymnasium env")
        self.records = []

        def run(module, factory):
            return protocols.evaluate(cfg, module, test, seed=seed, logger_factory=factory)

        self._loop = Loop(run, inner)
        self._pending = self._loop.start()
        self._hooks, self._send = self._loop.hooks, self._loop.send

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        mcap = (options or {}).get("mcap")
        if seed is not None or mcap is not None or self._pending is None \
                or self._pending[0] != "tick":
            self._new_run(mcap)
        _, alpha, d = self._pending
        self._d, self._steps = d, 0
        return observation(alpha, d), self._info(alpha, d)

    def step(self, action):
        if self._pending is None or self._pending[0] != "tick":
            raise RuntimeError("step() before reset(), or after the episode ended: call reset()")
        msg = self._send(command(action, self.c_star))
        self._steps += 1
        hooks = self._hooks
        if hooks.ended:  # the target ended at this tick (a stop, or the step cap)
            rec = hooks.ended.pop()
            self.records.append(rec)
            sim = hooks.sim
            alpha, d = bearing_distance(sim.x, sim.y, sim.theta, rec.x, rec.y)
            reward = mm(self._d - rec.final_error_m) - self.step_cost_mm
            terminated = rec.reason == "stopped"
            if terminated:
                reward -= mm(rec.final_error_m)
            truncated = not terminated
            self._pending = msg if msg[0] == "tick" else None
            info = {**self._info(alpha, d), "record": record(rec)}
        else:
            _, alpha, d = msg
            reward = 1000.0 * (self._d - d) - self.step_cost_mm  # mm
            terminated = truncated = False
            self._pending = msg
            info = {"distance_m": d, "steps": self._steps}
        self._d = d
        return np.array((alpha, d)), reward, terminated, truncated, info  # = observation()

    def _info(self, alpha, d) -> dict:
        """The info at a reset and at an episode's end: the target's (alpha, d), the steps,
        the target's index in the run and the robot's pose (x, y [m], theta [rad])."""
        sim = self._loop.hooks.sim
        return {"alpha_rad": float(alpha), "distance_m": float(d), "steps": self._steps,
                "target_index": len(self.records) - (self._steps > 0),
                "pose": (float(sim.x), float(sim.y), float(sim.theta))}

    # ------------------------------------------------------------------ render and close
    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from hybridnav.figures import run_plot

        recs = list(self.records)
        sim = self._loop.hooks.sim if self._loop is not None and self._loop.hooks else None
        arch = self._loop.hooks.arch if sim is not None else None
        frame = protocols.records_frame(recs)
        cur = getattr(getattr(arch, "mission", None), "current", None)
        if cur is not None and self._pending is not None:  # the target pursued now
            frame.loc[len(frame), ["x", "y", "stopped", "final_error_m", "final_x_m", "final_y_m"]] = \
                [cur.x, cur.y, False, math.hypot(sim.x - cur.x, sim.y - cur.y), sim.x, sim.y]
        frame["stopped"] = frame["stopped"].astype(bool)
        frame.insert(0, "method", "policy")
        frame.insert(1, "seed", self.noise_seed)

        def draw(d):
            protocols.write_parquet(frame, d / "episode.parquet")
            run_plot.plot(d, self.cfg, "episode.parquet")

        return plot_image(draw)

    def close(self):
        if self._loop is not None:
            self._loop.abandon()
        self._loop, self._pending = None, None
