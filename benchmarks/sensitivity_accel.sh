#!/usr/bin/env bash
# Sensitivity study: does the Khepera's acceleration limit (0.2 m/s², sourced) explain the
# gap between the reproduced E, T and the paper's? Trains both methods at paper scale with
# configs/paper.yaml as it is, once with the sourced robot and once with the robot file
# swapped for configs/robots/khepera_fast_accel.yaml (the same Khepera with a 25x
# acceleration limit; a test keeps the two robot files equal in every other key), and
# evaluates the final maps on the fixed test set (nothing is chosen from these numbers).
# The `overrides` column of the output tells the two apart.
# Output: results/reference/sensitivity_accel.csv (~4 min, 2 cores).
set -euo pipefail
out=results/reference/sensitivity_accel.csv
tmp="$out.tmp"
rm -f "$tmp"
for trial in '{}' '{"robot": "robots/khepera_fast_accel.yaml"}'; do
  python benchmarks/tune_ekm.py --config configs/paper.yaml --set test --steps 100000 \
    --seeds 0 1 2 --trial "$trial" --out "$tmp"
done
mv "$tmp" "$out"
