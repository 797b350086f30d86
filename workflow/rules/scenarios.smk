# The three scenarios of §3.2, run with the final map of the config's first seed.


rule scenario:
    """One scenario run of one method: summary, trajectory, events and the MCAP log."""
    input:
        config=CONFIG_RUN,
        files=CONFIG_FILES,
        model=lambda wc: snapshot(wc.method, SCENARIO_SEED, FINAL_STEP),
    output:
        multiext(f"{RESULTS}/scenarios/{{method}}/{{scenario}}/", *SCENARIO_FILES),
    params:
        out=out_dir,
        seed=SCENARIO_SEED,
    log:
        f"{RESULTS}/logs/scenarios/{{method}}/{{scenario}}.log",
    benchmark:
        f"{RESULTS}/benchmarks/scenarios/{{method}}/{{scenario}}.tsv"
    threads: 1
    conda:
        "../envs/hybridnav.yaml"
    resources:
        mem_mb=1000,
        runtime=15,
    shell:
        "hybridnav scenario {wildcards.scenario} --config {input.config} --model {input.model} "
        "--seed {params.seed} --out {params.out} > {log} 2>&1"


rule scenario_variants:
    """The robustness check: config scenario_variants seeded variants of one scenario."""
    input:
        config=CONFIG_RUN,
        files=CONFIG_FILES,
        model=lambda wc: snapshot(wc.method, SCENARIO_SEED, FINAL_STEP),
    output:
        f"{RESULTS}/scenarios/{{method}}/{{scenario}}/variants/variants.json",
    params:
        out=out_dir,
        seed=SCENARIO_SEED,
        variants=VARIANTS,
    log:
        f"{RESULTS}/logs/scenarios/{{method}}/{{scenario}}_variants.log",
    benchmark:
        f"{RESULTS}/benchmarks/scenarios/{{method}}/{{scenario}}_variants.tsv"
    threads: 1
    conda:
        "../envs/hybridnav.yaml"
    resources:
        mem_mb=1000,
        runtime=60,
    shell:
        "hybridnav scenario {wildcards.scenario} --config {input.config} --model {input.model} "
        "--seed {params.seed} --variants {params.variants} --out {params.out} > {log} 2>&1"
