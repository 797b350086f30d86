#!/usr/bin/env bash
# Sensitivity study: does the Khepera's acceleration limit (0.2 m/s², sourced) explain the
# gap between the reproduced E, T and the paper's? Trains both methods at paper scale with
# the sourced robot and with a 25x acceleration limit (configs/robots/khepera_fast_accel.yaml),
# the same hyper-parameters, and evaluates the final maps on the fixed test set (nothing is
# chosen from these numbers). Output: results/reference/sensitivity_accel.csv (~4 min, 2 cores).
set -euo pipefail
out=results/reference/sensitivity_accel.csv
rm -f "$out"
for cfg in configs/paper.yaml configs/sensitivity_fast_accel.yaml; do
  python benchmarks/tune_ekm.py --config "$cfg" --set test --steps 100000 --seeds 0 1 2 \
    --trial '{}' --out "$out"
done
