# Shared values: the effective config, snapshot steps, config-file inputs.
#
# The CLI reads the *effective* config (the config file in use, plus any `--config`
# overrides) from files written here at parse time, only when their content changes (so
# their mtime, and hence the DAG, is stable across invocations):
#   results/config.yaml      the whole effective config (aggregate, figures, check, report)
#   results/config_run.yaml  the same without the DAG-shape keys (seeds, methods,
#                            scenarios, scenario_methods, scenario_variants), read by
#                            train/evaluate/scenario jobs, which get method and seed on
#                            their command line: adding seeds does not rerun old jobs.
# Relative paths inside the config (robot, worlds) are relative to the config file's
# directory; they are rewritten relative to results/, where the CLI now looks for them.

import copy
import shlex

import yaml
from snakemake.exceptions import WorkflowError

RESULTS = RESULTS_DIR  # "results"; "results/extended" in the EKM+ module (ekm_plus.smk)
DAG_KEYS = ("seeds", "methods", "scenarios", "scenario_methods", "scenario_variants", "baselines", "sweeps")
PATH_KEYS = ("robot", "train_world", "scenario_world")

# The config file in use: the last --configfile, else the Snakefile's default.
CONFIG_PATH = (
    str(workflow.overwrite_configfiles[-1])
    if workflow.overwrite_configfiles
    else "configs/paper.yaml"
)
CONFIG_DIR = os.path.dirname(os.path.abspath(CONFIG_PATH))


def _resolved(rel):
    return rel if os.path.isabs(rel) else os.path.normpath(os.path.join(CONFIG_DIR, rel))


# The robot and world files the config names (relative to the working directory when
# inside it), inputs of every job.
CONFIG_FILES = [os.path.relpath(_resolved(config[k])) for k in PATH_KEYS]


def _write_if_changed(path, data):
    text = (
        "# Written by the Snakefile: the effective config of this run. Do not edit.\n"
        + yaml.safe_dump(data, sort_keys=False)
    )
    if os.path.exists(path):
        with open(path) as f:
            if f.read() == text:
                return
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp = f"{path}.{os.getpid()}.tmp"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def _effective_config():
    c = copy.deepcopy(dict(config))
    for k in PATH_KEYS + (("sweeps",) if isinstance(c.get("sweeps"), str) else ()):
        c[k] = os.path.relpath(_resolved(c[k]), os.path.abspath(RESULTS))
    return c


def requested(target):
    """Whether ``target`` was named on the command line. Known only once the DAG is built
    (Snakemake's DAG settings), so call it from an input or params function.

    `snakemake -j2 baselines` / `sweeps` (workflow/rules/baselines.smk, sweeps.smk) also
    put their tables and figures into results/REPORT.md; the plain DAG's report stays as it
    was. The report rules are local (they run in the main Snakemake process, which knows
    the targets), so a cluster run renders the same report."""
    settings = getattr(workflow, "dag_settings", None)
    return target in {str(t) for t in (getattr(settings, "targets", None) or ())}


EFFECTIVE = _effective_config()
CONFIG = f"{RESULTS}/config.yaml"
CONFIG_RUN = f"{RESULTS}/config_run.yaml"
_write_if_changed(CONFIG, EFFECTIVE)
_write_if_changed(CONFIG_RUN, {k: v for k, v in EFFECTIVE.items() if k not in DAG_KEYS})

METHODS = list(config["methods"])
SEEDS = [int(s) for s in config["seeds"]]
SCENARIOS = list(config["scenarios"])
SCENARIO_METHODS = list(config["scenario_methods"])
SCENARIO_SEED = SEEDS[0]
VARIANTS = int(config.get("scenario_variants", 0))
# a scenario job's variants, run after the run in its process (`hybridnav scenario
# --with-variants`), and its time limit with them
VARIANT_ARGS = f"--with-variants {VARIANTS}" if VARIANTS > 0 else ""
SCENARIO_RUNTIME = 60 if VARIANTS > 0 else 15


def snapshot_steps(steps, every):
    """Exactly ExperimentConfig.snapshot_steps(): 0, every, 2 every, ..., and steps."""
    return list(range(0, steps + 1, every)) + ([steps] if steps % every else [])


SNAP_STEPS = snapshot_steps(int(config["training"]["steps"]), int(config["training"]["snapshot_every"]))
FINAL_STEP = SNAP_STEPS[-1]
# every run writes its MCAP log (training: unless training.log_every is 0)
TRAIN_MCAP = int(config["training"].get("log_every", 1)) > 0


wildcard_constraints:
    method="|".join(METHODS + SCENARIO_METHODS),
    seed=r"\d+",
    step=r"\d+",
    scenario="|".join(SCENARIOS),


def snapshot(method, seed, step, results=None):
    """A training trial's snapshot under ``results`` (default this run's RESULTS)."""
    return f"{results or RESULTS}/train/{method}/seed{seed}/snap_{int(step):06d}.npz"


