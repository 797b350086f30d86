"""Issue 19's figures before and after, from one run: the old revision's code and this
checkout's, run alternately (before, after, after, before, ...) in fresh processes, and the
ratio of each figure.

    python benchmarks/perf/speed_before_after.py [--before REV] [--repeats 3] [--steps 20000]
        [--trial] [--check-bytes] [--out FILE.json]

The old revision (default 4d9d10b, the last commit before issue 19) is exported with
``git archive`` into a temporary directory and run with ``PYTHONPATH`` pointing at it, with
this interpreter (it needs nothing that this checkout does not). Figures, each the best of
``--repeats`` runs per side (the machine is shared: the best run is the least disturbed):

- ``train_step_us``: CPU time of a training step, logged as the DAG logs it
  (``training.log_every`` of configs/paper.yaml), in-process after a 200-step warm-up,
  over ``--steps`` steps; ``train_step_unlogged_us`` the same without the log;
- ``eval_job_s``: wall and CPU time of ``hybridnav evaluate`` of a 100,000-step trial's 11
  snapshots (50 targets each) with their MCAP logs, as the DAG's evaluate job runs it, and
  ``eval_log_share``, the share of that job's CPU time its logs cost (against
  ``--no-mcap``). The snapshots come from this checkout (their bytes are the old code's:
  ``--check-bytes``);
- ``ekm_step_us`` and ``sim_ratio``: ``hybridnav bench ekm`` and ``hybridnav bench sim``;
- with ``--trial``: ``trial_s``, a whole ``hybridnav train`` of 100,000 steps with its log
  (one run per side).

``--check-bytes`` first trains both sides for 3000 steps (logged) with the same config, the
old revision's configs/ci_small.yaml, and tests one snapshot (this side with ``--full-log``,
as the old code logged), and compares the snapshots, the test table and the decoded MCAP
messages byte for byte (a snapshot: its arrays' bytes, and its header on the old header's
keys: the header records the resolved config, which has gained sections since, such as
``holdout``, with defaults that change no number).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
BEFORE = "4d9d10b"

TRAIN_STEP = """
import json, sys, time, dataclasses, tempfile
from pathlib import Path
from hybridnav.experiments import protocols
from hybridnav.experiments.config import load_experiment
from hybridnav.experiments.logging import training_logger_factory
cfg_path, steps, logged = sys.argv[1], int(sys.argv[2]), sys.argv[3] == "1"
cfg = load_experiment(cfg_path)
def sized(n):
    return dataclasses.replace(cfg, training=dataclasses.replace(cfg.training, steps=n, snapshot_every=n))
with tempfile.TemporaryDirectory() as tmp:
    protocols.train(sized(200), "indirect", 0, tmp, show_progress=False)  # warm-up
    f = training_logger_factory(Path(tmp) / "t.mcap", sized(steps), "indirect", 0) if logged else None
    c = time.process_time()
    protocols.train(sized(steps), "indirect", 0, tmp, show_progress=False, logger_factory=f)
    print(json.dumps({"us": 1e6 * (time.process_time() - c) / steps}))
"""


def export(rev: str, dest: Path) -> Path:
    """The tree of ``rev`` of this repository, unpacked in ``dest``."""
    dest.mkdir(parents=True)
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], capture_output=True,
                             check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive, check=True)
    return dest


def run(tree: Path, args: list[str], *, module: bool = True) -> tuple[str, float, float]:
    """Run ``python -m hybridnav ARGS`` (or ``python -c ARGS[0] ARGS[1:]``) on ``tree``'s
    code; returns (stdout, wall s, CPU s of the child)."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    cmd = [sys.executable, "-m", "hybridnav", *args] if module else [sys.executable, "-c", *args]
    r0, t0 = resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter()
    proc = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True)
    wall, r1 = time.perf_counter() - t0, resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        sys.exit(f"{' '.join(cmd[:4])} ... failed on {tree}:\n{proc.stderr[-3000:]}")
    return proc.stdout, wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def last_json(out: str) -> dict:
    return json.loads(out.strip().splitlines()[-1])


def check_bytes(trees: dict[str, Path], tmp: Path) -> dict:
    """Both sides train 3000 steps and test the last snapshot, with the same config (the old
    revision's configs/ci_small.yaml and its robot and world files: the configs have changed
    since, by choice), and the test's full log on this side (`--full-log`: the old code
    logged every module; obstacle-free tests now log the target-reaching ticks only): are
    the snapshots, the test table and the logs' messages the same bytes?"""
    from mcap.reader import make_reader

    out = {}
    cfg = str(trees["before"] / "configs" / "ci_small.yaml")
    for side, tree in trees.items():
        d = tmp / f"bytes_{side}"
        run(tree, ["train", "--config", cfg, "--method", "indirect", "--seed", "0", "--out",
                   str(d / "train")])
        run(tree, ["evaluate", "--config", cfg, "--snapshot", str(d / "train" / "snap_003000.npz"),
                   "--out", str(d / "eval.parquet"), "--mcap", str(d / "eval.mcap")]
            + (["--full-log"] if side == "after" else []))
        out[side] = d

    def messages(path: Path) -> list:
        with open(path, "rb") as f:
            return [(c.topic, m.log_time, m.data) for _, c, m in make_reader(f).iter_messages()]

    def snapshot(path: Path, keys_of: dict | None = None) -> dict:
        """A snapshot's arrays as bytes, its JSON header as data; with ``keys_of``, the
        header's config only on the keys of that header (a config section added since,
        e.g. ``holdout``, is recorded with its defaults and changes no number)."""
        z = np.load(path)
        arrays = {k: (z[k].dtype.str, z[k].shape, z[k].tobytes()) for k in z.files if k != "header"}
        header = json.loads(z["header"].tobytes()) if "header" in z.files else {}
        if keys_of is not None:
            header = _restrict(header, keys_of)
        return {"arrays": arrays, "header": header}

    a, b = out["before"], out["after"]
    files = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    same = {}
    for rel in files:
        if rel.suffix == ".mcap":
            same[str(rel)] = messages(a / rel) == messages(b / rel)
        elif rel.suffix == ".npz":
            before = snapshot(a / rel)
            same[str(rel)] = before == snapshot(b / rel, keys_of=before["header"])
        else:
            same[str(rel)] = (a / rel).read_bytes() == (b / rel).read_bytes()
    return same


