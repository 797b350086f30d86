"""The benchmark's validation suite: periodic replanning and reversing, chosen by the rule of
this folder's README (written before any row ran).

    python benchmarks/studies/benchmark_validation/benchmark_validation.py [--work DIR] [--jobs 2] [--speed | --map | --margin | --doorways | --prunable | --when-stuck | --when-stuck-doorways | --avoidance-gain]

Generates the validation suite (``hybridnav worlds generate --count 50 --seed 1``), writes one
config per candidate ``architecture.planner_period_s`` (``hybridnav sweep config``), runs
``hybridnav worlds run`` of the reversing (``proportional_reverse``) and the forward-only
(``proportional``) controller at each period (noise seed 0, no MCAP logs: a run's log never
changes its outcome), and the three scenarios' validation variants (20 each, noise seed
1000) of both; then applies the rule and writes ``benchmark_validation_results.csv`` (one
row per period and controller) and ``benchmark_validation_scenarios.csv`` here. ``--speed``:
the second question instead, the forward-only controller's ``c_max`` x ``speed_gain`` grid
of ``speed_grid.py`` on the same suite (``benchmark_validation_speed.csv``); should the rule
pick another setting than the shipped one, it says so, and the scenarios' validation variants
(not run here) decide.
``--map``: the third question, ``architecture.map_unknown_obstacles`` false and true for the
shipped controller on the validation suites of seeds 1-4 (200 worlds) and the scenarios'
validation variants (``benchmark_validation_map.csv``, ``benchmark_validation_map_scenarios.csv``);
``--margin``: the fourth, true with each seen obstacle grown by 25 or 50 mm
(``benchmark_validation_margin.csv``, ``..._scenarios.csv``);
``--doorways``: the fifth, ``architecture.horizontal_doorways`` false and true, the same way
(``benchmark_validation_doorways.csv``, ``..._scenarios.csv``); ``--prunable``: the sixth,
with ``horizontal_doorways_prunable`` too (``benchmark_validation_prunable.csv``, ...);
``--when-stuck``: the seventh, ``architecture.map_unknown_when_stuck`` false and true
(``benchmark_validation_when_stuck.csv``, ...); ``--when-stuck-doorways``: the eighth, with
``horizontal_doorways`` too (``benchmark_validation_when_stuck_doorways.csv``, ...);
``--avoidance-gain``: the ninth, ``architecture.avoidance_gain`` 1 and 1.5
(``benchmark_validation_avoidance_gain.csv``, ...).
Runs that exist in ``--work`` are read, not run again.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
sys.path.insert(0, str(HERE.parents[1]))
sys.path.insert(0, str(HERE))
import studylib  # noqa: E402

SUITE_SEED, WORLDS, NOISE_SEED, SCENARIO_SEED, VARIANTS = 1, 50, 0, 1000, 20
PERIODS = (0.0, 2.048, 4.096, 8.192)
# (the name of the controller in the rule, the registered baseline that is it today)
CONTROLLERS = (("reversing", "proportional_reverse"), ("forward", "proportional"))
SCENARIOS = ("static_obstacle", "moving_obstacle", "changed_environment")
TIE_WORLDS = 2  # a period within this many worlds of the best score ties with it
REVERSE_MARGIN = 3  # never reversing replaces reversing only with this many more worlds ...
SCENARIO_LOSS = 1  # ... and at most this many variants fewer in any scenario


def _run(cmd: list[str]) -> None:
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"benchmark_validation: {' '.join(cmd[:3])} failed: {r.stderr.strip().splitlines()[-1:]}")


def _worlds(out: Path, config, suite: Path, module: list[str]) -> dict:
    """``hybridnav worlds run`` of one controller (``module``: ``--baseline NAME`` or
    ``--controller FILE:NAME``) on ``suite`` into ``out``, unless it ran; its successes."""
    if not (out / "shard0.json").exists():
        _run(["hybridnav", "worlds", "run", "--config", str(config), "--suite", str(suite), *module,
              "--seed", str(NOISE_SEED), "--out", str(out), "--no-mcap"])
    ok = [json.loads(f.read_text())["success"] for f in sorted(out.glob("world_*/summary.json"))]
    return {"worlds": len(ok), "success": int(sum(ok))}


def _variants(out: Path, config, baseline: str, scenario: str) -> dict:
    """The scenario's validation variants of a baseline into ``out``, unless they ran."""
    if not (out / "variants.json").exists():
        _run(["hybridnav", "scenario", scenario, "--config", str(config), "--baseline", baseline,
              "--variants", str(VARIANTS), "--seed", str(SCENARIO_SEED), "--out", str(out)])
    res = json.loads((out / "variants.json").read_text())
    return {"variants": len(res["variants"]), "success": sum(bool(v["success"]) for v in res["variants"])}


