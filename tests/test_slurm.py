"""The cluster path, run for real (issue 22): a one-node SLURM cluster on localhost
(workflow/slurm_local.sh), the reduced DAG through the shipped SLURM profile, and a rule
that fails under SLURM.

It installs slurm-wlm and munge with apt-get and starts daemons as root, so it runs only
when HYBRIDNAV_SLURM_TEST=1 (.ci/run sets it, in a step of its own); without it every test
here but the first is skipped. With it set, a missing prerequisite fails the test instead.

What it checks:
- the DAG of configs/ci_small.yaml (target `all`, its final `check` job included: the paper's
  bands are reported, never gate, and a reduced config has no reference to regress against),
  without EKM+ (`--config extended=none`: EKM+'s jobs are the same rules loaded a second time
  as a module, workflow/rules/ekm_plus.smk, so they take the same path to SLURM; leaving them
  out halves the two runs, issue 30; tests/test_workflow.py builds them locally), runs
  through workflow/profiles/slurm; every job of a rule meant for
  the cluster ran as a SLURM job, COMPLETED, with its rule's CPUs, memory and time limit,
  by SLURM's own records (`scontrol show job`, kept MinJobAge = 600 s, and slurmctld's job
  completion log); the local rule (report_md) ran in the main process;
- its results/ equal a local `snakemake -j2` run of the same config byte for byte, except
  the timing fields listed below (TIMING_JSON_KEY, TIMING_REPORT_LINE, benchmark values);
- a rule that fails under SLURM is reported, and snakemake exits non-zero, within 60 s of
  the job's end by SLURM's clock (before issue 22 the plugin polled sacct, which fails
  without slurmdbd, and waited for ever).

The run uses the profile as shipped plus `--slurm-init-seconds-before-status-checks 2` (the
profile's 40 s is for a shared cluster; workflow/README.md) and, for the failing rule only,
`--retries 0`: the profile's retry resubmits the job once and doubles the wait.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from conftest import copy_workflow

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "workflow" / "slurm_local.sh"
ENABLE = "HYBRIDNAV_SLURM_TEST"
CONFIG = "configs/ci_small.yaml"
TARGETS = ["all"]
# the faithful DAG only (the module docstring says why): the local and the SLURM run of `all`
DAG_ARGS = ["--configfile", CONFIG, "--config", "extended=none"]
SLURM_ARGS = ["--workflow-profile", "workflow/profiles/slurm", "--slurm-init-seconds-before-status-checks", "2"]
# report_md is in report.smk's localrules; the target rule all has no command, so snakemake
# runs it in place
LOCAL_RULES = {"report_md", "all"}
RUN_TIMEOUT_S = 900  # a hang fails the test instead of stalling CI (a run took 415 s beside the suite)
FAIL_WITHIN_S = 60

# The timing fields, the only differences allowed between the local and the SLURM run:
# - results/benchmarks/**.tsv: every column is a measurement of the job (s, h:m:s, max_rss,
#   max_vms, max_uss, max_pss, io_in, io_out, mean_load, cpu_time): the header and the
#   number of rows must match, the values may not;
# - the key "wall_time_s", at any depth, of results/scenarios/**/summary.json and
#   variants.json;
# - the line "- wall time of the latest Snakemake run: ..." of results/REPORT.md.
TIMING_JSON_KEY = "wall_time_s"
TIMING_REPORT_LINE = "- wall time of the latest Snakemake run:"

enabled = os.environ.get(ENABLE) == "1"
needs_cluster = pytest.mark.skipif(
    not enabled, reason=f"set {ENABLE}=1 to run: it apt-get installs slurm-wlm and munge and starts "
                        "SLURM daemons as root (.ci/run does)")


def test_the_script_rejects_a_bad_command_in_one_line():
    for args, word in ((["bogus"], "unknown command 'bogus'"), ([], "no command"),
                       (["start", "now"], "one command only")):
        r = subprocess.run(["bash", str(SCRIPT), *args], capture_output=True, text=True, timeout=30)
        assert r.returncode == 2 and r.stdout == "", (args, r)
        assert len(r.stderr.strip().splitlines()) == 1 and word in r.stderr, (args, r.stderr)


def _env() -> dict[str, str]:
    """This interpreter's environment first on PATH: the SLURM jobs (sbatch --export=ALL)
    then run the same snakemake and hybridnav as this test."""
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    return env


def _script(cmd: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", str(SCRIPT), cmd], capture_output=True, text=True, timeout=timeout)


def _snakemake(cwd: Path, *args: str, timeout: float = RUN_TIMEOUT_S) -> tuple[subprocess.CompletedProcess, float]:
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "snakemake", *args], cwd=cwd, env=_env(),
                       capture_output=True, text=True, timeout=timeout)
    return r, time.monotonic() - t0


def _jobs() -> dict[str, dict[str, str]]:
    """Every job slurmctld still holds (`scontrol show job -o`), by job id."""
    r = subprocess.run(["scontrol", "show", "job", "-o"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 0, r.stderr
    jobs = {}
    for line in r.stdout.splitlines():
        rec = dict(re.findall(r"(\S+?)=(\S*)", line))
        if "JobId" in rec:
            jobs[rec["JobId"]] = rec
    return jobs


def _slurm_time(stamp: str) -> float:
    """A SLURM timestamp (local time, whole seconds) as epoch seconds."""
    return time.mktime(time.strptime(stamp, "%Y-%m-%dT%H:%M:%S"))


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """The cluster (workflow/slurm_local.sh start ... stop, even when a test fails) and the
    local reference run: `snakemake -j2` of the same DAG, run while the script installs and
    starts the cluster (apt-get and dpkg wait on the disk more than they use the CPUs)."""
    if not enabled:
        pytest.skip(f"{ENABLE} is not 1")
    if os.geteuid() != 0:
        pytest.fail(f"{ENABLE}=1 but not root: workflow/slurm_local.sh starts system daemons")
    try:
        import snakemake_executor_plugin_slurm  # noqa: F401
    except ImportError:
        pytest.fail(f"{ENABLE}=1 but snakemake-executor-plugin-slurm is missing: pip install -e '.[slurm]'")
    state = Path(os.environ.get("HYBRIDNAV_SLURM_DIR", "/run/hybridnav-slurm"))
    base = tmp_path_factory.mktemp("slurm")
    pids, starter = {}, None
    try:
        starter = subprocess.Popen(["bash", str(SCRIPT), "start"], stdout=subprocess.PIPE,
                                   stderr=subprocess.STDOUT, text=True)
        local = copy_workflow(base / "local", reference=True)
        r_local, t_local = _snakemake(local, "-j2", *TARGETS, *DAG_ARGS)
        started = starter.communicate(timeout=300)[0]
        assert starter.returncode == 0, f"slurm_local.sh start failed:\n{started}"
        assert r_local.returncode == 0, f"local run failed:\n{r_local.stderr[-6000:]}"
        pids = {d: int((state / "pids" / f"{d}.pid").read_text()) for d in ("munged", "slurmctld", "slurmd")}
        yield {"state": state, "base": base, "local": local, "t_local": t_local}
    finally:
        if starter is not None and starter.poll() is None:
            starter.communicate(timeout=300)  # stop only once start is done
        r = _script("stop", timeout=120)
        after = _script("status", timeout=60)
        still = [f"{d} {p}" for d, p in pids.items() if Path(f"/proc/{p}").exists()
                 and Path(f"/proc/{p}/comm").read_text().strip() == d]
        assert r.returncode == 0, f"slurm_local.sh stop failed:\n{r.stdout}\n{r.stderr}"
        assert after.returncode == 1 and after.stdout.count("not running") == 3, after.stdout
        assert not still, f"still running after stop: {still}"


@pytest.fixture(scope="module")
def runs(cluster):
    """The SLURM run of the DAG the local reference run built."""
    slurm = copy_workflow(cluster["base"] / "slurm", reference=True)
    r_slurm, t_slurm = _snakemake(slurm, *SLURM_ARGS, *TARGETS, *DAG_ARGS)
    jobs = _jobs()  # read at once: slurmctld forgets a job MinJobAge after its end
    assert r_slurm.returncode == 0, f"SLURM run failed:\n{r_slurm.stdout[-3000:]}\n{r_slurm.stderr[-6000:]}"
    print(f"\nwall time: local -j2 {cluster['t_local']:.0f} s, SLURM {t_slurm:.0f} s")
    return {"local": cluster["local"], "slurm": slurm, "out": r_slurm.stdout + r_slurm.stderr, "jobs": jobs,
            "jobcomp": (cluster["state"] / "log" / "jobcomp.log").read_text()}


def _job_blocks(out: str) -> list[dict]:
    """Each job of a Snakemake run's log: rule, local or not, jobid, wildcards, resources."""
    blocks = []
    for m in re.finditer(r"^(local)?rule (\w+):\n((?:    .*\n)+)", out, re.M):
        body = m.group(3)
        fields = dict(re.findall(r"^    (\w+): (.*)$", body, re.M))
        blocks.append({"local": bool(m.group(1)), "rule": m.group(2), "jobid": fields["jobid"],
                       "wildcards": fields.get("wildcards", ""), "threads": int(fields.get("threads", 1)),
                       "resources": dict(kv.split("=", 1) for kv in fields["resources"].split(", "))})
    return blocks


