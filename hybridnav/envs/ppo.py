"""A PPO baseline on ``hybridnav/TargetReaching-v0`` (stable-baselines3; the ``rl`` extra).

``python -m hybridnav.envs.ppo train --steps 100000 --seed 0 --out DIR`` trains one policy and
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

from hybridnav.envs.common import DEFAULT_CONFIG, experiment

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
    t0, c0 = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=int(steps))
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    model.save(out / "model.zip")
    rewards = [float(r) for r in env.get_episode_rewards()]
    info = {"steps": int(steps), "seed": int(seed), "wall_s": round(wall, 1),
            "cpu_s": round(cpu, 1), "hyper": params,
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
        self.scale = experiment(config).c_star()
        self.method = f"ppo:{Path(path).parent.name}"

    def __call__(self, obs) -> np.ndarray:
        a, _ = self.model.predict(np.asarray(obs, dtype=np.float64), deterministic=True)
        return np.clip(np.asarray(a, dtype=np.float64), -1.0, 1.0) * self.scale


SELECT_SEED = 100  # the training seed of the selection runs: none of the reported seeds
CANDIDATES = (3e-4, 1e-3)  # learning rates; the first is SB3's default
TIE_M = 0.0005  # a validation E difference under 0.5 mm goes to the default


def select(validation: dict[float, str | Path]) -> dict:
    """The rule of results/reference/rl/README.md, written before the runs: the learning
    rate whose policy has the lowest E on the validation targets, a difference under
    ``TIE_M`` going to the default (the first of ``CANDIDATES``). ``validation``: learning
    rate -> its policy's validation table (hybridnav evaluate --set validation)."""
    import pandas as pd

    from hybridnav.analysis import metrics

    E = {lr: metrics.summary(pd.read_parquet(p), [0.01])["E_m"] for lr, p in validation.items()}
    best = min(E, key=lambda lr: E[lr])
    default = CANDIDATES[0]
    chosen = default if default in E and E[default] - E[best] < TIE_M else best
    return {"learning_rate": chosen, "validation_E_m": {str(k): v for k, v in E.items()},
            "rule": "lowest validation E; a difference under 0.5 mm goes to 3e-4 (SB3's default)"}


def label(steps: int) -> str:
    """ppo_100k, ppo_1M: a budget's controller name."""
    return f"ppo_{steps // 1_000_000}M" if steps % 1_000_000 == 0 else f"ppo_{steps // 1000}k"