def _suite_runs(work: Path, period: float, baseline: str) -> dict:
    return _worlds(work / "runs" / f"p{period:g}" / baseline, work / f"p{period:g}.yaml", work / "suite",
                   ["--baseline", baseline])


def _scenario(work: Path, baseline: str, scenario: str, period: float = 0.0) -> dict:
    base = work / "scenarios" if period == 0 else work / "scenarios" / f"p{period:g}"
    return _variants(base / baseline / scenario, work / f"p{period:g}.yaml", baseline, scenario)


def _grid_runs(work: Path, name: str) -> dict:
    return _worlds(work / "speed" / name, "configs/paper.yaml", work / "suite",
                   ["--controller", f"{HERE / 'speed_grid.py'}:{name}"])


def speed(work: Path, jobs: int) -> int:
    """The second question: the grid, and the pick by its rule."""
    import speed_grid

    shipped = (12, 0.9)
    settings = [(c, g) for c in speed_grid.C_MAX for g in speed_grid.SPEED_GAIN]
    names = [f"P{c}_{round(g * 10)}" for c, g in settings]
    with ThreadPoolExecutor(jobs) as pool:
        res = list(pool.map(lambda n: _grid_runs(work, n), names))
    rows = [{"c_max": c, "speed_gain": g, "controller": n, **r}
            for (c, g), n, r in zip(settings, names, res, strict=True)]
    studylib.write_rows(rows, HERE / "benchmark_validation_speed.csv")
    df = pd.DataFrame(rows)
    print(df.to_string(index=False))
    best = df.success.max()
    tied = [(r.c_max, r.speed_gain) for r in df.itertuples() if r.success >= best - TIE_WORLDS]
    pick = shipped if shipped in tied else min(
        tied, key=lambda s: (round(abs(s[0] - shipped[0]) / 2 + abs(s[1] - shipped[1]) / 0.2, 9), s[0], s[1]))
    print(f"best {best} of {WORLDS}; tied within {TIE_WORLDS}: {tied}; the pick: c_max {pick[0]}, "
          f"speed_gain {pick[1]}" + (" (the shipped setting: nothing changes)" if pick == shipped else
                                     " (then the scenarios' validation variants decide: not run here)"))
    return 0


MAP_SEEDS = (1, 2, 3, 4)
MAP_GAIN = 5  # map_unknown_obstacles: true is taken with this many more of the 200 worlds ...
MAP_SCENARIO_LOSS = 1  # ... and at most this many variants fewer in any scenario


MAP_MARGINS = (0.025, 0.050)  # [m] the fourth question