@needs_cluster
def test_every_cluster_rule_ran_as_a_slurm_job(runs):
    out, jobs = runs["out"], runs["jobs"]
    run_id = re.search(r"^SLURM run ID: (\S+)$", out, re.M).group(1)
    submitted = dict(re.findall(r"^Job (\d+) has been submitted with SLURM jobid (\d+) ", out, re.M))
    blocks = _job_blocks(out)
    stats = int(re.search(r"^Job stats:\n(?:.*\n)*?total\s+(\d+)$", out, re.M).group(1))
    assert len(blocks) == stats > 0, (len(blocks), stats)
    assert {b["rule"] for b in blocks if b["local"]} == LOCAL_RULES
    cluster_blocks = [b for b in blocks if not b["local"]]
    faithful = {"train", "evaluate", "scenario", "aggregate", "figures", "check_table"}
    # EKM+ left out (DAG_ARGS): no ekm_plus_* rule
    assert {b["rule"] for b in cluster_blocks} == faithful | {"check"}
    for b in blocks:
        if b["local"]:
            assert b["jobid"] not in submitted, b
            continue
        sid = submitted[b["jobid"]]
        assert sid in jobs, f"slurmctld has no record of job {sid} ({b['rule']}): MinJobAge passed?"
        rec = jobs[sid]  # SLURM's record of it
        assert rec["JobName"] == run_id and rec["WorkDir"] == str(runs["slurm"]), rec
        assert rec["JobState"] == "COMPLETED" and rec["ExitCode"] == "0:0", rec
        assert rec["Comment"] == f"rule_{b['rule']}" or rec["Comment"].startswith(f"rule_{b['rule']}_wildcards_"), rec
        assert rec["NumCPUs"] == str(b["threads"]), rec
        assert rec["MinMemoryNode"] == f"{b['resources']['mem_mb']}M", rec
        minutes = int(b["resources"]["runtime"])
        assert rec["TimeLimit"] == f"{minutes // 60:02d}:{minutes % 60:02d}:00", rec
        assert re.search(rf"^JobId={sid} .*Name={run_id} JobState=COMPLETED ", runs["jobcomp"], re.M), sid
    # nothing else ran under this run's name, and no job twice
    ours = {i for i, rec in jobs.items() if rec.get("JobName") == run_id}
    assert ours == set(submitted.values()) and len(submitted) == len(cluster_blocks)