EVALS = expand(
    f"{RESULTS}/eval/{{method}}/seed{{seed}}/step{{step}}.parquet",
    method=METHODS,
    seed=SEEDS,
    step=SNAP_STEPS,
)
FINAL_SNAPSHOTS = [snapshot(m, s, FINAL_STEP) for m in METHODS for s in SEEDS]
# the final map of every trial on the holdout targets (config `holdout`): a check, never a choice
HOLDOUT_EVALS = expand(f"{RESULTS}/eval/{{method}}/seed{{seed}}/holdout.parquet", method=METHODS, seed=SEEDS)
# the MCAP log of every training and evaluation run (the scenarios' are in SCENARIO_FILES)
RUN_LOGS = [e[: -len(".parquet")] + ".mcap" for e in EVALS + HOLDOUT_EVALS] + (
    expand(f"{RESULTS}/train/{{method}}/seed{{seed}}/train.mcap", method=METHODS, seed=SEEDS)
    if TRAIN_MCAP else []
)
SCENARIO_FILES = ("summary.json", "trajectory.parquet", "events.json", "run.mcap")
SCENARIO_OUTPUTS = expand(
    f"{RESULTS}/scenarios/{{method}}/{{scenario}}/{{f}}",
    method=SCENARIO_METHODS,
    scenario=SCENARIOS,
    f=SCENARIO_FILES,
)
VARIANT_OUTPUTS = (
    expand(
        f"{RESULTS}/scenarios/{{method}}/{{scenario}}/variants/variants.json",
        method=SCENARIO_METHODS,
        scenario=SCENARIOS,
    )
    if VARIANTS > 0
    else []
)
AGGREGATE_CSVS = [
    f"{RESULTS}/aggregate/{n}.csv"
    for n in ("E", "E_summary", "PT", "PT_summary", "neurons", "neurons_summary", "scenarios")
]
AGGREGATE = AGGREGATE_CSVS + [f"{RESULTS}/aggregate/metrics.json"]
FIGURE_NUMBERS = list(range(1, 10))
REFERENCE_METRICS = f"{REFERENCE_DIR}/metrics.json"
TARGETS = "configs/paper_targets.yaml"
# The shipped paper config: `hybridnav check` takes a run with its fingerprint for the paper
# run, which needs a reference of the same fingerprint (hybridnav/analysis/check.py).
PAPER_CONFIG = SHIPPED_CONFIG  # configs/extended.yaml in the EKM+ module
# The hand-written findings and the reference files whose numbers they quote: REPORT.md
# fills those numbers in from the reference (hybridnav/analysis/findings.py). Like the
# reference metrics above, a file that is not there is no input: report_md then fails
# with a one-line error naming the findings' line and the missing file (a copy of the
# workflow without results/reference/ still plans).
NOTES = "docs/findings.md"
NOTES_REFERENCE = os.path.dirname(REFERENCE_METRICS)


def _notes_files():
    from hybridnav.analysis.findings import referenced_files
    from hybridnav.core.errors import UserError

    try:
        files = [f"{NOTES_REFERENCE}/{f}" for f in referenced_files(NOTES)]
    except (OSError, UserError) as e:
        raise WorkflowError(f"{NOTES}: {e}")
    return [f for f in files if os.path.exists(f)]


NOTES_FILES = _notes_files()

REPORT_CMD = "hybridnav report"


def up(name, levels, default=None):
    """A params function: the directory `levels` above the first file of input `name`."""

    def f(wildcards, input):
        files = list(input[name]) if not isinstance(input[name], str) else [input[name]]
        if not files:
            return default
        p = files[0]
        for _ in range(levels):
            p = os.path.dirname(p)
        return p

    return f


def out_dir(wildcards, output):
    """A params function: the directory of the first output."""
    return os.path.dirname(output[0])


# EKM+ (ekm_plus.smk): the module's outputs and reference
EKM_PLUS = f"{RESULTS}/extended"
EKM_PLUS_REFERENCE = f"{REFERENCE_DIR}/extended"


def _config_blocks(path, names):
    """The mappings ``names`` of a config file (a missing block other than `ekm` is empty)."""
    try:
        with open(path) as f:
            data = yaml.safe_load(f) or {}
        blocks = {n: data.get(n, {} if n != "ekm" else None) for n in names}
    except (OSError, yaml.YAMLError, AttributeError) as e:
        raise WorkflowError(f"{path}: cannot read the config's {', '.join(f'`{n}`' for n in names)} blocks ({e})")
    for n, block in blocks.items():
        if not isinstance(block, dict):
            raise WorkflowError(f"{path}: no `{n}` mapping")
    return blocks


# the blocks whose EKM+ keys the EKM+ file lays over the run config (issue 27: "each a key of
# the ekm (or training) block", and of avoidance or fusion); the training block's is phase 4's
# exploration noise, the architecture block's phase 6's avoidance gain
EKM_PLUS_BLOCKS = ("ekm", "training", "architecture")


