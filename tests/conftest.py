"""pytest set-up: headless matplotlib (no display in CI), the workflow copy that the
DAG tests run Snakemake in and the job table of its output (``from conftest import
copy_workflow, job_counts``), the proportional baseline as a run builds it (``from
conftest import proportional``), and the import of a script of benchmarks/ that a test
checks (``from conftest import benchmark_module``), and the ``cfg`` fixture: the paper's
experiment config, loaded once a module. The CLI tests run ``python -m hybridnav`` through
``forked_cli.run`` (tests/forked_cli.py): real processes, forked from one that has imported
the package once; ``FORKED_CLI=0`` makes them fresh interpreters."""

import importlib
import os
import shutil
import sys
from pathlib import Path

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

ROOT = Path(__file__).resolve().parents[1]
#: what a clone holds that the DAG reads: the Snakefile's includes, the configs and docs
#: (the report's findings)
WORKFLOW_TREE = ("workflow", "configs", "docs")


def benchmark_module(path: str):
    """benchmarks/<path>.py imported as a module, e.g. ``"studies/ekm_search/select_config"``
    (its folder is on the path only meanwhile, as when it runs as a script)."""
    script = ROOT / "benchmarks" / f"{path}.py"
    if not script.is_file():
        raise FileNotFoundError(script)
    folder = str(script.parent)
    sys.path.insert(0, folder)
    try:
        return importlib.import_module(script.stem)
    finally:
        sys.path.remove(folder)


def copy_workflow(dest: Path, *, reference: bool = False, profiles: bool = False) -> Path:
    """The workflow in ``dest`` (made if need be): the Snakefile and :data:`WORKFLOW_TREE`;
    with ``reference`` also the committed results/reference/ (the findings' numbers and the
    check's reference), with ``profiles`` the top-level ``profiles`` link through which
    Snakemake finds the default profile (a link stays a link)."""
    dest.mkdir(parents=True, exist_ok=True)
    shutil.copy(ROOT / "Snakefile", dest / "Snakefile")
    for d in (*WORKFLOW_TREE, *(("results/reference",) if reference else ())):
        shutil.copytree(ROOT / d, dest / d)
    if profiles:
        link = ROOT / "profiles"
        if link.is_symlink():
            os.symlink(os.readlink(link), dest / "profiles")
        else:
            shutil.copytree(link, dest / "profiles")
    return dest


def job_counts(out: str) -> dict[str, int]:
    """The 'Job stats' table of a (dry) run's output as {rule: count} ({} without one)."""
    counts: dict[str, int] = {}
    if "Job stats:" not in out:
        return counts
    for line in out.split("Job stats:")[1].splitlines()[3:]:
        parts = line.split()
        if len(parts) != 2 or parts[0] == "total":
            break
        counts[parts[0]] = int(parts[1])
    return counts


def proportional(cfg, cls=None, **kw):
    """The baseline ``Proportional`` (or its subclass ``cls``) as a run of ``cfg`` builds it:
    the run's β, target-reaching period and speed unit
    (:func:`hybridnav.architecture.run_parameters`), with ``kw`` replacing its own gains."""
    from hybridnav.architecture import run_parameters
    from hybridnav.control.baselines import Proportional

    return (cls or Proportional)(**run_parameters(cfg.architecture, cfg.load_robot()), **kw)


@pytest.fixture(scope="module")
def cfg():
    """configs/paper.yaml as ``load_experiment`` reads it."""
    from hybridnav.experiments.config import load_experiment

    return load_experiment(ROOT / "configs" / "paper.yaml")
