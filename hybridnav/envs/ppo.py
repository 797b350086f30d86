"""A PPO baseline on ``hybridnav/TargetReaching-v0`` (stable-baselines3; the ``rl`` extra).

``python -m hybridnav.envs.ppo --steps 100000 --seed 0 --out DIR`` trains one policy and
writes ``DIR/model.zip`` and ``DIR/train.json`` (steps, wall time, hyper-parameters,
versions). ``hybridnav evaluate --policy hybridnav.envs.ppo:Policy --policy-kwargs
'{"path": "DIR/model.zip"}'`` then runs it on the paper's protocol like any controller.

The policy acts on the env's action rescaled to [-1, 1] (``RescaleAction``, as SB3 asks of
a Gaussian policy); :class:`Policy` maps its deterministic action back to speed units.
torch runs on one thread (``torch.set_num_threads(1)``): the machine's cores are shared.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from hybridnav.envs.common import DEFAULT_CONFIG, c_star, experiment

# the defaults of SB3's PPO but for those the selection rule of results/reference/rl/README.md
# chooses between (learning_rate); gamma 0.99 over 1.024 s steps is a horizon of ~100 s
HYPER = {"learning_rate": 3e-4, "n_steps": 2048, "batch_size": 64, "n_epochs": 10,
         "gamma": 0.99, "gae_lambda": 0.95, "clip_range": 0.2, "ent_coef": 0.0}


def make_env(config=DEFAULT_CONFIG):
    import gymnasium as gym

    from hybridnav.envs.target_reaching import TargetReachingEnv

    return gym.wrappers.RescaleAction(TargetReachingEnv(config), -1.0, 1.0)


def train(steps: int, seed: int, out: str | Path, config=DEFAULT_CONFIG, **hyper) -> dict:
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.monitor import Monitor

    torch.set_num_threads(1)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    params = {**HYPER, **hyper}
    env = Monitor(make_env(config))
    env.reset(seed=seed)
    model = PPO("MlpPolicy", env, seed=seed, verbose=0, device="cpu", **params)
    t0 = time.perf_counter()
    model.learn(total_timesteps=int(steps))
    wall = time.perf_counter() - t0
    model.save(out / "model.zip")
    rewards = [float(r) for r in env.get_episode_rewards()]
    info = {"steps": int(steps), "seed": int(seed), "wall_s": round(wall, 1), "hyper": params,
            "episodes": len(rewards),
            "last_100_episode_reward_mean": float(np.mean(rewards[-100:])) if rewards else None,
            "torch": torch.__version__, "stable_baselines3": __import__("stable_baselines3").__version__}
    (out / "train.json").write_text(json.dumps(info, indent=2) + "\n")
    env.close()
    return info


class Policy:
    """A trained model as a policy: observation (alpha, d) -> (left, right) speed units."""

    def __init__(self, path: str, config: str = DEFAULT_CONFIG):
        import torch
        from stable_baselines3 import PPO

        torch.set_num_threads(1)
        self.model = PPO.load(path, device="cpu")
        self.scale = c_star(experiment(config))
        self.method = f"ppo:{Path(path).parent.name}"

    def __call__(self, obs) -> np.ndarray:
        a, _ = self.model.predict(np.asarray(obs, dtype=np.float64), deterministic=True)
        return np.clip(np.asarray(a, dtype=np.float64), -1.0, 1.0) * self.scale


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description="train PPO on hybridnav/TargetReaching-v0")
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", required=True)
    ap.add_argument("--config", default=DEFAULT_CONFIG)
    ap.add_argument("--learning-rate", type=float, default=HYPER["learning_rate"])
    a = ap.parse_args(argv)
    info = train(a.steps, a.seed, a.out, a.config, learning_rate=a.learning_rate)
    print(f"PPO seed {a.seed}: {a.steps} steps in {info['wall_s']} s -> {a.out}/model.zip")


if __name__ == "__main__":
    main()