def _strip_key(obj, key):
    if isinstance(obj, dict):
        return {k: _strip_key(v, key) for k, v in obj.items() if k != key}
    if isinstance(obj, list):
        return [_strip_key(v, key) for v in obj]
    return obj


def _timing_free(rel: str, path: Path):
    """The file's content with its timing fields (TIMING above) taken out."""
    if rel.startswith("results/benchmarks/") and rel.endswith(".tsv"):
        lines = path.read_text().splitlines()
        return lines[0], len(lines)
    if rel.startswith("results/scenarios/") and path.name in ("summary.json", "variants.json"):
        data = json.loads(path.read_text())
        assert TIMING_JSON_KEY in json.dumps(data), rel
        return _strip_key(data, TIMING_JSON_KEY)
    if rel == "results/REPORT.md":
        lines = path.read_text().splitlines()
        assert sum(line.startswith(TIMING_REPORT_LINE) for line in lines) == 1, rel
        return [line for line in lines if not line.startswith(TIMING_REPORT_LINE)]
    return path.read_bytes()


@needs_cluster
def test_the_slurm_run_gives_the_local_runs_results(runs):
    files = {}
    for name in ("local", "slurm"):
        res = runs[name] / "results"
        files[name] = sorted(str(p.relative_to(runs[name])) for p in res.rglob("*") if p.is_file())
    assert files["local"] == files["slurm"]
    assert len(files["local"]) > 100
    differ = [rel for rel in files["local"]
              if _timing_free(rel, runs["local"] / rel) != _timing_free(rel, runs["slurm"] / rel)]
    assert not differ, f"differ beyond their timing fields: {differ}"


