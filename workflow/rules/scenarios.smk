# The three scenarios of §3.2, run with the final map of the config's first seed.


rule scenario:
    """One scenario of one method: the run (summary, trajectory, events and the MCAP log)
    and, with scenario_variants > 0, its seeded variants (the robustness check) in the same
    process (`hybridnav scenario --with-variants`, the same files as a second call with
    --variants, one start-up less)."""
    input:
        config=CONFIG_RUN,
        files=CONFIG_FILES,
        model=lambda wc: snapshot(wc.method, SCENARIO_SEED, FINAL_STEP),
    output:
        multiext(f"{RESULTS}/scenarios/{{method}}/{{scenario}}/", *SCENARIO_FILES),
        [f"{RESULTS}/scenarios/{{method}}/{{scenario}}/variants/variants.json"] if VARIANTS > 0 else [],
    params:
        out=out_dir,
        seed=SCENARIO_SEED,
        variants=VARIANT_ARGS,
    log:
        f"{RESULTS}/logs/scenarios/{{method}}/{{scenario}}.log",
    benchmark:
        f"{RESULTS}/benchmarks/scenarios/{{method}}/{{scenario}}.tsv"
    threads: 1
    conda:
        "../envs/hybridnav.yaml"
    resources:
        mem_mb=1000,
        runtime=SCENARIO_RUNTIME,
    shell:
        "hybridnav scenario {wildcards.scenario} --config {input.config} --model {input.model} "
        "--seed {params.seed} {params.variants} --out {params.out} > {log} 2>&1"
