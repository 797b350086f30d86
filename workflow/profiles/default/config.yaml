# Local runs. Snakemake picks this workflow profile up by itself (workflow/profiles/default);
# `snakemake -j2` on a fresh clone therefore uses it. Another: --workflow-profile <dir>.
cores: 2
printshellcmds: true
show-failed-logs: true
rerun-incomplete: true
latency-wait: 5
default-resources:
  mem_mb: 1000
  runtime: 30
