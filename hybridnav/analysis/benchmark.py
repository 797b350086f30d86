"""The benchmark's leaderboard (issue 28): every controller on a generated suite.

Inputs: the suite (``suite.csv`` of ``hybridnav worlds generate``: every world's
difficulty metrics, :mod:`hybridnav.analysis.world_metrics`) and the runs
(``<runs>/<controller>/<world>/summary.json`` of ``hybridnav worlds run``). Outputs:

- ``runs.csv``: one row per controller and world: success (the at-fault rule of
  :mod:`hybridnav.analysis.contacts`), the failure and all its causes' kinds, contacts at
  fault and others, time to goal and path length against the world's optimal ones
  (``time_ratio`` = time to goal / optimal time, ``path_ratio`` = path length / optimal
  path, when the goal was reached), the score, the world's difficulty and rank;
- ``leaderboard.csv``: one row per controller: success rate with its 95 % bootstrap
  interval (:func:`hybridnav.analysis.intervals.mean_ci` over worlds), contacts at fault
  and other contacts per run, the mean time and path ratios of the successful runs, the
  score with its interval, the failures counted by cause; ordered by score.

**The score** (BARN challenge style). BARN scores a run ``1_success x OT / clip(AT, 4 OT,
8 OT)``, OT the optimal time (the optimal path at the robot's top speed), AT the actual
time. Here ``score = 1_success x SCORE_FAST OT / clip(T, SCORE_FAST OT, SCORE_SLOW OT)``
with SCORE_FAST = 2 and SCORE_SLOW = 8, OT = ``optimal_time_s`` of the world (its optimal
path at the Khepera's 0.16 m/s) and T the run's time to goal: a success within twice the
optimal time scores 1, a slower one less in proportion, down to 0.25 at 8 OT and beyond;
a failure 0. The factor 2 (BARN's 4) because these controllers drive the whole way at
near their top speed where BARN's robots slow in clutter (the proportional controller
takes about 4 OT).
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hybridnav.analysis.aggregate import _read_json
from hybridnav.analysis.intervals import mean_ci
from hybridnav.core.errors import DataError

SCORE_FAST = 2.0
SCORE_SLOW = 8.0
RUN_COLUMNS = ("controller", "world", "difficulty", "difficulty_rank", "success", "failure",
               "failure_causes", "contacts", "contacts_at_fault", "contacts_other", "contacts_by_class",
               "time_to_goal_s", "optimal_time_s", "time_ratio", "path_length_m", "optimal_path_m",
               "path_ratio", "score", "sim_time_s", "wall_time_s", "outcome")
BOARD_COLUMNS = ("controller", "worlds", "success", "success_ci_low", "success_ci_high",
                 "contacts_at_fault_per_run", "contacts_other_per_run", "time_ratio", "path_ratio",
                 "score", "score_ci_low", "score_ci_high", "failures", "wall_time_s")


def score(success: bool, time_s: float | None, optimal_time_s: float | None) -> float:
    """The BARN-style score of one run (module docstring)."""
    if not success or time_s is None or not optimal_time_s:
        return 0.0
    ot = float(optimal_time_s)
    return SCORE_FAST * ot / min(max(float(time_s), SCORE_FAST * ot), SCORE_SLOW * ot)


def read_suite(suite: str | Path) -> list[dict]:
    """``suite.csv`` of a suite directory as rows with numbers (DataError if missing)."""
    p = Path(suite) / "suite.csv"
    if not p.is_file():
        raise DataError(f"{p}: the suite's table not found (hybridnav worlds generate)")
    with p.open() as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for k, v in r.items():
            try:
                r[k] = float(v) if v not in ("", None) and k not in ("world", "layout", "rejected") else v
            except ValueError:
                pass
    return rows


def _ratio(a, b) -> float | None:
    return None if a is None or not b else float(a) / float(b)


def run_rows(suite: str | Path, runs: str | Path, controllers: list[str],
             outcome: Callable[[dict], str] | None = None) -> list[dict]:
    """One row per controller and world of the suite (RUN_COLUMNS); DataError naming a
    missing run. ``outcome(summary)`` gives the outcome line (a failure's first cause)."""
    worlds = read_suite(suite)
    out = []
    for c in controllers:
        for w in sorted(worlds, key=lambda r: r["world"]):
            p = Path(runs) / c / w["world"] / "summary.json"
            if not p.is_file():
                raise DataError(f"{p}: run not found (hybridnav worlds run ... --out {Path(runs) / c})")
            s = _read_json(p)
            ot = w.get("optimal_time_s") or None
            op = w.get("optimal_path_m") or None
            reached = s.get("time_to_goal_s")
            out.append({
                "controller": c, "world": w["world"], "difficulty": w.get("difficulty"),
                "difficulty_rank": int(w["difficulty_rank"]) if w.get("difficulty_rank") not in (None, "") else None,
                "success": bool(s["success"]), "failure": s.get("failure") or "",
                "failure_causes": " ".join(x["kind"] for x in s.get("failure_causes") or []),
                "contacts": int(s["contacts"]), "contacts_at_fault": int(s["contacts_at_fault"]),
                "contacts_other": int(s["contacts"]) - int(s["contacts_at_fault"]),
                "contacts_by_class": json.dumps(s.get("contacts_by_class") or {}, sort_keys=True),
                "time_to_goal_s": reached, "optimal_time_s": ot,
                "time_ratio": _ratio(reached, ot),
                "path_length_m": s.get("path_length_m"), "optimal_path_m": op,
                "path_ratio": _ratio(s.get("path_length_m"), op) if reached is not None else None,
                "score": score(bool(s["success"]), reached, ot),
                "sim_time_s": s.get("sim_time_s"), "wall_time_s": s.get("wall_time_s"),
                "outcome": outcome(s) if outcome is not None else "",
            })
    return out


def _mean(values) -> float | None:
    v = [float(x) for x in values if x is not None and math.isfinite(float(x))]
    return sum(v) / len(v) if v else None


def leaderboard(rows: list[dict]) -> list[dict]:
    """One row per controller (BOARD_COLUMNS), ordered by score, then success."""
    out = []
    for c in dict.fromkeys(r["controller"] for r in rows):
        mine = [r for r in rows if r["controller"] == c]
        ok = [r for r in mine if r["success"]]
        succ = mean_ci([float(r["success"]) for r in mine])
        sc = mean_ci([r["score"] for r in mine])
        fails: dict[str, int] = {}
        for r in mine:
            if r["failure"]:
                fails[r["failure"]] = fails.get(r["failure"], 0) + 1
        out.append({
            "controller": c, "worlds": len(mine),
            "success": succ["mean"], "success_ci_low": succ["ci_low"], "success_ci_high": succ["ci_high"],
            "contacts_at_fault_per_run": _mean(r["contacts_at_fault"] for r in mine),
            "contacts_other_per_run": _mean(r["contacts_other"] for r in mine),
            "time_ratio": _mean(r["time_ratio"] for r in ok),
            "path_ratio": _mean(r["path_ratio"] for r in ok),
            "score": sc["mean"], "score_ci_low": sc["ci_low"], "score_ci_high": sc["ci_high"],
            "failures": "; ".join(f"{k} {v}" for k, v in sorted(fails.items(), key=lambda kv: (-kv[1], kv[0]))),
            "wall_time_s": sum(float(r["wall_time_s"] or 0.0) for r in mine),
        })
    out.sort(key=lambda r: (-(r["score"] or 0.0), -(r["success"] or 0.0), r["controller"]))
    return out


def _fmt(v) -> Any:
    if isinstance(v, float):
        return "" if not math.isfinite(v) else round(v, 6)
    return "" if v is None else v


def write_csv(rows: list[dict], columns, path: str | Path) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(columns), lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: _fmt(r.get(k)) for k in columns})
    os.replace(tmp, path)


