# The reproduction DAG of Low, Leow & Ang (AAMAS 2002): `snakemake -j2` on a fresh clone.
#
# train {method} x {seed} -> evaluate every snapshot -> scenarios (first seed's final map)
# -> aggregate -> figures -> check table -> REPORT.md -> check (final target, exit code).
# Seeds, methods and scenarios come from the config, so `--config seeds=[0,1,...,19]` or
# `--configfile configs/ci_small.yaml` rescales the study. See workflow/README.md.

import os

from snakemake.utils import min_version, validate

min_version("8.0")


configfile: "configs/paper.yaml"


def _as_int(value, key):
    # `--config seeds=[0,1,2]` arrives as a list of strings
    try:
        return int(value)
    except (TypeError, ValueError):
        raise ValueError(f"config {key}: {value!r} is not an integer") from None


config["seeds"] = [_as_int(s, "seeds") for s in config.get("seeds", [])]
for _key in ("steps", "snapshot_every"):
    if _key in config.get("training", {}):
        config["training"][_key] = _as_int(config["training"][_key], f"training.{_key}")
if "scenario_variants" in config:
    config["scenario_variants"] = _as_int(config["scenario_variants"], "scenario_variants")


validate(config, "workflow/schemas/config.schema.yaml")


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/train.smk"
include: "workflow/rules/scenarios.smk"
include: "workflow/rules/aggregate.smk"
include: "workflow/rules/report.smk"


rule all:
    input:
        "results/check.txt",
    default_target: True
