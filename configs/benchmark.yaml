# The benchmark (issue 28; `snakemake -j2 benchmark`): every controller on a suite of
# generated worlds (hybridnav/experiments/worldgen.py), at the at-fault success rule.
# Its own file, so that the experiment config's keys and fingerprint stay as they are;
# another one is chosen with `--config benchmark=configs/benchmark_ci.yaml`.
seed: 0              # the suite's seed: world i is drawn from default_rng([seed, i])
worlds: 50           # the suite's size
noise_seed: 0        # each world's noise seed: default_rng([noise_seed, i]), the same for every controller
# baselines (hybridnav/experiments/baselines.py; proportional_reverse, the proportional controller
# shipped until 2026-12-24: benchmarks/studies/benchmark_validation/)
# and the EKMs of the experiment config
# (indirect, direct: the final snapshot of training seed `ekm_seed`, trained by the paper DAG)
controllers: [proportional, proportional_reverse, oracle, dwa, indirect, direct, ekm_plus_indirect, ekm_plus_direct]
ekm_seed: 0
shards: 5            # jobs per controller (every 5th world from the k-th): 2 cores stay busy
max_time_s: null     # [s] null: each world's own time limit (60 s + 60 s per metre of optimal path)