def _read(path: Path, what: str) -> list[dict]:
    if not path.is_file():
        raise DataError(f"{path}: {what} not found (hybridnav worlds leaderboard)")
    with path.open() as f:
        return list(csv.DictReader(f))


def _num(v, scale: float = 1.0, digits: int = 3) -> str:
    try:
        x = float(v)
    except (TypeError, ValueError):
        return "–"
    return f"{x * scale:.{digits}g}" if math.isfinite(x) else "–"


def benchmark_section(bench: str | Path, out: str | Path) -> str:
    """REPORT.md's benchmark section from ``bench`` (leaderboard.csv, runs.csv,
    benchmark.json and the figure benchmark_success.png of ``hybridnav worlds leaderboard``)."""
    bench, out = Path(bench), Path(out)
    board = _read(bench / "leaderboard.csv", "the leaderboard")
    runs = _read(bench / "runs.csv", "the runs' table")
    meta = json.loads((bench / "benchmark.json").read_text()) if (bench / "benchmark.json").is_file() else {}
    n = int(float(board[0]["worlds"])) if board else 0
    L = ["## The benchmark: every controller on generated worlds", "",
         f"{n} worlds generated by `hybridnav worlds generate` (seed {meta.get('suite_seed', '?')}; "
         "hybridnav/experiments/worldgen.py: two to five rooms in a row, an L or a grid, doorways of "
         "85-160 mm, boxes the planner does not know, circling movers, a door that closes with another "
         "way round), each validated (a route for the body with every checkpoint where avoidance falls "
         "silent, with the doors as they end up) and ordered by a difficulty of BARN's metrics and the "
         "rooms' (hybridnav/analysis/world_metrics.py). Each controller runs each world once (noise seed "
         f"{meta.get('noise_seed', '?')}); success needs every checkpoint within 5 mm, a stop at the goal "
         "and no contact at fault. Score: 1_success x 2 OT / clip(T, 2 OT, 8 OT), OT the optimal path at "
         "top speed (hybridnav/analysis/benchmark.py). Success and score: mean [95 % bootstrap interval] "
         "over worlds; time and path against the optimal over the successful runs.", "",
         "| Controller | Success | Score | At fault per run | Other contacts per run | Time / optimal | "
         "Path / optimal | Failures (first cause) |", "|---|---|---|---|---|---|---|---|"]
    for r in board:
        L.append(f"| {r['controller']} | {_num(r['success'], 100)} % [{_num(r['success_ci_low'], 100)}, "
                 f"{_num(r['success_ci_high'], 100)}] | {_num(r['score'])} [{_num(r['score_ci_low'])}, "
                 f"{_num(r['score_ci_high'])}] | {_num(r['contacts_at_fault_per_run'])} | "
                 f"{_num(r['contacts_other_per_run'])} | {_num(r['time_ratio'])} | {_num(r['path_ratio'])} | "
                 f"{r['failures'] or 'none'} |")
    L.append("")
    fig = bench / "benchmark_success.png"
    if fig.is_file():
        L += [f"![success against difficulty]({os.path.relpath(fig, out.parent).replace(os.sep, '/')})", ""]
    lost = [r for r in runs if r["controller"] == "proportional" and r["success"] != "True"]
    if lost:
        L += ["Worlds that defeat the proportional controller (the first cause of each; `hybridnav plot "
              "<runs>/proportional/<world>` draws it):", ""]
        L += [f"- {r['world']} (difficulty rank {r['difficulty_rank']} of {n}): {r['outcome'] or r['failure']}"
              for r in sorted(lost, key=lambda r: r["world"])]
        L.append("")
    return "\n".join(L)
