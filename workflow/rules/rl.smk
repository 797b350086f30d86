# `snakemake -j2 rl` (outside `all`; needs the `rl` extra, stable-baselines3 + torch): PPO
# on TargetReaching-v0 (hybridnav/envs/ppo.py). The learning rate is chosen first, by the
# rule written before the runs (results/reference/rl/README.md): both candidates trained at
# seed 100 and tested on the validation targets. Then each budget's seeds are trained with
# the choice, tested on the test and holdout sets (noise seed 0), the first seed of each
# budget also in the scenarios' variants (fused avoidance), and `report` puts them beside
# the reference's controllers (results/rl/report/controllers.csv, ppo_vs_steps.png).
# `snakemake -j2 all rl` also puts them into results/REPORT.md (the section "PPO beside the EKM").

RL = f"{RESULTS}/rl"
RL_BUDGETS = {100000: [0, 1, 2, 3, 4], 1000000: [0, 1, 2]}  # env steps: training seeds
RL_SELECT_STEPS, RL_SELECT_SEED, RL_CANDIDATES = 100000, 100, ["3e-4", "1e-3"]
RL_MODELS = [f"{RL}/ppo_{b}/seed{s}" for b, seeds in RL_BUDGETS.items() for s in seeds]
RL_SCENARIO_MODELS = [f"{RL}/ppo_{b}/seed{seeds[0]}" for b, seeds in RL_BUDGETS.items()]
# what `snakemake -j2 all rl` adds to results/REPORT.md's inputs (common.smk: report_extras)
RL_REPORT = [f"{RL}/report/controllers.csv", f"{RL}/report/ppo_vs_steps.png"]
RL_POLICY = "--policy hybridnav.envs.ppo:Policy --policy-kwargs '{{\"path\": \"{input.model}\", \"config\": \"{input.config}\"}}'"


rule rl_select_train:
    """A candidate learning rate, trained at the selection seed."""
    input:
        config=CONFIG_RUN,
        files=CONFIG_FILES,
    output:
        model=f"{RL}/select/lr{{lr}}/model.zip",
        info=f"{RL}/select/lr{{lr}}/train.json",
    log:
        f"{RESULTS}/logs/rl/select_lr{{lr}}.log",
    threads: 1
    conda:
        "../envs/hybridnav_rl.yaml"
    shell:
        "nice -n 10 python -m hybridnav.envs.ppo train --config {input.config} --steps "
        f"{RL_SELECT_STEPS} --seed {RL_SELECT_SEED} "
        "--learning-rate {wildcards.lr} --out $(dirname {output.model}) > {log} 2>&1"


rule rl_select_validation:
    """A candidate on the validation targets (never the test or the holdout set)."""
    input:
        config=CONFIG_RUN,
        model=f"{RL}/select/lr{{lr}}/model.zip",
    output:
        f"{RL}/select/lr{{lr}}/validation.parquet",
    log:
        f"{RESULTS}/logs/rl/select_lr{{lr}}_validation.log",
    conda:
        "../envs/hybridnav_rl.yaml"
    shell:
        f"hybridnav evaluate --config {{input.config}} {RL_POLICY} --set validation --seed 0 "
        "--out {output} --no-mcap > {log} 2>&1"


rule rl_select:
    """The rule: the lowest validation E, a difference under 0.5 mm going to 3e-4."""
    input:
        expand(f"{RL}/select/lr{{lr}}/validation.parquet", lr=RL_CANDIDATES),
    output:
        f"{RL}/select/choice.json",
    log:
        f"{RESULTS}/logs/rl/select.log",
    params:
        pairs=lambda wc, input: " ".join(f"{lr}={p}" for lr, p in zip(RL_CANDIDATES, input)),
    conda:
        "../envs/hybridnav_rl.yaml"
    shell:
        "python -m hybridnav.envs.ppo select --validation {params.pairs} --out {output} > {log} 2>&1"


