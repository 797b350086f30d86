"""Bad input everywhere a user can give it, through the real CLI (issue 7, item 3).

Every case runs ``python -m hybridnav ...`` (a real process, forked from one that has
imported the package once: tests/forked_cli.py) and must end with a non-zero exit, exactly one
non-empty stderr line (``hybridnav: error: ...``, naming the file, key or argument), no
traceback, and an untouched pre-existing file at the output path.

The robot and world file loaders have their own, finer corpus in ``tests/test_config.py``
(loader level); here each kind of input reaches the command that a user would run with it:
experiment configs (train, evaluate), world files (scenario), CLI arguments, snapshots,
MCAP logs (inspect), evaluation tables (aggregate) and metrics (check).

PyBullet prints its ``pybullet build time: ...`` banner on import, to stderr on this
build; that line is not ours and is ignored.
"""

from __future__ import annotations

import copy
import subprocess
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import forked_cli
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
SENTINEL = b"pre-existing result: must survive a failed command\n"


def base_config() -> dict:
    """configs/ci_small.yaml, shrunk (1 seed, 20 steps, 2 targets), paths made absolute."""
    c = yaml.safe_load((CONFIGS / "ci_small.yaml").read_text())
    for k in ("robot", "train_world", "scenario_world"):
        c[k] = str(CONFIGS / c[k])
    c["seeds"] = [0]
    c["methods"] = ["indirect"]
    c["training"].update(steps=20, snapshot_every=10)
    c["test"].update(n_targets=2, step_cap=5)
    return c


@dataclass
class Fixture:
    dir: Path
    config: Path  # a good config
    snapshot: Path  # a good snapshot (trained 20 steps)
    mcap: Path  # a good, complete MCAP log


@pytest.fixture(scope="module")
def fx(tmp_path_factory) -> Fixture:
    d = tmp_path_factory.mktemp("bad_input")
    cfg = d / "good.yaml"
    cfg.write_text(yaml.safe_dump(base_config(), sort_keys=False))
    r = run_cli(["train", "--config", str(cfg), "--method", "indirect", "--seed", "0",
                 "--out", str(d / "train")], d)
    assert r.returncode == 0, r.stderr
    snap = d / "train" / "snap_000020.npz"
    r = run_cli(["evaluate", "--config", str(cfg), "--snapshot", str(snap),
                 "--out", str(d / "ev.parquet"), "--mcap", str(d / "ev.mcap")], d)
    assert r.returncode == 0, r.stderr
    return Fixture(d, cfg, snap, d / "ev.mcap")


# ------------------------------------------------------------------ building bad inputs


def write_config(tmp: Path, mutate: Callable[[dict], None] | str, name: str = "bad.yaml") -> Path:
    """A config file: the base config changed by ``mutate(dict)``, or raw YAML text."""
    p = tmp / name
    if isinstance(mutate, str):
        p.write_text(mutate)
    else:
        c = copy.deepcopy(base_config())
        mutate(c)
        p.write_text(yaml.safe_dump(c, sort_keys=False))
    return p


def write_world(tmp: Path, text: str, name: str = "world.yaml") -> Path:
    p = tmp / name
    p.write_text(text)
    return p


def truncate(src: Path, dst: Path, keep: float) -> Path:
    data = src.read_bytes()
    dst.write_bytes(data[: int(len(data) * keep)])
    return dst


ROOM = """\
name: room
bounds: [-0.5, -0.5, 0.5, 0.5]
walls:
  - {name: w, from: [-0.2, 0.0], to: [0.2, 0.0]}
start: {xy: [-0.3, -0.3], heading_deg: 0.0}
time_limit_s: 10.0
"""


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def set_(path: str, value):
    """mutate(c): c[a][b]... = value for path 'a.b...'."""

    def f(c: dict) -> None:
        *head, last = path.split(".")
        node = c
        for k in head:
            node = node[k]
        node[last] = value

    return f


# A case: (tmp, fx) -> (argv, output path, words the error line must contain).
Case = Callable[[Path, Fixture], tuple[list[str], Path, list[str]]]