@needs_cluster
def test_a_rule_that_fails_under_slurm_is_reported_within_a_minute(cluster):
    wd = copy_workflow(cluster["base"] / "fail", reference=True)
    # a value only the job's own config check rejects: the DAG builds, the train job fails
    cmd = [sys.executable, "-m", "snakemake", *SLURM_ARGS, "--retries", "0",
           "results/train/indirect/seed0/train.mcap", "--configfile", CONFIG,
           "--config", "architecture={beta: broken}"]
    p = subprocess.Popen(cmd, cwd=wd, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[tuple[float, str]] = []
    reader = threading.Thread(target=lambda: lines.extend((time.time(), ln) for ln in p.stdout), daemon=True)
    reader.start()
    try:
        p.wait(timeout=RUN_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        p.kill()
        pytest.fail(f"snakemake still waiting {RUN_TIMEOUT_S} s after the start: a hang\n"
                    + "".join(ln for _, ln in lines)[-3000:])
    t_exit = time.time()
    reader.join(timeout=10)
    out = "".join(ln for _, ln in lines)
    assert p.returncode != 0, out[-3000:]
    sid = re.search(r"^Job \d+ has been submitted with SLURM jobid (\d+) ", out, re.M).group(1)
    jobs = _jobs()
    assert sid in jobs, f"slurmctld has no record of job {sid}"
    rec = jobs[sid]
    assert rec["JobState"] == "FAILED" and rec["Comment"] == "rule_train_wildcards_indirect_0", rec
    assert "architecture.beta" in (wd / "results/logs/train/indirect/seed0.log").read_text()
    t_end = _slurm_time(rec["EndTime"])
    reported = [t for t, ln in lines if f"SLURM-job '{sid}' failed" in ln]
    assert reported, out[-3000:]
    # SLURM's EndTime is whole seconds: allow one
    assert reported[0] - t_end <= FAIL_WITHIN_S + 1, (reported[0] - t_end, out[-3000:])
    assert t_exit - t_end <= FAIL_WITHIN_S + 1, (t_exit - t_end, out[-3000:])
    print(f"\nfailed job {sid} ended {rec['EndTime']}: reported after {reported[0] - t_end:.0f} s, "
          f"snakemake exited after {t_exit - t_end:.0f} s")
