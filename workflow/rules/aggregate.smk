# Tidy tables and headline metrics over methods, seeds, snapshots and scenarios.


rule aggregate:
    """E, P(eps), T(eps), neuron weights and scenario summaries as CSV, plus metrics.json."""
    input:
        config=CONFIG,
        files=CONFIG_FILES,
        evals=EVALS,
        holdout=HOLDOUT_EVALS,
        snapshots=FINAL_SNAPSHOTS,
        scenarios=SCENARIO_OUTPUTS,
        variants=VARIANT_OUTPUTS,
    output:
        AGGREGATE,
    params:
        evals=up("evals", 3),
        scenarios=up("scenarios", 3, default=f"{RESULTS}/scenarios"),
        train=up("snapshots", 3),
        out=out_dir,
    log:
        f"{RESULTS}/logs/aggregate.log",
    benchmark:
        f"{RESULTS}/benchmarks/aggregate.tsv"
    threads: 1
    conda:
        "../envs/hybridnav.yaml"
    resources:
        mem_mb=2000,
        runtime=10,
    shell:
        "hybridnav aggregate --config {input.config} --evals {params.evals} "
        "--scenarios {params.scenarios} --train {params.train} --out {params.out} > {log} 2>&1"
