"""EKM+ search and ablation (issue 27) on the VALIDATION targets; the rule is in README.md.

Each setting is configs/paper.yaml with some EKM+ keys of the ``ekm`` block. Its indirect
map is trained for each seed (100,000 steps, as the fidelity search's rows:
``protocols.train``), the final map tested on the validation targets
(``protocols.evaluate``, config ``validation``) and one row per setting appended to
results.csv (means and per-seed values).

    nice python benchmarks/studies/ekm_plus/search.py --setting rls            # one setting
    nice python benchmarks/studies/ekm_plus/search.py --all                    # every setting not yet in the CSV
    python benchmarks/studies/ekm_plus/search.py --verdicts                    # the rule
    nice python benchmarks/studies/ekm_plus/search.py --setting rls --seeds 0 1 2 3 4 \\
        --set test holdout --out test_results.csv                               # table rows only
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from tempfile import TemporaryDirectory

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
SEEDS = [10, 11, 12, 13, 14]
TOL = 0.002  # [m] the stop tolerance of the ablation rows (the probe)
SWITCHES = {"rls": {"output_rule": "rls"}, "stop_row": {"stop_row": True},
            "tolerance": {"stop_tolerance_m": TOL}, "far_scale": {"far_scale": True},
            "far_clamp": {"far_clamp": True}}
# output_offset was added after the first 16 rows (far_travel.py: early and imprecise
# stops), so the ablation with it is the "all6" family
SWITCHES6 = {**SWITCHES, "offset": {"output_offset": True}}


def settings() -> dict[str, dict]:
    """The rows: none, each extension alone, all, all but each, and a few parameters."""
    out = {"paper": {}}
    out.update({name: dict(keys) for name, keys in SWITCHES.items()})
    every = {k: v for keys in SWITCHES.values() for k, v in keys.items()}
    out["all"] = every
    for name, keys in SWITCHES.items():
        out[f"all-{name}"] = {k: v for k, v in every.items() if k not in keys}
    every6 = {**every, "output_offset": True}
    out["offset"] = {"output_offset": True}
    out["all6"] = every6
    for name, keys in SWITCHES6.items():
        out[f"all6-{name}"] = {k: v for k, v in every6.items() if k not in keys}
    out["rls+offset"] = {"output_rule": "rls", "output_offset": True}
    out["rls+offset+tolerance+far_scale"] = {"output_rule": "rls", "output_offset": True,
                                             "stop_tolerance_m": TOL, "far_scale": True}
    out["rls+offset+stop_row+far_scale"] = {"output_rule": "rls", "output_offset": True,
                                            "stop_row": True, "far_scale": True}
    out["rls+tolerance+far_scale"] = {"output_rule": "rls", "stop_tolerance_m": TOL, "far_scale": True}
    out["rls+tolerance5+far_scale"] = {"output_rule": "rls", "stop_tolerance_m": 0.005, "far_scale": True}
    out["rls+stop_row+far_scale"] = {"output_rule": "rls", "stop_row": True, "far_scale": True}
    out["rls(0.999)+tolerance+far_scale"] = {"output_rule": "rls", "rls_forgetting": 0.999,
                                             "stop_tolerance_m": TOL, "far_scale": True}
    # phase 2 (README, "Phase 2"): min_command_units, no stop far from the target
    for name, keys in list(PHASE2_BASES.items()):
        out[f"{name}+floor"] = {**keys, "min_command_units": FLOOR}
    # phase 4 (README, "Phase 4"): the pick trained with exploration noise on c_p
    pick = {**PHASE2_BASES["rls+offset+tolerance"], "min_command_units": FLOOR}
    for units in EXPLORATION_UNITS:
        out[f"rls+offset+tolerance+floor+explore{units:g}"] = {
            **pick, "training": {"exploration_noise_units": float(units)}}
    # phase 4's ablation around its pick (explore4): the noise alone, and the pick without
    # each of its other extensions (the floor needs the tolerance, so both go together)
    noise = {"training": {"exploration_noise_units": 4.0}}
    out["explore4"] = dict(noise)
    out["offset+tolerance+floor+explore4"] = {k: v for k, v in pick.items() if k != "output_rule"} | noise
    out["rls+tolerance+floor+explore4"] = {k: v for k, v in pick.items() if k != "output_offset"} | noise
    out["rls+offset+explore4"] = {"output_rule": "rls", "output_offset": True} | noise
    out["rls+offset+tolerance+explore4"] = {k: v for k, v in pick.items() if k != "min_command_units"} | noise
    # phase 5 (README, "Phase 5"): phase 2's rows with far steps at the motor limit, with the noise
    for name in ("rls+tolerance+far_scale", "rls+stop_row+tolerance+far_scale", "rls+offset+tolerance+far_scale"):
        out[f"{name}+floor+explore4"] = {**PHASE2_BASES[name], "min_command_units": FLOOR} | noise
    # phase 5's ablation around its pick (rls+tolerance+far_scale+floor+explore4): without each
    # extension the other rows do not already give (no rls; no tolerance, so no floor; no floor)
    pick5 = out["rls+tolerance+far_scale+floor+explore4"]
    out["tolerance+far_scale+floor+explore4"] = {k: v for k, v in pick5.items() if k != "output_rule"}
    out["rls+far_scale+explore4"] = {"output_rule": "rls", "far_scale": True} | noise
    out["rls+tolerance+far_scale+explore4"] = {k: v for k, v in pick5.items() if k != "min_command_units"}
    return out


EXPLORATION_UNITS = (2.0, 4.0)  # [speed units] phase 4


FLOOR = 1.25  # one speed unit after Eq. 10's beta 0.8
PHASE2_BASES = {
    "tolerance": {"stop_tolerance_m": TOL},
    "rls+tolerance": {"output_rule": "rls", "stop_tolerance_m": TOL},
    "rls+tolerance+far_scale": {"output_rule": "rls", "stop_tolerance_m": TOL, "far_scale": True},
    "rls+offset+tolerance": {"output_rule": "rls", "output_offset": True, "stop_tolerance_m": TOL},
    "rls+offset+tolerance+far_scale": {"output_rule": "rls", "output_offset": True,
                                       "stop_tolerance_m": TOL, "far_scale": True},
    "rls+stop_row+tolerance+far_scale": {"output_rule": "rls", "stop_row": True,
                                         "stop_tolerance_m": TOL, "far_scale": True},
    "all6": {"output_rule": "rls", "stop_row": True, "stop_tolerance_m": TOL, "far_scale": True,
             "far_clamp": True, "output_offset": True},
    # phase 3 (README, "Phase 3"): the pick with far_clamp
    "rls+offset+tolerance+far_clamp": {"output_rule": "rls", "output_offset": True,
                                       "stop_tolerance_m": TOL, "far_clamp": True},
}


def n_extensions(keys: dict) -> int:
    ekm = {k: v for k, v in keys.items() if k != "training"}
    n = sum(1 for k in ("output_rule", "stop_row", "stop_tolerance_m", "far_scale", "far_clamp",
                        "output_offset", "min_command_units")
            if k in ekm and ekm[k] not in ("lms", False, 0.0))
    # phase 4: keys of the training block count as well, where they leave the paper's value
    from hybridnav.experiments.config import TrainingConfig

    paper = {f.name: f.default for f in dataclasses.fields(TrainingConfig)}
    return n + sum(1 for k, v in keys.get("training", {}).items() if paper.get(k, object()) != v)


def config(keys: dict, config_path: Path):
    """The config with the setting's ``ekm`` keys; a ``training`` entry (phase 4) holds
    keys of the training block."""
    from hybridnav.experiments.config import load_experiment

    cfg = load_experiment(config_path)
    keys = dict(keys)
    training = keys.pop("training", {})
    return dataclasses.replace(cfg, ekm=dataclasses.replace(cfg.ekm, **keys),
                               training=dataclasses.replace(cfg.training, **training))


def one(job) -> list[dict]:
    """Train one seed, test the final map on each target set; the summary of each table."""
    keys, seed, target_sets, method, config_path = job
    from hybridnav.analysis import metrics
    from hybridnav.control.ekm import EKM
    from hybridnav.experiments import protocols

    cfg = config(keys, config_path)
    with TemporaryDirectory() as tmp:
        paths = protocols.train(cfg, method, seed, tmp, show_progress=False)
        ekm, _ = EKM.load(paths[-1])
    out = []
    for target_set in target_sets:
        df = protocols.evaluate(cfg, ekm, getattr(cfg, target_set), seed=seed)
        s = metrics.summary(df, [0.01, 0.05])
        out.append({"E_mm": s["E_m"] * 1e3, "stopped": s["stopped_frac"], "P10": s["P_10mm"],
                    "T10": s["T_10mm"], "T50": s["T_50mm"],
                    "far_end_mm": float(df.final_error_m.max()) * 1e3})
    return out


FIELDS = ["setting", "keys", "n_ext", "method", "set", "steps", "E_mm", "stopped", "P10", "T10",
          "T50", "far_end_mm", "seeds", "E_by_seed", "stopped_by_seed", "P10_by_seed",
          "T10_by_seed", "T50_by_seed", "far_end_by_seed"]


def run(name: str, keys: dict, seeds, target_sets, method: str, out: Path, jobs: int,
        config_path: Path) -> None:
    with ProcessPoolExecutor(jobs) as ex:
        by_seed = list(ex.map(one, [(keys, s, target_sets, method, config_path) for s in seeds]))
    for j, target_set in enumerate(target_sets):
        write_row(name, keys, seeds, target_set, method, out, config_path, [b[j] for b in by_seed])


def write_row(name, keys, seeds, target_set, method, out, config_path, per) -> dict:
    """Append one setting's row (means, per-seed lists) for one target set."""
    row = {"setting": name, "keys": json.dumps(keys, sort_keys=True), "n_ext": n_extensions(keys),
           "method": method, "set": target_set, "steps": config(keys, config_path).training.steps,
           "seeds": json.dumps(list(seeds))}
    for m in ("E_mm", "stopped", "P10", "T10", "T50"):
        vals = [p[m] for p in per]
        row[m] = round(statistics.mean(vals), 4)
        row[f"{m.split('_')[0]}_by_seed"] = json.dumps([round(v, 4) for v in vals])
    row["far_end_mm"] = round(max(p["far_end_mm"] for p in per), 1)
    row["far_end_by_seed"] = json.dumps([round(p["far_end_mm"], 1) for p in per])
    new = not out.exists()
    with out.open("a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        if new:
            w.writeheader()
        w.writerow(row)
    print(f"{name} ({method}, {target_set}): E {row['E_mm']:.2f} mm, stopped {row['stopped']:.3f}, P10 {row['P10']:.3f}, "
          f"T10 {row['T10']:.2f}, T50 {row['T50']:.2f}, farthest {row['far_end_mm']:.0f} mm", flush=True)
    return row


def verdicts(path: Path):
    """The rule of README.md on the validation rows of the indirect map (seeds 10-14)."""
    import pandas as pd

    d = pd.read_csv(path)
    d = d[(d.method == "indirect") & (d.set == "validation") & (d.seeds == json.dumps(SEEDS))]
    d = d.drop_duplicates("keys", keep="last").reset_index(drop=True)
    for m in ("E", "T10", "stopped"):
        d[f"_{m}"] = d[f"{m}_by_seed"].map(json.loads)
    d["verdict"] = ""
    ok = d[(d.stopped >= 0.95) & (d.E_mm <= 2.0)]
    metric = "T10"
    if ok.empty:  # no qualifier: the lowest E among those stopped at >= 0.95
        ok, metric = d[d.stopped >= 0.95], "E"
    if ok.empty:
        d.loc[:, "verdict"] = "no setting stopped on >= 95 % of the targets"
        return d, None
    col = "T10" if metric == "T10" else "E_mm"
    best = ok.loc[ok[col].idxmin()]
    tied = []
    for i, r in ok.iterrows():
        diff = [a - b for a, b in zip(r[f"_{metric}"], best[f"_{metric}"], strict=True)]
        se = statistics.stdev(diff) / math.sqrt(len(diff)) if len(diff) > 1 else 0.0
        mean = statistics.mean(diff)
        d.loc[i, "diff"], d.loc[i, "paired_se"] = mean, se
        if mean <= se:
            tied.append(i)
        d.loc[i, "verdict"] = "tie with the lowest" if mean <= se else f"{metric} higher by > 1 SE"
    pick = min(tied, key=lambda i: (d.loc[i, "n_ext"], d.loc[i, col]))
    d.loc[pick, "verdict"] = "CHOSEN"
    d.loc[~d.index.isin(ok.index), "verdict"] = "does not qualify"
    return d, d.loc[pick]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--setting", action="append", default=[], help="a named setting (see settings())")
    ap.add_argument("--keys", default=None, help="JSON ekm keys of an extra setting (with --name)")
    ap.add_argument("--name", default=None)
    ap.add_argument("--all", action="store_true", help="every named setting not yet in --out")
    ap.add_argument("--verdicts", action="store_true")
    ap.add_argument("--seeds", type=int, nargs="+", default=SEEDS)
    ap.add_argument("--set", nargs="+", default=["validation"],
                    choices=["validation", "test", "holdout"],
                    help="target sets (one training per seed, a row per set); only validation chooses")
    ap.add_argument("--method", default="indirect", choices=["indirect", "direct"])
    ap.add_argument("--config", type=Path, default=ROOT / "configs" / "paper.yaml")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, default=HERE / "results.csv")
    a = ap.parse_args(argv)
    if a.verdicts:
        if not a.out.is_file():
            ap.error(f"--verdicts: {a.out} not found")
        import pandas as pd

        d, pick = verdicts(a.out)
        with pd.option_context("display.width", 200, "display.max_columns", 20):
            print(d[["setting", "n_ext", "E_mm", "stopped", "P10", "T10", "T50", "far_end_mm",
                     "verdict"]].to_string(index=False))
        if pick is not None:
            print(f"pick: {pick.setting} {pick['keys']}")
        return 0
    named = settings()
    todo = []
    for s in a.setting:
        if s not in named:
            ap.error(f"--setting: unknown {s!r} (known: {', '.join(named)})")
        todo.append((s, named[s]))
    if a.keys is not None:
        if not a.name:
            ap.error("--keys needs --name")
        try:
            keys = json.loads(a.keys)
        except json.JSONDecodeError as e:
            ap.error(f"--keys: not JSON ({e})")
        todo.append((a.name, keys))
    if a.all:
        done = set()
        if a.out.is_file():
            with a.out.open() as f:
                done = {(r["setting"], r["set"], r["method"], r["seeds"]) for r in csv.DictReader(f)}
        todo += [(n, k) for n, k in named.items()
                 if (n, a.set[0], a.method, json.dumps(a.seeds)) not in done]
    from hybridnav.core.errors import UserError

    for name, keys in todo:  # a bad key fails here, in one line, before any training
        try:
            config(keys, a.config)
        except (UserError, TypeError) as e:
            ap.error(f"setting {name}: {e}")
    for name, keys in todo:
        run(name, keys, a.seeds, list(dict.fromkeys(a.set)), a.method, a.out, a.jobs, a.config)
    return 0


if __name__ == "__main__":
    sys.exit(main())