def _restrict(d, like):
    """``d`` with only the keys that ``like`` has, at every depth of nested mappings."""
    if not isinstance(d, dict) or not isinstance(like, dict):
        return d
    return {k: _restrict(v, like[k]) for k, v in d.items() if k in like}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--before", default=BEFORE, help=f"the old revision (default {BEFORE})")
    p.add_argument("--repeats", type=int, default=3, help="runs per side and figure (best kept)")
    p.add_argument("--steps", type=int, default=20000, help="training steps per step-time run")
    p.add_argument("--trial", action="store_true", help="also a whole 100,000-step trial per side")
    p.add_argument("--check-bytes", action="store_true", help="compare both sides' outputs first")
    p.add_argument("--out", default=None, help="also write the figures as JSON here")
    a = p.parse_args(argv)
    load = lambda: os.getloadavg()[0]  # noqa: E731
    res: dict = {"before_rev": a.before, "after_rev": subprocess.run(
        ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
        text=True).stdout.strip(), "load_start": load()}
    with tempfile.TemporaryDirectory(prefix="speed_ba_") as tmp_s:
        tmp = Path(tmp_s)
        trees = {"before": export(a.before, tmp / "before"), "after": ROOT}
        if a.check_bytes:
            res["same_bytes"] = check_bytes(trees, tmp)
            print("same bytes:", res["same_bytes"], flush=True)
        # the 11 snapshots of a paper-scale trial, for the evaluation job
        snaps = tmp / "snaps"
        run(ROOT, ["train", "--config", str(ROOT / "configs" / "paper.yaml"), "--method",
                   "indirect", "--seed", "0", "--out", str(snaps), "--no-mcap"])
        snap_files = [str(s) for s in sorted(snaps.glob("snap_*.npz"))]
        best: dict[str, dict[str, float]] = {"before": {}, "after": {}}

        def keep(side, name, value):
            best[side][name] = min(value, best[side].get(name, float("inf")))

        for r in range(a.repeats):
            for side in (("before", "after") if r % 2 == 0 else ("after", "before")):
                tree = trees[side]
                cfg = str(tree / "configs" / "paper.yaml")
                for logged, name in ((True, "train_step_us"), (False, "train_step_unlogged_us")):
                    out, _, _ = run(tree, [TRAIN_STEP, cfg, str(a.steps), "1" if logged else "0"],
                                    module=False)
                    keep(side, name, last_json(out)["us"])
                ev = ["evaluate", "--config", cfg, "--snapshot", *snap_files, "--out",
                      str(tmp / f"ev_{side}" / "step{step}.parquet")]
                _, wall, cpu = run(tree, [*ev, "--mcap", str(tmp / f"ev_{side}" / "step{step}.mcap")])
                _, _, cpu_nolog = run(tree, [*ev, "--no-mcap"])
                keep(side, "eval_job_s", wall)
                keep(side, "eval_job_cpu_s", cpu)
                keep(side, "eval_job_cpu_nolog_s", cpu_nolog)
                ekm = last_json(run(tree, ["bench", "ekm", "--json"])[0])
                keep(side, "ekm_step_us", ekm["us_per_step"])
                sim = last_json(run(tree, ["bench", "sim", "--json"])[0])
                best[side]["sim_ratio"] = max(sim["ratio"], best[side].get("sim_ratio", 0.0))
                best[side]["sim_rtf"] = max(sim["rtf"], best[side].get("sim_rtf", 0.0))
                print(f"round {r + 1} {side}: " + ", ".join(
                    f"{k} {v:.3g}" for k, v in best[side].items()), flush=True)
        for side in best:
            b = best[side]
            b["eval_log_share"] = 1.0 - b["eval_job_cpu_nolog_s"] / b["eval_job_cpu_s"]
        if a.trial:
            for side in ("before", "after"):
                tree = trees[side]
                _, wall, cpu = run(tree, ["train", "--config", str(tree / "configs" / "paper.yaml"),
                                          "--method", "indirect", "--seed", "0", "--out",
                                          str(tmp / f"trial_{side}")])
                best[side]["trial_s"], best[side]["trial_cpu_s"] = wall, cpu
    res.update(best)
    res["load_end"] = load()
    res["ratio"] = {k: res["before"][k] / v for k, v in res["after"].items() if v}
    print(f"\nbefore {a.before}, after {res['after_rev']}; load average {res['load_start']:.1f} "
          f"at the start, {res['load_end']:.1f} at the end; best of {a.repeats} runs a side")
    print(f"{'figure':28s} {'before':>10s} {'after':>10s} {'before/after':>13s}")
    for k in res["after"]:
        print(f"{k:28s} {res['before'][k]:10.3g} {res['after'][k]:10.3g} {res['ratio'][k]:13.2f}")
    if a.out:
        Path(a.out).write_text(json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
