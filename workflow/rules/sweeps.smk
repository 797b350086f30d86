# `snakemake -j2 sweeps`: the sweeps file (config key `sweeps`, default configs/sweeps.yaml
# beside the config) lists one-parameter sweeps of the experiment in use. Every point is a
# config (results/sweeps/points/<id>/config.yaml, written by `hybridnav sweep config`),
# trained and tested for every seed and method of the sweeps file; each sweep then gets
# its table, summary and figure in results/sweeps/ and its section in REPORT.md. Points
# that equal the experiment are the one shared point `base` (hybridnav/experiments/sweeps.py).

import json
import re
import shlex

from snakemake.exceptions import WorkflowError

from hybridnav.experiments import sweeps as _sweeps

SW = f"{RESULTS}/sweeps"
SWEEPS_FILE = os.path.relpath(_resolved(str(config.get("sweeps", "sweeps.yaml"))))
SWEEP_CFG = None
SWEEP_POINTS = {}  # sweep -> [(value, point id, own overrides)]
POINT_SETS = {}  # point id -> every override of the point (the file's overrides, then its own)
SWEEP_ERROR = None
try:
    SWEEP_CFG = _sweeps.load_sweeps(SWEEPS_FILE)
except Exception as _e:  # only `snakemake sweeps` needs the file: it fails there, with the reason
    SWEEP_ERROR = str(_e)
if SWEEP_CFG is not None:
    with open(CONFIG_FILES[0]) as _f:
        _robot = yaml.safe_load(_f) or {}
    _run = {k: v for k, v in EFFECTIVE.items() if k not in DAG_KEYS}
    SWEEP_POINTS = _sweeps.points(SWEEP_CFG, _run, _robot)
    for _pts in SWEEP_POINTS.values():
        for _v, _pid, _own in _pts:
            POINT_SETS[_pid] = {**SWEEP_CFG.overrides, **_own}
    _t = _sweeps.apply(_run, SWEEP_CFG.overrides)["training"]
    SWEEP_FINAL = snapshot_steps(int(_t["steps"]), int(_t["snapshot_every"]))[-1]
    _finals = {snapshot_steps(int(_sweeps.apply(_run, s)["training"]["steps"]),
                              int(_sweeps.apply(_run, s)["training"]["snapshot_every"]))[-1]
               for s in POINT_SETS.values()}
    if len(_finals) > 1:
        raise WorkflowError(f"{SWEEPS_FILE}: every sweep point must train for the same steps")
SWEEP_NAMES = list(SWEEP_POINTS)
SWEEP_METHODS = list(SWEEP_CFG.methods) if SWEEP_CFG else []
SWEEP_SEEDS = list(SWEEP_CFG.seeds) if SWEEP_CFG else []


wildcard_constraints:
    pid="|".join(re.escape(p) for p in POINT_SETS) if POINT_SETS else "no_point",
    sweep="|".join(SWEEP_NAMES) if SWEEP_NAMES else "no_sweep",


SWEEP_OUTPUTS = [f"{SW}/{n}{ext}" for n in SWEEP_NAMES
                 for ext in (".csv", "_summary.csv", ".png", ".pdf", ".json")]


rule sweep_point_config:
    """One sweep point's experiment config: the experiment with the point's keys set."""
    input:
        config=CONFIG_RUN,
        files=CONFIG_FILES,
    output:
        f"{SW}/points/{{pid}}/config.yaml",
    params:
        sets=lambda wc: " ".join(shlex.quote(f"--set={k}={json.dumps(v)}") for k, v in POINT_SETS[wc.pid].items()),
    log:
        f"{RESULTS}/logs/sweeps/points/{{pid}}/config.log",
    benchmark:
        f"{RESULTS}/benchmarks/sweeps/points/{{pid}}/config.tsv"
    threads: 1
    conda:
        "../envs/hybridnav.yaml"
    resources:
        mem_mb=500,
        runtime=5,
    shell:
        "hybridnav sweep config --base {input.config} {params.sets} --out {output} > {log} 2>&1"


rule sweep_trial:
    """One training trial of a sweep point and the test of its final map, in one process
    (`--test-out`: the same parquet as `hybridnav evaluate --snapshot FINAL --no-mcap`, one
    start-up less); no MCAP logs: a sweep has ~150 trials; rerun a point with hybridnav
    train for its log."""
    input:
        config=f"{SW}/points/{{pid}}/config.yaml",
        files=CONFIG_FILES,
    output:
        snapshot=f"{SW}/points/{{pid}}/{{method}}/seed{{seed}}/train/snap_{SWEEP_FINAL if SWEEP_CFG else 0:06d}.npz",
        parquet=f"{SW}/points/{{pid}}/{{method}}/seed{{seed}}/test.parquet",
    params:
        train=lambda wc, output: os.path.dirname(output.snapshot),
    log:
        f"{RESULTS}/logs/sweeps/points/{{pid}}/{{method}}/seed{{seed}}.log",
    benchmark:
        f"{RESULTS}/benchmarks/sweeps/points/{{pid}}/{{method}}/seed{{seed}}.tsv"
    threads: 1
    conda:
        "../envs/hybridnav.yaml"
    resources:
        mem_mb=1000,
        runtime=30,
    shell:
        "hybridnav train --config {input.config} --method {wildcards.method} --seed {wildcards.seed} "
        "--out {params.train} --no-mcap --test-out {output.parquet} > {log} 2>&1"


rule sweep_results:
    """One sweep's table (per point, method and seed), summary and figure."""
    input:
        sweeps=SWEEPS_FILE,
        configs=lambda wc: [f"{SW}/points/{pid}/config.yaml" for _, pid, _ in SWEEP_POINTS[wc.sweep]],
        trials=lambda wc: [f"{SW}/points/{pid}/{m}/seed{s}/test.parquet" for _, pid, _ in SWEEP_POINTS[wc.sweep]
                           for m in SWEEP_METHODS for s in SWEEP_SEEDS],
    output:
        multiext(f"{SW}/{{sweep}}", ".csv", "_summary.csv", ".png", ".pdf", ".json"),
    params:
        points=lambda wc: " ".join(f"--point {v}={pid}" for v, pid, _ in SWEEP_POINTS[wc.sweep]),
        dir=up("configs", 2),
        out=out_dir,
    log:
        f"{RESULTS}/logs/sweeps/{{sweep}}.log",
    benchmark:
        f"{RESULTS}/benchmarks/sweeps/{{sweep}}.tsv"
    threads: 1
    conda:
        "../envs/hybridnav.yaml"
    resources:
        mem_mb=1000,
        runtime=10,
    shell:
        "hybridnav sweep results --sweeps {input.sweeps} --sweep {wildcards.sweep} --points {params.dir} "
        "{params.points} --out {params.out} > {log} 2>&1"


rule sweeps:
    """`snakemake -j2 sweeps`: every sweep's table and figure, and REPORT.md with them."""
    input:
        sweeps_target,
