"""The cost of stepping through the Gymnasium env against the project's own loop (issue 29's
bar: at most 1.3x for the same steps).

Both sides run the proportional controller (hybridnav/control/baselines.py) on the same
test targets (the test set's seed and region, ``--targets`` of them: 500 by default, so the
run's fixed set-up, PyBullet's connect among it, is a small share) with the same noise seed, so they take the very same target-reaching steps:
the project's path is ``protocols.evaluate``; the env's is ``TargetReachingEnv(target_set=
"test")`` stepped by the same controller, unwrapped and through ``gymnasium.make`` (its
checker and order wrappers). Runs alternate, best of ``--repeats``; the kernels are
compiled before timing. Each side is timed in process CPU seconds (robust to other jobs on
the machine) and wall seconds. Prints the seconds of each and the ratios.

    python benchmarks/perf/gym_overhead.py [--repeats 5] [--targets 500] [--config configs/paper.yaml]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import gymnasium as gym

import hybridnav.envs  # noqa: F401 - registers the envs
from hybridnav.analysis import metrics
from hybridnav.architecture import run_parameters
from hybridnav.control.baselines import Proportional
from hybridnav.envs.target_reaching import TargetReachingEnv
from hybridnav.experiments import protocols
from hybridnav.experiments.config import load_experiment


def through_env(env, ctrl, n_targets: int) -> tuple[list, int]:
    obs, _ = env.reset(seed=0)
    ended, steps = [], 0
    while True:
        alpha, d = obs.tolist()  # Python floats, as the loop hands the controller
        obs, _, term, trunc, info = env.step(ctrl.control(alpha, d)[0])
        steps += 1
        if term or trunc:
            ended.append(info["record"])
            if len(ended) == n_targets:
                return ended, steps
            obs, _ = env.reset()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--targets", type=int, default=500)
    ap.add_argument("--config", default="configs/paper.yaml")
    args = ap.parse_args()
    cfg = load_experiment(args.config)
    cfg = dataclasses.replace(cfg, test=dataclasses.replace(cfg.test, n_targets=args.targets))
    ctrl = Proportional(**run_parameters(cfg.architecture, cfg.load_robot()))
    n = cfg.test.n_targets
    raw = TargetReachingEnv(cfg, target_set="test")
    made = gym.make("hybridnav/TargetReaching-v0", config=cfg, target_set="test")
    df = protocols.evaluate(cfg, ctrl)  # compile the kernels, warm the caches
    _, steps = through_env(raw, ctrl, n)
    through_env(made, ctrl, n)
    sides = {
        "project": lambda: protocols.evaluate(cfg, ctrl),
        "env": lambda: through_env(raw, ctrl, n),
        "gymnasium.make": lambda: through_env(made, ctrl, n),
    }
    cpu = {k: float("inf") for k in sides}
    wall = dict(cpu)
    for _ in range(args.repeats):
        for k, fn in sides.items():
            t, c = time.perf_counter(), time.process_time()
            fn()
            cpu[k] = min(cpu[k], time.process_time() - c)
            wall[k] = min(wall[k], time.perf_counter() - t)
    e = metrics.summary(df, [0.01])["E_m"]
    print(f"{n} targets, {steps} target-reaching steps (E = {e * 1000:.3f} mm), "
          f"best of {args.repeats}:")
    for k in sides:
        print(f"  {k:15s} CPU {cpu[k]:7.3f} s ({cpu[k] / steps * 1e6:6.1f} us/step, ratio "
              f"{cpu[k] / cpu['project']:.3f})   wall {wall[k]:7.3f} s (ratio "
              f"{wall[k] / wall['project']:.3f})")
    raw.close()
    made.close()


if __name__ == "__main__":
    main()