def evaluate_with(mutate, words) -> Case:
    def case(tmp, fx):
        cfg = write_config(tmp, mutate)
        out = tmp / "out.parquet"
        return (["evaluate", "--config", str(cfg), "--snapshot", str(fx.snapshot), "--out", str(out)],
                out, [str(cfg), *words])

    return case


def train_with(mutate, words) -> Case:
    def case(tmp, fx):
        cfg = write_config(tmp, mutate)
        out = tmp / "train" / "snap_000000.npz"
        return (["train", "--config", str(cfg), "--method", "indirect", "--seed", "0",
                 "--out", str(out.parent)], out, [str(cfg), *words])

    return case


def scenario_world(text, words, name="custom", extra=()) -> Case:
    def case(tmp, fx):
        w = write_world(tmp, text)
        out = tmp / "scen" / "summary.json"
        return (["scenario", name, "--config", str(fx.config), "--model", str(fx.snapshot),
                 "--world", str(w), "--out", str(out.parent), *extra], out, words)

    return case


def cli(argv_of: Callable[[Path, Fixture], list[str]], out_name: str, words) -> Case:
    """A plain CLI case; ``{out}`` in the argv is the output path."""

    def case(tmp, fx):
        out = tmp / out_name
        argv = [a.replace("{out}", str(out)).replace("{outdir}", str(out.parent))
                for a in argv_of(tmp, fx)]
        return argv, out, words

    return case


def train_world_config(world_text: str, words) -> Case:
    """A config whose training world is bad: train must name the world file."""

    def case(tmp, fx):
        w = write_world(tmp, world_text, "train_world.yaml")
        cfg = write_config(tmp, set_("train_world", str(w)))
        out = tmp / "train" / "snap_000000.npz"
        return (["train", "--config", str(cfg), "--method", "indirect", "--seed", "0",
                 "--out", str(out.parent)], out, [str(w), *words])

    return case


def corrupt_parquet_tree(tmp: Path, fx: Fixture) -> list[str]:
    p = tmp / "eval" / "indirect" / "seed0" / "step0.parquet"
    p.parent.mkdir(parents=True)
    p.write_bytes(b"PAR1" + b"\x00garbage" * 50)
    return ["aggregate", "--config", str(fx.config), "--evals", str(tmp / "eval"),
            "--train", str(fx.snapshot.parent.parent), "--scenarios", str(tmp / "none"),
            "--out", "{outdir}"]