def _map_runs(work: Path, jobs: int, settings: dict[str, list[str]]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The shipped controller on the validation suites of seeds 1-4 and the scenarios'
    validation variants under each setting (a label and its ``--set`` items)."""
    for s in MAP_SEEDS:
        if not (_suite_of(work, s) / "suite.csv").exists():
            _run(["hybridnav", "worlds", "generate", "--count", str(WORLDS), "--seed", str(s),
                  "--out", str(work / f"suite{s}")])
    for label, sets in settings.items():
        cfg = work / f"map_{label}.yaml"
        if not cfg.exists():
            _run(["hybridnav", "sweep", "config", "--base", "configs/paper.yaml",
                  *[a for kv in sets for a in ("--set", kv)], "--out", str(cfg)])

    def one(job):
        s, label = job
        return {"setting": label, "suite_seed": s, **_worlds(
            work / "map" / label / f"seed{s}", work / f"map_{label}.yaml", _suite_of(work, s),
            ["--baseline", "proportional"])}

    def scen(job):
        label, sc = job
        return {"setting": label, "scenario": sc, **_variants(
            work / "map_scenarios" / label / sc, work / f"map_{label}.yaml", "proportional", sc)}

    with ThreadPoolExecutor(jobs) as pool:
        rows = list(pool.map(one, [(s, lb) for lb in settings for s in MAP_SEEDS]))
        srows = list(pool.map(scen, [(lb, sc) for lb in settings for sc in SCENARIOS]))
    return pd.DataFrame(rows), pd.DataFrame(srows)


def _suite_of(work: Path, s: int) -> Path:
    if s == SUITE_SEED and (work / "suite" / "suite.csv").exists():
        return work / "suite"  # the first question's
    return work / f"suite{s}"


# Questions 3-9 by name (the tables they write: benchmark_validation_<name>[_scenarios].csv),
# each with its candidate settings (a label and its --set items) beside "false", every key at
# its default (the same config in every question)
MAP_QUESTIONS = {
    "map": {"true": ["architecture.map_unknown_obstacles=true"]},
    "margin": {f"margin{m:g}": ["architecture.map_unknown_obstacles=true", f"architecture.map_unknown_margin_m={m}"]
               for m in MAP_MARGINS},
    "doorways": {"doorways": ["architecture.horizontal_doorways=true"]},
    "prunable": {"prunable": ["architecture.horizontal_doorways=true",
                              "architecture.horizontal_doorways_prunable=true"]},
    "when_stuck": {"when_stuck": ["architecture.map_unknown_when_stuck=true"]},
    "when_stuck_doorways": {"when_stuck_doorways": ["architecture.map_unknown_when_stuck=true",
                                                    "architecture.horizontal_doorways=true"]},
    "avoidance_gain": {"gain1.5": ["architecture.avoidance_gain=1.5"]},
}


def map_unknown(work: Path, jobs: int, question: str) -> int:
    """One of questions 3-9 (``MAP_QUESTIONS``): the third (``map``: the planner told of the
    unknown obstacles the robot has seen), the fourth (``margin``: each seen obstacle grown
    by a margin), the fifth (``doorways``: doorways in horizontal walls as cells of the
    planner's own), the sixth (``prunable``: their checkpoints prunable), the seventh
    (``when_stuck``: told only when the robot is stuck), the eighth
    (``when_stuck_doorways``: the seventh with the fifth) or the ninth (``avoidance_gain``:
    c_o times 1.5, EKM+'s gain, for the shipped controller)."""
    margins = question == "margin"
    settings = {"false": ["architecture.map_unknown_obstacles=false"], **MAP_QUESTIONS[question]}
    df, sdf = _map_runs(work, jobs, settings)
    name = f"benchmark_validation_{question}"
    studylib.write_rows(df.to_dict("records"), HERE / f"{name}.csv")
    studylib.write_rows(sdf.to_dict("records"), HERE / f"{name}_scenarios.csv")
    print(df.to_string(index=False))
    print(sdf.to_string(index=False))
    tot = df.groupby("setting")["success"].sum()
    per = sdf.pivot(index="scenario", columns="setting", values="success")
    cands = [lb for lb in settings if lb != "false"]
    best = max(tot[lb] for lb in cands)
    pick = next(lb for lb in cands if tot[lb] >= best - (TIE_WORLDS if margins else 0))  # the smaller margin
    gain, loss = int(tot[pick] - tot["false"]), int((per["false"] - per[pick]).max())
    take = gain >= MAP_GAIN and loss <= MAP_SCENARIO_LOSS
    print(f"{pick}: {tot['false']} -> {tot[pick]} of {len(MAP_SEEDS) * WORLDS} validation worlds "
          f"({gain:+d}, needs {MAP_GAIN}); at most {loss} variants fewer in a scenario (allowed "
          f"{MAP_SCENARIO_LOSS}) -> {'taken for the benchmark' if take else 'not taken'}")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--work", type=Path, default=Path("/tmp/benchmark_validation"),
                    help="where the suite, the configs and the runs go")
    ap.add_argument("--jobs", type=int, default=2)
    q = ap.add_mutually_exclusive_group()  # one question a run (each writes its own tables)
    q.add_argument("--speed", action="store_true", help="the second question (c_max x speed_gain)")
    q.add_argument("--map", action="store_true", help="the third question (map_unknown_obstacles)")
    q.add_argument("--margin", action="store_true", help="the fourth question (map_unknown_margin_m)")
    q.add_argument("--doorways", action="store_true", help="the fifth question (horizontal_doorways)")
    q.add_argument("--prunable", action="store_true", help="the sixth (horizontal_doorways_prunable)")
    q.add_argument("--when-stuck", action="store_true", help="the seventh (map_unknown_when_stuck)")
    q.add_argument("--when-stuck-doorways", action="store_true", help="the eighth (with horizontal_doorways)")
    q.add_argument("--avoidance-gain", action="store_true", help="the ninth (architecture.avoidance_gain 1.5)")
    a = ap.parse_args(argv)
    work = a.work.resolve()
    work.mkdir(parents=True, exist_ok=True)
    if not (work / "suite" / "suite.csv").exists():
        _run(["hybridnav", "worlds", "generate", "--count", str(WORLDS), "--seed", str(SUITE_SEED),
              "--out", str(work / "suite")])
    if a.speed:
        return speed(work, a.jobs)
    question = next((q for q in MAP_QUESTIONS if getattr(a, q)), None)
    if question is not None:
        return map_unknown(work, a.jobs, question)
    for p in PERIODS:
        cfg = work / f"p{p:g}.yaml"
        if not cfg.exists():
            _run(["hybridnav", "sweep", "config", "--base", "configs/paper.yaml", "--set",
                  f"architecture.planner_period_s={p}", "--out", str(cfg)])
    jobs = [(p, name, base) for p in PERIODS for name, base in CONTROLLERS]
    with ThreadPoolExecutor(a.jobs) as pool:
        suite = list(pool.map(lambda j: _suite_runs(work, j[0], j[2]), jobs))
    rows = [{"planner_period_s": p, "controller": name, "baseline_today": base, **r}
            for (p, name, base), r in zip(jobs, suite, strict=True)]
    df = pd.DataFrame(rows)
    score = df.groupby("planner_period_s")["success"].sum()
    best = score.max()
    tied = [p for p in score.index if score[p] >= best - TIE_WORLDS]
    period = 0.0 if 0.0 in tied else max(tied)  # 0 (no periodic replan) counts as the longest
    with ThreadPoolExecutor(a.jobs) as pool:  # the scenarios' variants at the chosen period
        scen_jobs = [(name, base, s) for name, base in CONTROLLERS for s in SCENARIOS]
        scen = list(pool.map(lambda j: _scenario(work, j[1], j[2], period), scen_jobs))
    srows = [{"controller": name, "baseline_today": base, "scenario": s, **r}
             for (name, base, s), r in zip(scen_jobs, scen, strict=True)]
    sdf = pd.DataFrame(srows)
    studylib.write_rows(rows, HERE / "benchmark_validation_results.csv")
    studylib.write_rows(srows, HERE / "benchmark_validation_scenarios.csv")

    print(df.to_string(index=False))
    print(f"\nscore (validation successes of both controllers) by period: {score.to_dict()}")
    print(f"the period: {period:g} s (best {best}; tied within {TIE_WORLDS}: {tied})")
    at = df[df.planner_period_s == period].set_index("controller")["success"]
    gain = int(at["forward"] - at["reversing"])
    per = sdf.pivot(index="scenario", columns="controller", values="success")
    worst_loss = int((per["reversing"] - per["forward"]).max())
    print(sdf.to_string(index=False))
    forward = gain >= REVERSE_MARGIN and worst_loss <= SCENARIO_LOSS
    print(f"reversing: never reversing wins {gain:+d} worlds at {period:g} s (needs {REVERSE_MARGIN}), "
          f"loses at most {worst_loss} variants in a scenario (allowed {SCENARIO_LOSS}) -> "
          f"{'never reverse (reverse: False)' if forward else 'keep reversing'}")
    return 0


if __name__ == "__main__":
    sys.exit(studylib.run_cli(main, "benchmark_validation"))
