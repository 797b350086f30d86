# EKM+ (issue 27) in the default DAG (`snakemake -j2`; alone: `snakemake -j2 ekm_plus`), run
# through the paper's own rules. The Snakefile is
# loaded a second time as a Snakemake module whose config is this run's config with the
# `ekm` block of configs/extended.yaml (`--config extended=FILE`) laid over it, and whose
# outputs go to results/extended/: the same train -> evaluate -> scenarios -> aggregate ->
# figures -> check table, rule for rule (ekm_plus_train, ekm_plus_evaluate, ...), so the
# EKM+ numbers are made exactly as the faithful ones. Its reference is
# results/reference/extended/ (`snakemake -j2 ekm_plus_reference`), and `ekm_plus_check`
# guards it from regressing as `check` guards the faithful run (a run of the shipped
# configs/extended.yaml needs it). REPORT.md gets the section "Beyond the paper: EKM+" after
# the faithful scorecard (common.smk: report_extras). `--config extended=none` leaves it out.

EKM_PLUS_CONFIG = _ekm_plus_config()
# what REPORT.md's EKM+ section reads (common.smk: report_extras), and the gate `all` asks for
EKM_PLUS_OUTPUTS = (
    [f"{EKM_PLUS}/aggregate/metrics.json", f"{EKM_PLUS}/check.json"]
    + expand(f"{EKM_PLUS}/figures/fig{{n}}.png", n=FIGURE_NUMBERS)
    if EKM_PLUS_CONFIG is not None else []
)
EKM_PLUS_GATE = [f"{EKM_PLUS}/check.txt"] if EKM_PLUS_CONFIG is not None else []

if EKM_PLUS_CONFIG is not None:

    module ekm_plus_module:
        snakefile:
            "../../Snakefile"
        config:
            EKM_PLUS_CONFIG

    use rule train, evaluate, scenario, aggregate, figures, check_table from ekm_plus_module as ekm_plus_*

    localrules:
        ekm_plus_reference,

    rule ekm_plus_check:
        """EKM+'s regression gate: exits non-zero on a failed regression against
        results/reference/extended/ (for a run of configs/extended.yaml also a missing one)."""
        input:
            metrics=f"{EKM_PLUS}/aggregate/metrics.json",
            targets=TARGETS,
            paper_config=EXTENDED_FILE,
            reference=[f"{EKM_PLUS_REFERENCE}/metrics.json"]
            if os.path.exists(f"{EKM_PLUS_REFERENCE}/metrics.json") else [],
            report=f"{RESULTS}/REPORT.md",
        output:
            f"{EKM_PLUS}/check.txt",
        params:
            reference=lambda wc: EKM_PLUS_REFERENCE,
        log:
            f"{RESULTS}/logs/ekm_plus_check.log",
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

    rule ekm_plus_reference:
        """`snakemake -j2 ekm_plus_reference`: copy the EKM+ run into results/reference/extended/."""
        input:
            metrics=f"{EKM_PLUS}/aggregate/metrics.json",
            figures=expand(f"{EKM_PLUS}/figures/fig{{n}}.png", n=FIGURE_NUMBERS),
            check=f"{EKM_PLUS}/check.json",
        params:
            dest=lambda wc: EKM_PLUS_REFERENCE,
            aggregate=up("metrics", 1),
            figures=up("figures", 1),
        log:
            f"{RESULTS}/logs/ekm_plus_reference.log",
        conda:
            "../envs/hybridnav.yaml"
        shell:
            "hybridnav check --update-reference {params.dest} --aggregate {params.aggregate} "
            "--figures {params.figures} --report none > {log} 2>&1"

    rule ekm_plus:
        """EKM+ trained, tested and in the scenarios; REPORT.md with its section; the gate."""
        input:
            EKM_PLUS_OUTPUTS,
            f"{RESULTS}/REPORT.md",
            f"{EKM_PLUS}/check.txt",
