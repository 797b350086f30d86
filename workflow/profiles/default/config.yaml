# Local runs. Snakemake looks for profiles/default/ beside the Snakefile, and the top-level
# `profiles` is a link to workflow/profiles: `snakemake -j2` on a fresh clone uses this
# profile (it says so: "Using workflow specific profile profiles/default").
# Another: --workflow-profile <dir>.
cores: 2
printshellcmds: true
show-failed-logs: true
rerun-incomplete: true
latency-wait: 5
# Snakemake's default, the ILP scheduler, solves a PuLP/CBC problem at every scheduling round:
# on 2 cores and 62 jobs that is about 80 s of CPU the jobs cannot use. The greedy one picks
# the same kind of jobs by priority and resources; the outputs do not depend on the order.
# Measured (farm-bench -n 3 --vs, `snakemake -j2 --forceall`, warm caches, 2026-12-24):
# greedy 170 s wall median (157-174), 318 s of CPU; ilp 207 s (191-226), 397 s; paired wall
# ratio 0.82 (0.70-0.91). The SLURM profile keeps the default.
scheduler: greedy
default-resources:
  mem_mb: 1000
  runtime: 30