def _ekm_plus_config():
    """The module's config, or None when EKM+ is left out (`extended=none`, or a copy of the
    workflow without the default file; a file named by `--config extended=` must exist).
    What is laid over the run's `ekm`, `training` and `architecture` blocks is what the EKM+
    file changes in the shipped paper config's (its EKM+ keys), so a run config's own values
    stay in both runs."""
    if IN_MODULE or EXTENDED_FILE.lower() == "none":
        return None
    if not os.path.exists(EXTENDED_FILE):
        if not EXTENDED_NAMED:
            return None
        raise WorkflowError(f"extended={EXTENDED_FILE}: file not found (extended=none leaves EKM+ out)")
    c = copy.deepcopy(dict(config))
    plus = _config_blocks(EXTENDED_FILE, EKM_PLUS_BLOCKS)
    paper = _config_blocks(SHIPPED_CONFIG, EKM_PLUS_BLOCKS) if os.path.exists(SHIPPED_CONFIG) else {}
    for name in EKM_PLUS_BLOCKS:
        changed = {k: v for k, v in plus[name].items() if paper.get(name, {}).get(k, object()) != v}
        if changed or name == "ekm":
            c[name] = {**(c.get(name) or {}), **changed}
    c.update(_results_dir=EKM_PLUS, _reference_dir=EKM_PLUS_REFERENCE,
             _shipped_config=EXTENDED_FILE, _module=True, extended="none")
    for k in ("baselines", "sweeps"):  # the targets beyond the paper stay the faithful run's
        c.pop(k, None)
    return c


# Functions of the targets beyond the paper (baselines.smk, sweeps.smk, report.smk): the
# names they use are defined there, looked up when the DAG is built.


def report_extras(wildcards):
    return ((BASELINE_OUTPUTS if requested("baselines") else []) + (SWEEP_OUTPUTS if requested("sweeps") else [])
            + (BENCH_BOARD if requested("benchmark") else []) + (RL_REPORT if requested("rl") else [])
            + EKM_PLUS_OUTPUTS)


def report_extra_args(wildcards, reference=False):
    args = []
    if requested("baselines"):
        args.append(f"--baselines {BASE}/aggregate --baselines-figures {BASE}/figures")
    if requested("sweeps"):
        args.append(f"--sweeps {SW}" + ("" if reference else f" --sweeps-file {SWEEPS_FILE}"))
    if requested("benchmark") and not reference:
        args.append(f"--benchmark {BENCH}")
    if EKM_PLUS_OUTPUTS and not reference:
        args.append(f"--extended {EKM_PLUS}")
    if requested("rl"):
        args.append(f"--rl {RL}/report" if not reference else f"--rl {RL}")
    return " ".join(args)


def bench_snapshot(wildcards):
    """The snapshot a benchmark controller runs (benchmark.smk): an EKM's final map of seed
    `ekm_seed`, EKM+'s (`ekm_plus_<method>`, results/extended/), or none (a baseline)."""
    c = wildcards.controller
    if c in ("indirect", "direct"):
        return [snapshot(c, BENCH_EKM_SEED, FINAL_STEP)]
    if c.startswith("ekm_plus_"):
        if EKM_PLUS_CONFIG is None:
            raise WorkflowError(f"benchmark controller {c}: EKM+ is off (extended=none)")
        return [snapshot(c.removeprefix("ekm_plus_"), BENCH_EKM_SEED, FINAL_STEP, EKM_PLUS)]
    return []


def bench_base_config(kind):
    """The run config a benchmark controller starts from: EKM+'s (kind ekm_plus) or the run's."""
    return f"{EKM_PLUS}/config_run.yaml" if kind == "ekm_plus" else CONFIG_RUN


def bench_config(wildcards):
    """The run config of a benchmark controller: EKM+'s for an EKM+ map, else the run's;
    with the benchmark's own architecture keys (configs/benchmark.yaml `architecture`) laid
    over it by the rule benchmark_config."""
    kind = "ekm_plus" if wildcards.controller.startswith("ekm_plus_") else "faithful"
    return f"{BENCH}/config_{kind}.yaml" if BENCH_ARCH else bench_base_config(kind)


def bench_arch_sets():
    """`hybridnav sweep config`'s --set items for the benchmark's architecture keys, each
    value written as YAML (json's 1e-05 reads back as a string, YAML's 1.0e-05 as a number)
    and shell-quoted."""
    items = []
    for k, v in BENCH_ARCH.items():
        value = yaml.safe_dump(v, default_flow_style=True).split("\n")[0]
        items.append(f"--set {shlex.quote(f'architecture.{k}={value}')}")
    return " ".join(items)


def bench_controller_args(wildcards, input):
    """`hybridnav worlds run`'s controller arguments (benchmark.smk): an EKM's snapshot, or
    the baseline's name."""
    return f"--model {input.snapshot[0]}" if input.snapshot else f"--baseline {wildcards.controller}"


def sweeps_target(wildcards):
    """The `sweeps` target's inputs; a sweeps file that failed to load fails it, named."""
    if SWEEP_ERROR is not None:
        raise WorkflowError(f"sweeps: {SWEEP_ERROR}")
    return SWEEP_OUTPUTS + [f"{RESULTS}/REPORT.md"]
