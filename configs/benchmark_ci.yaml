# The benchmark reduced for CI (tests/test_benchmark.py): 3 worlds, every controller,
# runs capped at 20 simulated seconds. See configs/benchmark.yaml for the keys.
seed: 0
worlds: 3
noise_seed: 0
controllers: [proportional, oracle, dwa, indirect, direct]
ekm_seed: 0
shards: 1
max_time_s: 20.0
