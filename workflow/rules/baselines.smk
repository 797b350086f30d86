# `snakemake -j2 baselines`: the baseline controllers (config `baselines`) on the same
# 50-target test (every seed of the config as a noise seed) and the same scenarios (the
# first seed, and scenario_variants variants) as the EKMs; then the table and the P/T
# figure of every controller, in results/REPORT.md (see WITH_BASELINES in common.smk).

BASELINE_NAMES = list(config.get("baselines", ["proportional", "oracle", "oracle_2step", "dwa"]))
BASE = f"{RESULTS}/baselines"


wildcard_constraints:
    baseline="|".join(BASELINE_NAMES) if BASELINE_NAMES else "no_baseline",


BASELINE_EVALS = expand(f"{BASE}/eval/{{baseline}}/seed{{seed}}/test.parquet", baseline=BASELINE_NAMES, seed=SEEDS)
BASELINE_SCENARIOS = expand(f"{BASE}/scenarios/{{baseline}}/{{scenario}}/{{f}}", baseline=BASELINE_NAMES,
                            scenario=SCENARIOS, f=SCENARIO_FILES)
BASELINE_VARIANTS = (
    expand(f"{BASE}/scenarios/{{baseline}}/{{scenario}}/variants/variants.json", baseline=BASELINE_NAMES,
           scenario=SCENARIOS)
    if VARIANTS > 0 else []
)
BASELINE_TABLES = [f"{BASE}/aggregate/{n}.csv" for n in
                   ("controllers", "controllers_PT", "controllers_PT_summary", "scenario_runs",
                    "controller_scenarios")] + [f"{BASE}/aggregate/metrics.json"]
BASELINE_FIGURE = expand(f"{BASE}/figures/baselines_pt.{{ext}}", ext=("png", "pdf", "json"))
BASELINE_OUTPUTS = BASELINE_TABLES + BASELINE_FIGURE


rule baseline_evaluate:
    """The fixed 50-target test of one baseline with one noise seed."""
    input:
        config=CONFIG_RUN,
        files=CONFIG_FILES,
    output:
        parquet=f"{BASE}/eval/{{baseline}}/seed{{seed}}/test.parquet",
        mcap=f"{BASE}/eval/{{baseline}}/seed{{seed}}/test.mcap",
    log:
        f"{RESULTS}/logs/baselines/eval/{{baseline}}/seed{{seed}}.log",
    benchmark:
        f"{RESULTS}/benchmarks/baselines/eval/{{baseline}}/seed{{seed}}.tsv"
    threads: 1
    conda:
        "../envs/hybridnav.yaml"
    resources:
        mem_mb=1000,
        runtime=15,
    shell:
        "hybridnav evaluate --config {input.config} --baseline {wildcards.baseline} "
        "--seed {wildcards.seed} --out {output.parquet} --mcap {output.mcap} > {log} 2>&1"


rule baseline_scenario:
    """One scenario of one baseline: the run (summary, trajectory, events and the MCAP log)
    and, with scenario_variants > 0, its seeded variants in the same process (as the rule
    scenario)."""
    input:
        config=CONFIG_RUN,
        files=CONFIG_FILES,
    output:
        multiext(f"{BASE}/scenarios/{{baseline}}/{{scenario}}/", *SCENARIO_FILES),
        [f"{BASE}/scenarios/{{baseline}}/{{scenario}}/variants/variants.json"] if VARIANTS > 0 else [],
    params:
        out=out_dir,
        seed=SCENARIO_SEED,
        variants=VARIANT_ARGS,
    log:
        f"{RESULTS}/logs/baselines/scenarios/{{baseline}}/{{scenario}}.log",
    benchmark:
        f"{RESULTS}/benchmarks/baselines/scenarios/{{baseline}}/{{scenario}}.tsv"
    threads: 1
    conda:
        "../envs/hybridnav.yaml"
    resources:
        mem_mb=1000,
        runtime=SCENARIO_RUNTIME,
    shell:
        "hybridnav scenario {wildcards.scenario} --config {input.config} --baseline {wildcards.baseline} "
        "--seed {params.seed} {params.variants} --out {params.out} > {log} 2>&1"


rule baselines_compare:
    """The table of every controller (EKMs and baselines) and the P/T figure."""
    input:
        config=CONFIG,
        files=CONFIG_FILES,
        evals=[e for e in EVALS if e.endswith(f"step{FINAL_STEP}.parquet")],
        scenarios=SCENARIO_OUTPUTS,
        variants=VARIANT_OUTPUTS,
        baseline_evals=BASELINE_EVALS,
        baseline_scenarios=BASELINE_SCENARIOS,
        baseline_variants=BASELINE_VARIANTS,
    output:
        BASELINE_OUTPUTS,
    params:
        evals=up("evals", 3),
        scenarios=up("scenarios", 3, default=f"{RESULTS}/scenarios"),
        base=up("baseline_evals", 4),
        out=out_dir,
        figures=lambda wc, output: os.path.dirname(output[len(BASELINE_TABLES)]),
    log:
        f"{RESULTS}/logs/baselines/compare.log",
    benchmark:
        f"{RESULTS}/benchmarks/baselines/compare.tsv"
    threads: 1
    conda:
        "../envs/hybridnav.yaml"
    resources:
        mem_mb=2000,
        runtime=10,
    shell:
        "hybridnav compare --config {input.config} --evals {params.evals} --scenarios {params.scenarios} "
        "--baselines {params.base} --out {params.out} --figures {params.figures} > {log} 2>&1"


rule baselines:
    """`snakemake -j2 baselines`: every baseline's runs, the comparison and REPORT.md with it."""
    input:
        BASELINE_OUTPUTS,
        f"{RESULTS}/REPORT.md",
