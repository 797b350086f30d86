# Figures 1-9, the check table, REPORT.md, the final check and the reference refresh.

# With `baselines` / `sweeps` among the targets, REPORT.md also gets their sections, and
# `reference` copies their tables and figures (common.smk: requested).


localrules:
    report_md,
    reference,


rule figures:
    """Every figure of the paper as PNG and PDF, with the numbers it plots as JSON."""
    input:
        config=CONFIG,
        files=CONFIG_FILES,
        aggregate=AGGREGATE,
        scenarios=SCENARIO_OUTPUTS,
        variants=VARIANT_OUTPUTS,
        snapshots=[snapshot(m, SCENARIO_SEED, FINAL_STEP) for m in METHODS],
    output:
        [
            report(
                f"{RESULTS}/figures/fig{n}.png",
                caption=f"../report/fig{n}.rst",
                category="Figures",
                labels={"figure": f"Fig. {n}"},
            )
            for n in FIGURE_NUMBERS
        ],
        expand(f"{RESULTS}/figures/fig{{n}}.{{ext}}", n=FIGURE_NUMBERS, ext=("pdf", "json")),
    params:
        aggregate=up("aggregate", 1),
        snapshot_args=lambda wc, input: " ".join(f"--snapshot {p}" for p in input.snapshots),
        scenarios=up("scenarios", 3, default=f"{RESULTS}/scenarios"),
        out=out_dir,
    log:
        f"{RESULTS}/logs/figures.log",
    benchmark:
        f"{RESULTS}/benchmarks/figures.tsv"
    threads: 1
    conda:
        "../envs/hybridnav.yaml"
    resources:
        mem_mb=2000,
        runtime=15,
    shell:
        "hybridnav figures --config {input.config} --aggregate {params.aggregate} "
        "--scenarios {params.scenarios} {params.snapshot_args} --out {params.out} > {log} 2>&1"


rule check_table:
    """Every check (paper bands and claims, regression, metrics) as JSON; never fails."""
    input:
        metrics=f"{RESULTS}/aggregate/metrics.json",
        targets=TARGETS,
        paper_config=PAPER_CONFIG,
        reference=[REFERENCE_METRICS] if os.path.exists(REFERENCE_METRICS) else [],
    output:
        f"{RESULTS}/check.json",
    params:
        reference=lambda wc: os.path.dirname(REFERENCE_METRICS),
    log:
        f"{RESULTS}/logs/check_table.log",
    benchmark:
        f"{RESULTS}/benchmarks/check_table.tsv"
    threads: 1
    conda:
        "../envs/hybridnav.yaml"
    resources:
        mem_mb=500,
        runtime=5,
    shell:
        "hybridnav check --metrics {input.metrics} --targets {input.targets} "
        "--paper-config {input.paper_config} --reference {params.reference} "
        "--write {output} --exit-zero > {log} 2>&1"


rule report_md:
    """results/REPORT.md: the scorecard, the findings (their reference numbers filled in
    from results/reference/), the checks, figures, provenance."""
    input:
        config=CONFIG,
        aggregate=AGGREGATE,
        figures=expand(f"{RESULTS}/figures/fig{{n}}.{{ext}}", n=FIGURE_NUMBERS, ext=("png", "json")),
        check=f"{RESULTS}/check.json",
        targets=TARGETS,
        notes=NOTES,
        notes_reference=NOTES_FILES,
        extras=report_extras,
    output:
        report(f"{RESULTS}/REPORT.md", caption="../report/report_md.rst", category="Report"),
    params:
        cmd=REPORT_CMD,
        notes_reference=lambda wc: NOTES_REFERENCE,
        extras=report_extra_args,
        aggregate=up("aggregate", 1),
        figures=up("figures", 1),
        benchmarks=f"{RESULTS}/benchmarks",
    log:
        f"{RESULTS}/logs/report.log",
    benchmark:
        f"{RESULTS}/benchmarks/report.tsv"
    threads: 1
    conda:
        "../envs/hybridnav.yaml"
    resources:
        mem_mb=500,
        runtime=5,
    shell:
        "{params.cmd} --config {input.config} --aggregate {params.aggregate} "
        "--figures {params.figures} --check {input.check} --targets {input.targets} --benchmarks {params.benchmarks} "
        "--notes {input.notes} --notes-reference {params.notes_reference} {params.extras} "
        "--out {output} > {log} 2>&1"


rule check:
    """The final target: the check table; exits non-zero only on a failed regression against
    results/reference/ (for a run of configs/paper.yaml also a missing or stale reference)
    or a missing or non-finite metric. The paper's bands and claims are reported, never fail it."""
    input:
        metrics=f"{RESULTS}/aggregate/metrics.json",
        targets=TARGETS,
        paper_config=PAPER_CONFIG,
        reference=[REFERENCE_METRICS] if os.path.exists(REFERENCE_METRICS) else [],
        report=f"{RESULTS}/REPORT.md",
    output:
        f"{RESULTS}/check.txt",
    params:
        reference=lambda wc: os.path.dirname(REFERENCE_METRICS),
    log:
        f"{RESULTS}/logs/check.log",
    benchmark:
        f"{RESULTS}/benchmarks/check.tsv"
    threads: 1
    conda:
        "../envs/hybridnav.yaml"
    resources:
        mem_mb=500,
        runtime=5,
    shell:
        "hybridnav check --metrics {input.metrics} --targets {input.targets} "
        "--paper-config {input.paper_config} --reference {params.reference} "
        "> {output} 2> {log} || (cat {output} >> {log}; exit 1)"


rule reference:
    """`snakemake -j2 reference`: copy this run's results into results/reference/.

    It needs the check table (check.json), not a passing check: a refresh is for a run whose
    numbers changed on purpose, and until it is done that run fails the regression checks
    against the old reference (a run of a changed configs/paper.yaml: the stale reference).
    REPORT.md, copied with it, shows every check's status. The copied files are the inputs
    the findings' numbers are read from, so the next run renders REPORT.md again."""
    input:
        aggregate=AGGREGATE,
        figures=expand(f"{RESULTS}/figures/fig{{n}}.png", n=FIGURE_NUMBERS),
        report=f"{RESULTS}/REPORT.md",
        check=f"{RESULTS}/check.json",
        extras=report_extras,
    params:
        dest=lambda wc: os.path.dirname(REFERENCE_METRICS),
        aggregate=up("aggregate", 1),
        figures=up("figures", 1),
        extras=lambda wc: report_extra_args(wc, reference=True),
    log:
        f"{RESULTS}/logs/reference.log",
    benchmark:
        f"{RESULTS}/benchmarks/reference.tsv"
    threads: 1
    conda:
        "../envs/hybridnav.yaml"
    resources:
        mem_mb=500,
        runtime=5,
    shell:
        "hybridnav check --update-reference {params.dest} --aggregate {params.aggregate} "
        "--figures {params.figures} --report {input.report} {params.extras} > {log} 2>&1"