rule rl_train:
    """One PPO policy: a budget of env steps, a training seed, the chosen learning rate."""
    input:
        config=CONFIG_RUN,
        files=CONFIG_FILES,
        choice=f"{RL}/select/choice.json",
    output:
        model=f"{RL}/ppo_{{steps}}/seed{{seed}}/model.zip",
        info=f"{RL}/ppo_{{steps}}/seed{{seed}}/train.json",
    log:
        f"{RESULTS}/logs/rl/ppo_{{steps}}_seed{{seed}}.log",
    threads: 1
    resources:
        runtime=600,
    conda:
        "../envs/hybridnav_rl.yaml"
    shell:
        "nice -n 10 python -m hybridnav.envs.ppo train --config {input.config} --steps {wildcards.steps} "
        "--seed {wildcards.seed} --learning-rate "
        "$(python -c \"import json; print(json.load(open('{input.choice}'))['learning_rate'])\") "
        "--out $(dirname {output.model}) > {log} 2>&1"


rule rl_evaluate:
    """A policy on the test or the holdout set (noise seed 0), with its MCAP log."""
    input:
        config=CONFIG_RUN,
        model=f"{RL}/ppo_{{steps}}/seed{{seed}}/model.zip",
    output:
        f"{RL}/ppo_{{steps}}/seed{{seed}}/{{set}}.parquet",
    wildcard_constraints:
        set="test|holdout",
    log:
        f"{RESULTS}/logs/rl/ppo_{{steps}}_seed{{seed}}_{{set}}.log",
    conda:
        "../envs/hybridnav_rl.yaml"
    shell:
        f"hybridnav evaluate --config {{input.config}} {RL_POLICY} --set {{wildcards.set}} --seed 0 "
        "--out {output} > {log} 2>&1"


rule rl_scenario_variants:
    """A policy in a scenario's seeded variants, with the fused avoidance."""
    input:
        config=CONFIG_RUN,
        files=CONFIG_FILES,
        model=f"{RL}/ppo_{{steps}}/seed{{seed}}/model.zip",
    output:
        f"{RL}/ppo_{{steps}}/seed{{seed}}/scenarios/{{scenario}}/variants/variants.json",
    params:
        seed=SCENARIO_SEED,
        variants=max(VARIANTS, 1),
    log:
        f"{RESULTS}/logs/rl/ppo_{{steps}}_seed{{seed}}_{{scenario}}.log",
    conda:
        "../envs/hybridnav_rl.yaml"
    shell:
        f"hybridnav scenario {{wildcards.scenario}} --config {{input.config}} {RL_POLICY} "
        "--seed {params.seed} --variants {params.variants} --out $(dirname {output}) > {log} 2>&1"


rule rl_report:
    """The PPO rows beside the reference's controllers, and E and T against training steps."""
    input:
        tables=[f"{m}/{s}.parquet" for m in RL_MODELS for s in ("test", "holdout")],
        scenarios=[f"{m}/scenarios/{sc}/variants/variants.json" for m in RL_SCENARIO_MODELS
                   for sc in SCENARIOS],
        # what the table and figure read of the committed reference (EKM+'s when it has one)
        reference=[f"{REFERENCE_DIR}/{f}" for f in ("baselines/controllers.csv", "metrics.json",
                   "aggregate/E.csv", "extended/metrics.json", "extended/aggregate/E.csv")
                   if os.path.exists(f"{REFERENCE_DIR}/{f}")],
    output:
        f"{RL}/report/controllers.csv",
        f"{RL}/report/ppo_runs.csv",
        multiext(f"{RL}/report/ppo_vs_steps.", "png", "pdf", "json"),
    params:
        runs=lambda wc, output: os.path.dirname(os.path.dirname(output[0])),
        out=lambda wc, output: os.path.dirname(output[0]),
        config=CONFIG_RUN,
        reference=lambda wc: REFERENCE_DIR,
    log:
        f"{RESULTS}/logs/rl/report.log",
    conda:
        "../envs/hybridnav_rl.yaml"
    shell:
        "python -m hybridnav.envs.ppo report --runs {params.runs} --reference {params.reference} "
        "--out {params.out} --config {params.config} > {log} 2>&1"


rule rl:
    input:
        rules.rl_report.output,
