# The reproduction DAG of Low, Leow & Ang (AAMAS 2002): `snakemake -j2` on a fresh clone.
#
# train {method} x {seed} -> evaluate every snapshot -> scenarios (first seed's final map)
# -> aggregate -> figures -> check table -> REPORT.md -> check (final target, exit code).
# Named targets beyond the paper: `baselines` (the baseline controllers on the same test
# and scenarios), `sweeps` (configs/sweeps.yaml) and `benchmark` (configs/benchmark.yaml:
# every controller on generated worlds); each adds its section to REPORT.md.
# `rl` (PPO on the Gymnasium env, workflow/rules/rl.smk) needs the `rl` extra. EKM+
# (configs/extended.yaml, workflow/rules/ekm_plus.smk) runs in the default DAG beside the
# faithful run, into results/extended/; `--config extended=none` leaves it out.
# Seeds, methods and scenarios come from the config, so `--config seeds=[0,1,...,19]` or
# `--configfile configs/ci_small.yaml` rescales the study. See workflow/README.md.

import os

from snakemake.utils import min_version, validate

min_version("8.0")


configfile: "configs/paper.yaml"


# `--config seeds=[0,1,2]` arrives as strings: make integer-looking values integers (the
# schema then rejects anything else with a message naming the key).
config["seeds"] = [int(s) if str(s).isdigit() else s for s in config.get("seeds", [])]
for _key in ("steps", "snapshot_every"):
    _v = config.get("training", {}).get(_key)
    if isinstance(_v, str) and _v.isdigit():
        config["training"][_key] = int(_v)
if isinstance(config.get("scenario_variants"), str) and config["scenario_variants"].isdigit():
    config["scenario_variants"] = int(config["scenario_variants"])


# `--config benchmark=FILE`: the benchmark's own config file (workflow/rules/benchmark.smk),
# not a key of the experiment config.
BENCHMARK_FILE = str(config.pop("benchmark", "configs/benchmark.yaml"))
# `--config extended=FILE`: the EKM+ config whose `ekm` block the `ekm_plus` target lays over
# this config (workflow/rules/ekm_plus.smk); `extended=none` leaves EKM+ out.
EXTENDED_NAMED = "extended" in config  # named on the command line: it must exist
EXTENDED_FILE = str(config.pop("extended", "configs/extended.yaml"))
# Set only inside the EKM+ module (ekm_plus.smk): where its outputs and its reference go.
RESULTS_DIR = str(config.pop("_results_dir", "results"))
REFERENCE_DIR = str(config.pop("_reference_dir", f"{RESULTS_DIR}/reference"))
SHIPPED_CONFIG = str(config.pop("_shipped_config", "configs/paper.yaml"))
IN_MODULE = bool(config.pop("_module", False))

validate(config, "workflow/schemas/config.schema.yaml")


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/train.smk"
include: "workflow/rules/scenarios.smk"
include: "workflow/rules/aggregate.smk"
include: "workflow/rules/baselines.smk"
include: "workflow/rules/sweeps.smk"
include: "workflow/rules/benchmark.smk"
include: "workflow/rules/report.smk"
include: "workflow/rules/rl.smk"
include: "workflow/rules/ekm_plus.smk"


rule all:
    input:
        "results/check.txt",
        RUN_LOGS,
        EKM_PLUS_GATE,  # EKM+ beside the faithful run (workflow/rules/ekm_plus.smk)
    default_target: True
