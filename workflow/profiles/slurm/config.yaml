# The same workflow, unchanged, on a SLURM cluster:
#   pip install -e '.[slurm]'        # snakemake-executor-plugin-slurm
#   snakemake --workflow-profile workflow/profiles/slurm
# Each rule's threads, mem_mb and runtime [min] become the job's --cpus-per-task, --mem and
# --time. Set your account / partition below (or with --default-resources on the command line).
executor: slurm
jobs: 100                    # at most this many SLURM jobs queued at once
latency-wait: 60             # [s] shared file systems are slow to show new files
retries: 1
rerun-incomplete: true
printshellcmds: true
show-failed-logs: true
default-resources:
  mem_mb: 1000
  runtime: 30
  # slurm_account: "my_account"
  # slurm_partition: "short"