def report(runs: str | Path, reference: str | Path, out: str | Path, config=DEFAULT_CONFIG) -> Path:
    """The PPO rows beside the reference's controllers (hybridnav compare's table): every
    ``runs/ppo_<budget>/seed<s>/`` with its train.json, test.parquet and holdout.parquet,
    and the first seed's ``scenarios/<name>/variants/variants.json``. Writes
    ``out/ppo_runs.csv`` (one row per run and target set), ``out/controllers.csv`` (the
    reference's rows, then one per budget with its training steps and wall time) and
    ``out/ppo_vs_steps.{png,pdf,json}`` (E and T(10 mm) against training steps, the EKMs'
    from the reference's aggregate). Returns the table's path."""
    import pandas as pd

    from hybridnav.analysis import compare, metrics
    from hybridnav.analysis.aggregate import write_atomic
    from hybridnav.analysis.intervals import mean_ci

    cfg = experiment(config)
    runs, reference, out = Path(runs), Path(reference), Path(out)
    budgets: dict[int, list[Path]] = {}
    for d in sorted(runs.glob("ppo_*/seed*/train.json")):
        steps = int(json.loads(d.read_text())["steps"])
        budgets.setdefault(steps, []).append(d.parent)
    per_run, rows = [], []
    for steps, dirs in sorted(budgets.items()):
        name = label(steps)
        seeds = sorted(int(json.loads((d / "train.json").read_text())["seed"]) for d in dirs)
        records, holdout = {}, []
        for d in dirs:
            t = json.loads((d / "train.json").read_text())
            for which in ("test", "holdout"):
                df = compare._read_parquet(d / f"{which}.parquet")
                if which == "test":
                    records[(name, int(t["seed"]))] = df
                m = metrics.summary(df, [0.01])
                if which == "holdout":
                    holdout.append(m["E_m"])
                per_run.append({"controller": name, "training_steps": steps, "seed": t["seed"],
                                "set": which, "wall_s": t["wall_s"], **m})
        pt, _ = compare.test_tables(records, list(cfg.epsilons_m))
        scen = compare.scenario_runs(name, dirs[0] / "scenarios", list(cfg.scenarios))
        runs_df = pd.DataFrame(scen, columns=compare.RUN_COLUMNS)
        row = compare.controller_row(name, "ppo", len(seeds), pt, runs_df)
        walls = [json.loads((d / "train.json").read_text())["wall_s"] for d in dirs]
        h = mean_ci(holdout)
        rows.append({"controller": name, **row, "training_steps": steps,
                     "training_wall_s_mean": float(sum(walls) / len(walls)),
                     "holdout_E_mean_m": h["mean"], "holdout_E_ci_low_m": h["ci_low"],
                     "holdout_E_ci_high_m": h["ci_high"], "seeds": " ".join(map(str, seeds))})
    ref = pd.read_csv(reference / "baselines" / "controllers.csv")
    ref.loc[ref["kind"] == "ekm", "training_steps"] = cfg.training.steps
    holdout_ref = json.loads((reference / "metrics.json").read_text()).get("holdout", {})
    for method, h in holdout_ref.items():  # the EKMs' holdout E, as the reference reports it
        at = ref["controller"] == method
        for col, key in (("holdout_E_mean_m", "E_m"), ("holdout_E_ci_low_m", "E_ci_low_m"),
                         ("holdout_E_ci_high_m", "E_ci_high_m")):
            if key in h:
                ref.loc[at, col] = float(h[key])
    table = pd.concat([ref, pd.DataFrame(_ekm_plus_rows(reference, cfg)), pd.DataFrame(rows)],
                      ignore_index=True)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "ppo_runs.csv", pd.DataFrame(per_run).to_csv(index=False, float_format="%.9g",
                                                                     lineterminator="\n"))
    p = out / "controllers.csv"
    write_atomic(p, table.to_csv(index=False, float_format="%.9g", lineterminator="\n"))
    ekm = pd.read_csv(reference / "aggregate" / "E.csv")
    plus = reference / "extended" / "aggregate" / "E.csv"
    if plus.is_file():  # EKM+ beside the EKMs
        ekm = pd.concat([ekm, pd.read_csv(plus).assign(method=lambda t: "+ " + t["method"])],
                        ignore_index=True)
    _figure(pd.DataFrame(per_run), ekm, out)
    return p


def _ekm_plus_rows(reference: Path, cfg) -> list[dict]:
    """EKM+'s rows (``reference/extended/metrics.json``, the DAG's EKM+ run) in the
    controllers table's columns; none when the reference has no EKM+ run. Its scenario
    success is over every variant of the three scenarios (the mean of the three rates, each
    of the same number of variants), without an interval."""
    path = reference / "extended" / "metrics.json"
    if not path.is_file():
        return []
    m = json.loads(path.read_text())
    out = []
    for method, d in m.get("methods", {}).items():
        h = m.get("holdout", {}).get(method, {})
        row = {"controller": f"ekm_plus_{method}", "kind": "ekm_plus",
               "n_seeds": m.get("meta", {}).get("n_seeds"), "training_steps": cfg.training.steps,
               "E_mean_m": d.get("E_final_m"), "E_ci_low_m": d.get("E_final_ci_low_m"),
               "E_ci_high_m": d.get("E_final_ci_high_m"),
               "stopped_frac_mean": d.get("stopped_frac_final"),
               "stopped_frac_ci_low": d.get("stopped_frac_final_ci_low"),
               "stopped_frac_ci_high": d.get("stopped_frac_final_ci_high"),
               "holdout_E_mean_m": h.get("E_m"), "holdout_E_ci_low_m": h.get("E_ci_low_m"),
               "holdout_E_ci_high_m": h.get("E_ci_high_m")}
        for eps in ("5mm", "10mm", "25mm"):
            for q in ("P", "T"):
                row[f"{q}_{eps}_mean"] = d.get(f"{q}_{eps}")
                row[f"{q}_{eps}_ci_low"] = d.get(f"{q}_{eps}_ci_low")
                row[f"{q}_{eps}_ci_high"] = d.get(f"{q}_{eps}_ci_high")
        rates = [d[k] for k in sorted(d) if k.startswith("scenario_success_rate_")]
        if rates:
            row["success_rate_mean"] = sum(rates) / len(rates)
        out.append(row)
    return out


