"""Logging cost before and after a change, from one run: ``hybridnav bench train`` of two
installations, interleaved (before, after, before, after, ...), and the line counts of
their recording packages.

    python benchmarks/perf/logging_before_after.py --before OLD/venv/bin/hybridnav \\
        --after NEW/venv/bin/hybridnav [--rounds 2] [--steps N] [--out FILE.json] \\
        [--also NAME HYBRIDNAV CONFIG ...]

Each installation must be an editable install of a source checkout (``bench`` needs its
``benchmarks/``). Per side it reports the median over all interleaved pairs of every round
of the logging overhead (CPU-time ratio of a logged to an unlogged 10,000-step training
run), the 100,000-step training log's size, and ``wc -l`` of ``hybridnav/recording/*.py``
(and of all its files). Issue 13's bars: overhead <= 8 %, log <= 10 MB, half the lines.
``--steps`` is passed to ``bench train`` (its trial, and so its log, is that long; the pairs
are 10,000 steps at most); ``--also`` adds an installation run with another config (e.g.
one that logs every step), interleaved with the others.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path


def package_dir(hybridnav: str) -> Path:
    """hybridnav/recording of the checkout that ``hybridnav`` (a console script) runs."""
    python = Path(hybridnav).with_name("python")
    out = subprocess.run([str(python), "-c", "import hybridnav.recording as r; print(r.__file__)"],
                         capture_output=True, text=True, check=True, cwd="/").stdout.strip()
    return Path(out).parent


def line_counts(pkg: Path) -> dict[str, int]:
    def lines(files) -> int:
        return sum(len(f.read_text(encoding="utf-8").splitlines()) for f in files)

    files = [f for f in pkg.rglob("*") if f.is_file() and "__pycache__" not in f.parts]
    return {"py": lines(sorted(pkg.glob("*.py"))), "all_files": lines(files)}


def bench(hybridnav: str, steps: int | None = None, config: str | None = None) -> dict:
    extra = ([] if steps is None else ["--steps", str(steps)]) + (
        [] if config is None else ["--config", config])
    proc = subprocess.run([hybridnav, "bench", "train", "--json", *extra], capture_output=True,
                          text=True, cwd=package_dir(hybridnav).parents[1])
    if proc.returncode != 0:
        sys.exit(f"{hybridnav} bench train failed:\n{proc.stderr}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--before", required=True, help="hybridnav console script of the old code")
    p.add_argument("--after", required=True, help="hybridnav console script of the new code")
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--steps", type=int, default=None, help="bench train --steps (default the config's)")
    p.add_argument("--also", nargs=3, action="append", default=[],
                   metavar=("NAME", "HYBRIDNAV", "CONFIG"), help="another side: NAME, its "
                   "hybridnav console script and the config it runs with")
    p.add_argument("--out", default=None, help="also write the figures as JSON here")
    a = p.parse_args(argv)
    sides = {"before": (a.before, None), "after": (a.after, None),
             **{name: (cmd, str(Path(cfg).resolve())) for name, cmd, cfg in a.also}}
    runs: dict[str, list[dict]] = {side: [] for side in sides}
    for r in range(a.rounds):
        for side, (cmd, cfg) in sides.items():
            res = bench(cmd, a.steps, cfg)
            runs[side].append(res)
            print(f"round {r + 1} {side}: overhead {100 * res['logging_overhead']:.1f} % (pairs "
                  + ", ".join(f"{100 * x:.1f}" for x in res["logging_overhead_pairs"])
                  + f"; fastest runs {100 * res.get('logging_overhead_fastest', float('nan')):.1f} %"
                  + f"), log {res['log_mb']:.2f} MB, train {res['train_s']:.1f} s", flush=True)
    out = {}
    for side, rs in runs.items():
        pairs = [x for res in rs for x in res["logging_overhead_pairs"]]
        out[side] = {"logging_overhead_median": statistics.median(pairs), "pairs": pairs,
                     "fastest_runs": [res.get("logging_overhead_fastest") for res in rs],
                     "log_mb": [res["log_mb"] for res in rs],
                     "steps": rs[0]["steps"], "pair_steps": rs[0]["pair_steps"],
                     "lines": line_counts(package_dir(sides[side][0]))}
    for side, o in out.items():
        print(f"{side}: logging overhead {100 * o['logging_overhead_median']:.1f} % (median of "
              f"{len(o['pairs'])} interleaved pairs of {o['pair_steps']:,}-step runs), "
              f"{o['steps']:,}-step log {min(o['log_mb']):.2f} MB, recording package "
              f"{o['lines']['py']} lines of Python ({o['lines']['all_files']} in all its files)")
    if a.out:
        Path(a.out).write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
