# Training trials (§3.1) and the fixed target test on every snapshot.


rule train:
    """One online training trial: every snapshot of one method and seed."""
    input:
        config=CONFIG_RUN,
        files=CONFIG_FILES,
    output:
        expand(f"{RESULTS}/train/{{{{method}}}}/seed{{{{seed}}}}/snap_{{step:06d}}.npz", step=SNAP_STEPS),
        # the training log (MCAP), unless training.log_every is 0
        [f"{RESULTS}/train/{{method}}/seed{{seed}}/train.mcap"] if TRAIN_MCAP else [],
    params:
        out=out_dir,
    log:
        f"{RESULTS}/logs/train/{{method}}/seed{{seed}}.log",
    benchmark:
        f"{RESULTS}/benchmarks/train/{{method}}/seed{{seed}}.tsv"
    threads: 1
    conda:
        "../envs/hybridnav.yaml"
    resources:
        mem_mb=1000,
        runtime=30,
    shell:
        "hybridnav train --config {input.config} --method {wildcards.method} "
        "--seed {wildcards.seed} --out {params.out} > {log} 2>&1"


rule evaluate:
    """The fixed 50-target test (§3.1) of every snapshot of one training trial, one after
    the other in one process (one job per trial: the start-up of a job costs about as much
    as a test of a good map), then the final map on the holdout targets, in the same
    process (--holdout-out; its log holdout.mcap beside it)."""
    input:
        config=CONFIG_RUN,
        files=CONFIG_FILES,
        snapshots=lambda wc: [snapshot(wc.method, wc.seed, s) for s in SNAP_STEPS],
    output:
        parquet=expand(f"{RESULTS}/eval/{{{{method}}}}/seed{{{{seed}}}}/step{{step}}.parquet", step=SNAP_STEPS),
        mcap=expand(f"{RESULTS}/eval/{{{{method}}}}/seed{{{{seed}}}}/step{{step}}.mcap", step=SNAP_STEPS),
        # the final map on the holdout targets too (config `holdout`: a check of the test)
        holdout=f"{RESULTS}/eval/{{method}}/seed{{seed}}/holdout.parquet",
        holdout_mcap=f"{RESULTS}/eval/{{method}}/seed{{seed}}/holdout.mcap",
    params:
        out=lambda wc: f"{RESULTS}/eval/{wc.method}/seed{wc.seed}/step{{step}}",
    log:
        f"{RESULTS}/logs/eval/{{method}}/seed{{seed}}.log",
    benchmark:
        f"{RESULTS}/benchmarks/eval/{{method}}/seed{{seed}}.tsv"
    threads: 1
    conda:
        "../envs/hybridnav.yaml"
    resources:
        mem_mb=500,
        runtime=30,
    shell:
        "hybridnav evaluate --config {input.config} --snapshot {input.snapshots} "
        "--out {params.out}.parquet --mcap {params.out}.mcap "
        "--holdout-out {output.holdout} > {log} 2>&1"
