"""Train and test a policy on hybridnav/TargetReaching-v0 in under a minute, without any RL
library: a linear policy, c_p = W (alpha, d), found by random search (hill climbing on the
env's return), then tested on the paper's 50-target test through the same env.

    python examples/gym_random_search.py [--iterations 60] [--seed 0]

It prints the search's progress, the test's E, P(10 mm) and T(10 mm), and the command that
runs the found policy on the protocol and in the scenarios like any controller
(``hybridnav evaluate --policy examples/gym_random_search.py:LinearPolicy --policy-kwargs
'{"W": ...}'``). ``tests/test_gym.py`` does not run it; docs/gym.md explains the env.
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np

from hybridnav.analysis import metrics


class LinearPolicy:
    """obs (alpha [rad], d [m]) -> (left, right) [speed units] = W @ obs."""

    def __init__(self, W):
        self.W = np.asarray(W, dtype=np.float64).reshape(2, 2)

    def __call__(self, obs):
        return self.W @ np.asarray(obs, dtype=np.float64)


def episode_return(env, policy, n_episodes: int, seed: int) -> float:
    """The mean return of n episodes (targets) of one seeded run."""
    total, obs = 0.0, env.reset(seed=seed)[0]
    for _ in range(n_episodes):
        while True:
            obs, r, term, trunc, _ = env.step(policy(obs))
            total += r
            if term or trunc:
                break
        obs, _ = env.reset()
    return total / n_episodes


def search(iterations: int, seed: int, episodes: int = 10) -> np.ndarray:
    rng = np.random.default_rng(seed)
    env = gym.make("hybridnav/TargetReaching-v0")
    W = np.array([[-5.0, 40.0], [5.0, 40.0]])  # rows: left, right; columns: alpha, d
    best = episode_return(env, LinearPolicy(W), episodes, seed=1000)
    for i in range(iterations):
        trial = W + rng.normal(0.0, [[3.0, 10.0], [3.0, 10.0]])
        r = episode_return(env, LinearPolicy(trial), episodes, seed=1000 + i + 1)
        ref = episode_return(env, LinearPolicy(W), episodes, seed=1000 + i + 1)  # paired
        if r > ref:
            W, best = trial, r
        if i % 10 == 0:
            print(f"  iteration {i:3d}: return {best:8.1f} mm per target", flush=True)
    env.close()
    return W


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=60)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    t0 = time.perf_counter()
    W = search(args.iterations, args.seed)
    test = gym.make("hybridnav/TargetReaching-v0", target_set="test")
    policy, rows = LinearPolicy(W), []
    obs, _ = test.reset(seed=0)
    while len(rows) < 50:
        obs, _, term, trunc, info = test.step(policy(obs))
        if term or trunc:
            rows.append(info["record"])
            obs, _ = test.reset()
    import pandas as pd

    s = metrics.summary(pd.DataFrame(rows), [0.01])
    print(f"test: E = {s['E_m'] * 1000:.2f} mm, stopped {s['stopped_frac']:.2f}, "
          f"P(10 mm) = {s['P_10mm']:.2f}, T(10 mm) = {s['T_10mm']:.1f} steps/m "
          f"({time.perf_counter() - t0:.0f} s in all)")
    kw = json.dumps({"W": np.round(W, 4).tolist()})
    print(f"on the protocol: hybridnav evaluate --policy examples/gym_random_search.py:LinearPolicy "
          f"--policy-kwargs '{kw}' --out runs/linear.parquet")


if __name__ == "__main__":
    main()
