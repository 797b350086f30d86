# Local runs. Snakemake looks for profiles/default/ beside the Snakefile, and the top-level
# `profiles` is a link to workflow/profiles: `snakemake -j2` on a fresh clone uses this
# profile (it says so: "Using workflow specific profile profiles/default").
# Another: --workflow-profile <dir>.
cores: 2
printshellcmds: true
show-failed-logs: true
rerun-incomplete: true
latency-wait: 5
default-resources:
  mem_mb: 1000
  runtime: 30