CASES: dict[str, Case] = {
    # ---- experiment configs
    "config: unknown top-level key": evaluate_with(set_("trainig", {"steps": 5}), ["trainig", "unknown key"]),
    "config: unknown nested key": evaluate_with(set_("training.stepz", 5), ["training.stepz", "unknown key"]),
    "config: wrong type": evaluate_with(set_("training.steps", "many"), ["training.steps", "expected an integer"]),
    "config: wrong type (list)": evaluate_with(set_("seeds", "zero"), ["seeds"]),
    "config: negative training steps": train_with(set_("training.steps", -5), ["training.steps", "out of range"]),
    "config: negative lattice size": evaluate_with(set_("ekm.rows", -3), ["ekm.rows", "out of range"]),
    "config: zero test targets": evaluate_with(set_("test.n_targets", 0), ["test.n_targets", "out of range"]),
    "config: NaN beta": evaluate_with(set_("architecture.beta", float("nan")), ["architecture.beta", "finite"]),
    "config: NaN in a list": evaluate_with(set_("epsilons_m", [0.01, float("nan")]), ["epsilons_m", "finite"]),
    "config: infinite period": evaluate_with(set_("architecture.avoidance_period_s", float("inf")),
                                             ["architecture.avoidance_period_s", "finite"]),
    "config: empty list of seeds": train_with(set_("seeds", []), ["seeds"]),
    "config: empty list of epsilons": evaluate_with(set_("epsilons_m", []), ["epsilons_m"]),
    "config: duplicate seeds": train_with(set_("seeds", [0, 0]), ["seeds", "distinct"]),
    "config: unknown method": train_with(set_("methods", ["telepathy"]), ["methods", "telepathy"]),
    "config: missing robot file": evaluate_with(set_("robot", "robots/nope.yaml"), ["robots/nope.yaml", "not found"]),
    "config: snapshot_every > steps": train_with(set_("training.snapshot_every", 50),
                                                 ["training.snapshot_every", "exceeds"]),
    "config: beta above 1": evaluate_with(set_("architecture.beta", 1.5), ["architecture.beta", "out of range"]),
    "config: beta zero": evaluate_with(set_("architecture.beta", 0.0), ["architecture.beta", "> 0"]),
    "config: period not a whole number of physics steps": evaluate_with(
        set_("architecture.target_reaching_period_s", 1.0), ["target_reaching_period_s", "physics steps"]),
    "config: not YAML": evaluate_with("seeds: [0, 1\n", ["not valid YAML"]),
    "config: top-level list": evaluate_with("- seeds\n- methods\n", ["mapping"]),
    "config: file missing": cli(lambda tmp, fx: ["evaluate", "--config", str(tmp / "nope.yaml"),
                                                 "--snapshot", str(fx.snapshot), "--out", "{out}"],
                                "out.parquet", ["nope.yaml", "not found"]),
    "config: bad training world": train_world_config(
        "name: t\nbounds: [-1, -1, 1, 1]\nwalls: [{name: w, from: [0.2, 0.2], to: [0.2, 0.2]}]\n",
        ["walls[0]", "zero length"]),
    # ---- world files, through `hybridnav scenario`
    "world: zero-length wall": scenario_world(
        ROOM.replace("to: [0.2, 0.0]", "to: [-0.2, 0.0]") + "goal: [0.3, 0.3]\n", ["walls[0]", "zero length"]),
    "world: start overlapping a wall": scenario_world(
        ROOM.replace("[-0.3, -0.3]", "[0.0, 0.0]") + "goal: [0.3, 0.3]\n", ["start", "'w'"]),
    "world: start inside a box": scenario_world(
        ROOM + "goal: [0.3, 0.3]\nboxes: [{name: crate, center: [-0.3, -0.3], size: [0.1, 0.1]}]\n",
        ["start", "inside obstacle 'crate'"]),
    "world: goal outside the world": scenario_world(ROOM + "goal: [2.0, 0.3]\n", ["goal", "outside"]),
    "world: goal unreachable (walled in)": scenario_world(
        ROOM + "goal: [0.3, 0.3]\nboxes:\n"
        "  - {name: n, center: [0.3, 0.4], size: [0.2, 0.02]}\n"
        "  - {name: s, center: [0.3, 0.2], size: [0.2, 0.02]}\n"
        "  - {name: e, center: [0.4, 0.3], size: [0.02, 0.2]}\n"
        "  - {name: o, center: [0.2, 0.3], size: [0.02, 0.2]}\n",
        ["goal", "unreachable"]),
    "world: door naming a missing wall": scenario_world(
        ROOM + "goal: [0.3, 0.3]\ndoors: [{name: d, wall: nope, from: [0, 0], to: [0.1, 0]}]\n",
        ["doors", "'nope'", "does not exist"]),
    "world: no goal": scenario_world(ROOM, ["no goal"]),
    "world: negative time limit": scenario_world(ROOM.replace("10.0", "-1.0") + "goal: [0.3, 0.3]\n",
                                                 ["time_limit_s"]),
    "world: file missing": cli(lambda tmp, fx: ["scenario", "custom", "--config", str(fx.config),
                                                "--model", str(fx.snapshot), "--world", str(tmp / "nope.yaml"),
                                                "--out", "{outdir}"],
                               "scen/summary.json", ["nope.yaml", "not found"]),
    # ---- CLI arguments
    "arg: missing snapshot": cli(lambda tmp, fx: ["evaluate", "--config", str(fx.config), "--snapshot",
                                                  str(tmp / "snap_999.npz"), "--out", "{out}"],
                                 "out.parquet", ["snap_999.npz", "snapshot not found"]),
    "arg: controller without :NAME": cli(lambda tmp, fx: ["evaluate", "--config", str(fx.config),
                                                          "--controller", "examples", "--out", "{out}"],
                                         "out.parquet", ["--controller", "FILE.py:NAME"]),
    "arg: controller file missing": cli(lambda tmp, fx: ["scenario", "static_obstacle", "--config",
                                                         str(fx.config), "--controller",
                                                         str(tmp / "mine.py") + ":Mine", "--out", "{outdir}"],
                                        "scen/summary.json", ["mine.py", "not found"]),
    "arg: controller name missing": cli(lambda tmp, fx: ["evaluate", "--config", str(fx.config), "--controller",
                                                         str(ROOT / "examples" / "proportional_controller.py")
                                                         + ":Nope", "--out", "{out}"],
                                        "out.parquet", ["has no 'Nope'"]),
    "arg: controller module fails": cli(lambda tmp, fx: ["evaluate", "--config", str(fx.config), "--controller",
                                                         str(_write(tmp / "broken.py", "1 / 0\n")) + ":X",
                                                         "--out", "{out}"],
                                        "out.parquet", ["broken.py", "ZeroDivisionError"]),
    "arg: controller exits on import": cli(lambda tmp, fx: ["evaluate", "--config", str(fx.config), "--controller",
                                                            str(_write(tmp / "quits.py", "raise SystemExit(0)\n"))
                                                            + ":X", "--out", "{out}"],
                                           "out.parquet", ["quits.py", "SystemExit"]),
    "arg: controller returns nonsense": cli(lambda tmp, fx: ["evaluate", "--config", str(fx.config), "--controller",
                                                             str(_write(tmp / "none.py", "class N:\n    def control"
                                                                        "(self, a, d):\n        return None\n"))
                                                             + ":N", "--out", "{out}"],
                                            "out.parquet", ["control(0.3, 0.1) must return"]),
    "arg: controller without control()": cli(lambda tmp, fx: ["evaluate", "--config", str(fx.config),
                                                              "--controller", "collections:OrderedDict",
                                                              "--out", "{out}"],
                                             "out.parquet", ["OrderedDict gives no object", "control(alpha, d)"]),
    "arg: snapshot and controller both": cli(lambda tmp, fx: ["evaluate", "--config", str(fx.config),
                                                              "--snapshot", str(fx.snapshot), "--controller",
                                                              "collections:OrderedDict", "--out", "{out}"],
                                             "out.parquet", ["--controller", "not allowed"]),
    "arg: wrong method": cli(lambda tmp, fx: ["train", "--config", str(fx.config), "--method", "telepathy",
                                              "--seed", "0", "--out", "{outdir}"],
                             "train/snap_000000.npz", ["--method", "telepathy"]),
    "arg: missing required --out": cli(lambda tmp, fx: ["evaluate", "--config", str(fx.config),
                                                        "--snapshot", str(fx.snapshot)],
                                       "out.parquet", ["--out"]),
    "arg: seed not a number": cli(lambda tmp, fx: ["train", "--config", str(fx.config), "--method", "indirect",
                                                   "--seed", "one", "--out", "{outdir}"],
                                  "train/snap_000000.npz", ["--seed", "'one'"]),
    "arg: negative seed (train)": cli(lambda tmp, fx: ["train", "--config", str(fx.config), "--method",
                                                       "indirect", "--seed", "-1", "--out", "{outdir}"],
                                      "train/snap_000000.npz", ["--seed", "-1"]),
    "arg: zero steps (train)": cli(lambda tmp, fx: ["train", "--config", str(fx.config), "--method",
                                                    "indirect", "--seed", "0", "--steps", "0", "--out", "{outdir}"],
                                   "train/snap_000000.npz", ["--steps", "0"]),
    "arg: zero pairs (bench train)": cli(lambda tmp, fx: ["bench", "train", "--config", str(fx.config),
                                                          "--pairs", "0"],
                                         "bench/out.json", ["--pairs", "0"]),
    "arg: negative seed (scenario)": cli(lambda tmp, fx: ["scenario", "static_obstacle", "--config", str(fx.config),
                                                          "--model", str(fx.snapshot), "--seed", "-3",
                                                          "--out", "{outdir}"],
                                         "scen/summary.json", ["--seed", "-3"]),
    "arg: negative variants": cli(lambda tmp, fx: ["scenario", "static_obstacle", "--config", str(fx.config),
                                                   "--model", str(fx.snapshot), "--variants", "-1",
                                                   "--out", "{outdir}"],
                                  "scen/variants.json", ["--variants", "-1"]),
    "arg: --with-variants with --variants": cli(
        lambda tmp, fx: ["scenario", "static_obstacle", "--config", str(fx.config), "--model", str(fx.snapshot),
                         "--variants", "2", "--with-variants", "2", "--out", "{outdir}"],
        "scen/variants.json", ["--with-variants", "--variants"]),
    "arg: negative --with-variants": cli(
        lambda tmp, fx: ["scenario", "static_obstacle", "--config", str(fx.config), "--model", str(fx.snapshot),
                         "--with-variants", "-1", "--out", "{outdir}"],
        "scen/summary.json", ["--with-variants", "-1"]),
    "arg: unknown scenario": cli(lambda tmp, fx: ["scenario", "flying_obstacle", "--config", str(fx.config),
                                                  "--model", str(fx.snapshot), "--out", "{outdir}"],
                                 "scen/summary.json", ["'flying_obstacle'", "static_obstacle"]),
    "arg: custom scenario without --world": cli(lambda tmp, fx: ["scenario", "custom", "--config", str(fx.config),
                                                                 "--model", str(fx.snapshot), "--out", "{outdir}"],
                                                "scen/summary.json", ["--world"]),
    "arg: --out not .parquet": cli(lambda tmp, fx: ["evaluate", "--config", str(fx.config), "--snapshot",
                                                    str(fx.snapshot), "--out", "{out}"],
                                   "out.csv", ["--out", "out.csv", ".parquet"]),
    "arg: several snapshots, --out without {step}": cli(
        lambda tmp, fx: ["evaluate", "--config", str(fx.config), "--snapshot", str(fx.snapshot),
                         str(fx.snapshot), "--out", "{out}"],
        "out.parquet", ["--out", "{step}", "several snapshots"]),
    "arg: --holdout-out with another set": cli(
        lambda tmp, fx: ["evaluate", "--config", str(fx.config), "--snapshot", str(fx.snapshot),
                         "--set", "validation", "--out", "{out}", "--holdout-out", str(tmp / "h.parquet")],
        "out.parquet", ["--holdout-out", "--set test"]),
    "arg: --holdout-out not .parquet": cli(
        lambda tmp, fx: ["evaluate", "--config", str(fx.config), "--snapshot", str(fx.snapshot),
                         "--out", "{out}", "--holdout-out", str(tmp / "h.csv")],
        "out.parquet", ["--holdout-out", "h.csv", ".parquet"]),
    "arg: --holdout-out is --out": cli(
        lambda tmp, fx: ["evaluate", "--config", str(fx.config), "--snapshot", str(fx.snapshot),
                         "--out", "{out}", "--holdout-out", "{out}"],
        "out.parquet", ["--holdout-out", "overwrite"]),
    "arg: --test-out not .parquet": cli(
        lambda tmp, fx: ["train", "--config", str(fx.config), "--method", "indirect", "--seed", "0",
                         "--out", "{outdir}", "--test-out", str(tmp / "t.csv")],
        "train/snap_000000.npz", ["--test-out", "t.csv", ".parquet"]),
    "arg: unknown figure": cli(lambda tmp, fx: ["figures", "--config", str(fx.config), "--only", "12",
                                                "--out", "{outdir}"],
                               "figs/fig1.png", ["--only", "12"]),
    "arg: unknown command": cli(lambda tmp, fx: ["trian"], "out.txt", ["trian"]),
    # ---- snapshots
    "snapshot: truncated (evaluate)": cli(
        lambda tmp, fx: ["evaluate", "--config", str(fx.config), "--snapshot",
                         str(truncate(fx.snapshot, tmp / "snap_000020.npz", 0.5)), "--out", "{out}"],
        "out.parquet", ["snap_000020.npz"]),
    "snapshot: truncated (scenario)": cli(
        lambda tmp, fx: ["scenario", "static_obstacle", "--config", str(fx.config), "--model",
                         str(truncate(fx.snapshot, tmp / "snap_000020.npz", 0.9)), "--out", "{outdir}"],
        "scen/summary.json", ["snap_000020.npz"]),
    "snapshot: not a snapshot": cli(
        lambda tmp, fx: ["evaluate", "--config", str(fx.config), "--snapshot", str(fx.config),
                         "--out", "{out}"], "out.parquet", ["good.yaml"]),
    "snapshot: empty file": cli(
        lambda tmp, fx: ["evaluate", "--config", str(fx.config), "--snapshot",
                         str(truncate(fx.snapshot, tmp / "empty.npz", 0.0)), "--out", "{out}"],
        "out.parquet", ["empty.npz"]),
    # ---- MCAP logs, through `hybridnav inspect`
    "mcap: missing file": cli(lambda tmp, fx: ["inspect", str(tmp / "nope.mcap"), "--topic", "/tf",
                                               "--csv", "{out}"], "tf.csv", ["nope.mcap"]),
    "mcap: not an MCAP file": cli(lambda tmp, fx: ["inspect", str(fx.config), "--topic", "/tf",
                                                   "--csv", "{out}"], "tf.csv", ["good.yaml", "not an MCAP"]),
    "mcap: cut inside the header": cli(
        lambda tmp, fx: ["inspect", str(truncate(fx.mcap, tmp / "cut.mcap", 0.0001)), "--topic", "/tf",
                         "--csv", "{out}"], "tf.csv", ["cut.mcap"]),
    "mcap: truncated, --strict": cli(
        lambda tmp, fx: ["inspect", str(truncate(fx.mcap, tmp / "cut.mcap", 0.6)), "--strict",
                         "--topic", "/tf", "--csv", "{out}"], "tf.csv", ["cut.mcap", "truncated"]),
    "mcap: unknown topic": cli(lambda tmp, fx: ["inspect", str(fx.mcap), "--topic", "/nope", "--csv", "{out}"],
                               "tf.csv", ["/nope"]),
    # ---- tables and metrics
    "parquet: corrupt evaluation (aggregate)": cli(corrupt_parquet_tree, "agg/metrics.json",
                                                   ["step0.parquet", "parquet"]),
    "json: corrupt metrics (check)": cli(
        lambda tmp, fx: (tmp.joinpath("metrics.json").write_text('{"methods": {'),
                         ["check", "--metrics", str(tmp / "metrics.json"), "--write", "{out}"])[1],
        "check.json", ["metrics.json"]),
}


def run_cli(argv: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return forked_cli.run(argv, cwd, timeout=120)


def error_lines(stderr: str) -> list[str]:
    return [ln for ln in stderr.splitlines()
            if ln.strip() and not ln.startswith("pybullet build time")]


def test_corpus_size():
    assert len(CASES) >= 25


@pytest.mark.parametrize("name", list(CASES))
def test_bad_input(tmp_path, fx, name):
    argv, out, words = CASES[name](tmp_path, fx)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(SENTINEL)
    before = sorted(p.name for p in out.parent.iterdir())
    p = run_cli(argv, tmp_path)
    lines = error_lines(p.stderr)
    assert p.returncode != 0, f"exit 0\nstdout: {p.stdout[-2000:]}\nstderr: {p.stderr[-2000:]}"
    assert "Traceback" not in p.stderr, p.stderr[-4000:]
    assert len(lines) == 1, p.stderr[-4000:]
    line = lines[0]
    assert line.startswith("hybridnav: error: "), line
    for w in words:
        assert w in line, (w, line)
    assert out.read_bytes() == SENTINEL, "the existing output was overwritten"
    after = sorted(p.name for p in out.parent.iterdir())
    assert after == before, f"files appeared in the output directory: {set(after) - set(before)}"