def _figure(ppo, ekm, out: Path) -> dict:
    """E [mm] and T(10 mm) [steps/m] of the test against training steps: the EKMs' snapshots
    (mean over seeds, the seeds' range shaded) and each PPO budget (every seed, and the mean)."""
    from hybridnav.figures.common import figure, save_named

    fig, axes = figure(1, 2, figsize=(7.0, 2.8))
    numbers: dict = {"ekm": {}, "ppo": {}}
    for ax, col, unit, scale in ((axes[0], "E_m", "E [mm]", 1000.0),
                                 (axes[1], "T_10mm", "T(10 mm) [steps/m]", 1.0)):
        for method, g in ekm.groupby("method", sort=False):
            g = g[g["snapshot_step"] > 0].groupby("snapshot_step")[col]
            x, m = g.mean().index.to_numpy(), g.mean().to_numpy() * scale
            ax.plot(x, m, marker=".", label=f"EKM {method}" if not method.startswith("+ ")
                    else f"EKM+ {method[2:]}", linestyle="-" if not method.startswith("+ ") else "--")
            ax.fill_between(x, g.min().to_numpy() * scale, g.max().to_numpy() * scale, alpha=0.15)
            numbers["ekm"].setdefault(method, {})[col] = {"steps": x, "mean": m}
        t = ppo[ppo["set"] == "test"]
        if len(t):
            ax.plot(t["training_steps"], t[col] * scale, linestyle="none", marker="x", color="black",
                    label="PPO (each seed)")
            g = t.groupby("training_steps")[col].mean()
            ax.plot(g.index, g.to_numpy() * scale, linestyle="none", marker="o", markerfacecolor="none",
                    color="black", label="PPO (mean)")
            numbers["ppo"][col] = {"steps": t["training_steps"].to_numpy(), "value": t[col].to_numpy()}
        ax.set_xscale("log")
        ax.set_xlabel("training steps")
        ax.set_ylabel(unit)
    axes[0].set_yscale("log")
    axes[0].legend(fontsize=6, frameon=False)
    fig.tight_layout()
    return save_named(fig, out, "ppo_vs_steps", numbers)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description="PPO on hybridnav/TargetReaching-v0: train, or report")
    sub = ap.add_subparsers(dest="cmd")
    t = sub.add_parser("train", help="train one policy")
    t.add_argument("--steps", type=int, default=100_000)
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--out", required=True)
    t.add_argument("--config", default=DEFAULT_CONFIG)
    t.add_argument("--learning-rate", type=float, default=HYPER["learning_rate"])
    r = sub.add_parser("report", help="the PPO rows beside the reference's controllers")
    r.add_argument("--runs", default="results/rl")
    r.add_argument("--reference", default="results/reference")
    r.add_argument("--out", default="results/rl/report")
    r.add_argument("--config", default=DEFAULT_CONFIG)
    c = sub.add_parser("select", help="apply the hyper-parameter rule to the validation tables")
    c.add_argument("--validation", nargs="+", required=True, metavar="LR=TABLE.parquet")
    c.add_argument("--out", required=True, help="the choice (JSON)")
    a = ap.parse_args(argv)
    if a.cmd == "select":
        choice = select({float(v.split("=", 1)[0]): v.split("=", 1)[1] for v in a.validation})
        Path(a.out).parent.mkdir(parents=True, exist_ok=True)
        Path(a.out).write_text(json.dumps(choice, indent=2) + "\n")
        print(f"learning rate {choice['learning_rate']:g} (validation E: {choice['validation_E_m']})")
    elif a.cmd == "train":
        info = train(a.steps, a.seed, a.out, a.config, learning_rate=a.learning_rate)
        print(f"PPO seed {a.seed}: {a.steps} steps in {info['wall_s']} s -> {a.out}/model.zip")
    elif a.cmd == "report":
        print(f"-> {report(a.runs, a.reference, a.out, a.config)}")
    else:
        ap.error("a command: train or report")


if __name__ == "__main__":
    main()
