# The same workflow, unchanged, on a SLURM cluster (workflow/README.md, "On a SLURM cluster"):
#   pip install -e '.[slurm]'        # snakemake-executor-plugin-slurm >= 2.1
#   snakemake --workflow-profile workflow/profiles/slurm
# Each rule's threads, mem_mb and runtime [min] become the job's --cpus-per-task, --mem and
# --time. Every rule with a command sets all three; the default-resources below are for
# any that does not.
#
# Account and partition: without them the plugin guesses the account (from sacct) and
# takes the cluster's default partition. To set them, either uncomment them below, or
# give them on the command line WITH every default resource: `--default-resources`
# replaces this profile's whole block, and a rule without its own runtime would then be
# submitted without --time (checked with a dry run, issue 22):
#   snakemake --workflow-profile workflow/profiles/slurm \
#     --default-resources mem_mb=1000 runtime=30 slurm_account=my_account slurm_partition=short
# (A --profile of your own does not help: this workflow profile's default-resources win.)
# On a cluster without accounting (no slurmdbd) leave slurm_account unset: the plugin
# checks a given account with sacctmgr / sshare, which fail there.
executor: slurm
jobs: 100                    # at most this many SLURM jobs queued at once
latency-wait: 60             # [s] shared file systems are slow to show new files
retries: 1
rerun-incomplete: true
printshellcmds: true
show-failed-logs: true
# Job status: squeue, not the plugin's default sacct, which needs slurmdbd: without it
# sacct fails, the plugin takes every job for still running and waits for ever (issue 22).
# squeue sees a finished job for the cluster's MinJobAge seconds (`scontrol show config |
# grep MinJobAge`; SLURM's default is 300). The plugin uses squeue only while MinJobAge >=
# 3 x slurm-init-seconds-before-status-checks (here 120 s) and falls back to sacct below
# that: with accounting that is what it should do; without accounting MinJobAge must
# be >= 120 s.
slurm-status-command: squeue
# [s] The first status check, and the interval again after every check that sees a job
# finish; without one, the interval grows by 10 s per check up to 180 s (the plugin's
# rule). 40 s is the plugin's default, light on a shared slurmctld. On a private cluster
# with short jobs (workflow/slurm_local.sh) pass --slurm-init-seconds-before-status-checks 2.
slurm-init-seconds-before-status-checks: 40
default-resources:
  mem_mb: 1000
  runtime: 30
  # slurm_account: "my_account"
  # slurm_partition: "short"
