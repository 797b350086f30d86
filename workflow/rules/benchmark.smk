# `snakemake -j2 benchmark` (issue 28): a suite of generated worlds (hybridnav worlds
# generate), every controller on it (the baselines and the EKMs of the experiment config,
# the final snapshot of training seed `ekm_seed`; `ekm_plus_indirect` / `ekm_plus_direct`:
# EKM+'s, results/extended/), the leaderboard, its figure and its
# section of results/REPORT.md (common.smk: report_extras). Outside the default `all`.
# Its keys are in their own file (configs/benchmark.yaml; the Snakefile takes
# `--config benchmark=FILE`), so the experiment config's fingerprint does not move.

BENCH_SPEC = yaml.safe_load(open(BENCHMARK_FILE))
BENCH = f"{RESULTS}/benchmark"
BENCH_WORLDS = int(BENCH_SPEC["worlds"])
BENCH_SHARDS = int(BENCH_SPEC.get("shards", 1))
BENCH_CONTROLLERS = list(BENCH_SPEC["controllers"])
BENCH_EKM_SEED = int(BENCH_SPEC.get("ekm_seed", SCENARIO_SEED))
BENCH_MAX_TIME = BENCH_SPEC.get("max_time_s")
# the benchmark's own architecture keys, for every controller ({} or absent: none)
BENCH_ARCH = dict(BENCH_SPEC.get("architecture") or {})
BENCH_SUITE = [f"{BENCH}/suite/world_{i:03d}.yaml" for i in range(BENCH_WORLDS)]
BENCH_BOARD = [f"{BENCH}/{n}" for n in ("leaderboard.csv", "runs.csv", "benchmark.json")] + expand(
    f"{BENCH}/benchmark_success.{{ext}}", ext=("png", "pdf", "json")
)


wildcard_constraints:
    controller="|".join(BENCH_CONTROLLERS),
    shard=r"\d+",
    kind="faithful|ekm_plus",


rule benchmark_config:
    """A controller's run config with the benchmark's architecture keys laid over it
    (`hybridnav sweep config`, which checks the result as an experiment config)."""
    input:
        base=lambda wc: bench_base_config(wc.kind),
        files=CONFIG_FILES,
        spec=BENCHMARK_FILE,
    output:
        f"{BENCH}/config_{{kind}}.yaml",
    params:
        sets=bench_arch_sets(),
    log:
        f"{RESULTS}/logs/benchmark/config_{{kind}}.log",
    threads: 1
    conda:
        "../envs/hybridnav.yaml"
    resources:
        mem_mb=500,
        runtime=5,
    shell:
        "hybridnav sweep config --base {input.base} {params.sets} --out {output} > {log} 2>&1"


rule benchmark_suite:
    """The suite: validated worlds with their difficulty metrics, ordered in suite.csv."""
    input:
        config=CONFIG_RUN,
        files=CONFIG_FILES,
        spec=BENCHMARK_FILE,
    output:
        BENCH_SUITE,
        f"{BENCH}/suite/suite.csv",
    params:
        out=out_dir,
        seed=int(BENCH_SPEC["seed"]),
        worlds=BENCH_WORLDS,
    log:
        f"{RESULTS}/logs/benchmark/suite.log",
    benchmark:
        f"{RESULTS}/benchmarks/benchmark/suite.tsv"
    threads: 1
    conda:
        "../envs/hybridnav.yaml"
    resources:
        mem_mb=1000,
        runtime=15,
    shell:
        "hybridnav worlds generate --config {input.config} --count {params.worlds} --seed {params.seed} "
        "--out {params.out} > {log} 2>&1"


rule benchmark_run:
    """One controller on one shard of the suite (every BENCH_SHARDS-th world)."""
    input:
        config=bench_config,
        files=CONFIG_FILES,
        suite=BENCH_SUITE,
        snapshot=bench_snapshot,
    output:
        f"{BENCH}/runs/{{controller}}/shard{{shard}}.json",
    params:
        args=bench_controller_args,
        suite=up("suite", 1),
        out=out_dir,
        seed=int(BENCH_SPEC.get("noise_seed", 0)),
        max_time=f"--max-time {BENCH_MAX_TIME}" if BENCH_MAX_TIME else "",
        shards=BENCH_SHARDS,
    log:
        f"{RESULTS}/logs/benchmark/{{controller}}/shard{{shard}}.log",
    benchmark:
        f"{RESULTS}/benchmarks/benchmark/{{controller}}/shard{{shard}}.tsv"
    threads: 1
    conda:
        "../envs/hybridnav.yaml"
    resources:
        mem_mb=1000,
        runtime=30,
    shell:
        "hybridnav worlds run --config {input.config} --suite {params.suite} {params.args} "
        "--shard {wildcards.shard}/{params.shards} --seed {params.seed} {params.max_time} "
        "--out {params.out} > {log} 2>&1"


rule benchmark_leaderboard:
    """The runs' table, the leaderboard and the figure of success against difficulty."""
    input:
        suite=f"{BENCH}/suite/suite.csv",
        runs=expand(f"{BENCH}/runs/{{controller}}/shard{{shard}}.json", controller=BENCH_CONTROLLERS,
                    shard=range(BENCH_SHARDS)),
    output:
        BENCH_BOARD,
    params:
        suite=up("suite", 1),
        runs=up("runs", 2),
        controllers=",".join(BENCH_CONTROLLERS),
        out=out_dir,
    log:
        f"{RESULTS}/logs/benchmark/leaderboard.log",
    benchmark:
        f"{RESULTS}/benchmarks/benchmark/leaderboard.tsv"
    threads: 1
    conda:
        "../envs/hybridnav.yaml"
    resources:
        mem_mb=1000,
        runtime=10,
    shell:
        "hybridnav worlds leaderboard --suite {params.suite} --runs {params.runs} "
        "--controllers {params.controllers} --out {params.out} > {log} 2>&1"


rule benchmark:
    """`snakemake -j2 benchmark`: the leaderboard and REPORT.md with its section."""
    input:
        BENCH_BOARD,
        f"{RESULTS}/REPORT.md",
