#!/usr/bin/env bash
# Motor sensitivity study (issue 12): how much do the wheel-speed response and its time
# constant move E, P and T? Trains both methods at paper scale with configs/paper.yaml as
# it is, with the sourced speed-mode robot (first-order lag, tau = 0.03 s) and with tau
# replaced by 0 (ideal), 0.1 and 0.3 s (robot_overrides: nothing else changes), and with
# the robot file swapped for the position-mode ramp (configs/robots/khepera_position_mode.yaml,
# 0.2 m/s², the project's first motor). The final maps are evaluated on the fixed test set
# (nothing is chosen from these numbers). The `overrides` column tells the robots apart.
# Output: results/reference/sensitivity_motor.csv (88 s wall on 2 cores with the numba
# kernels of issue 19; ~25 min before them).
set -euo pipefail
out=results/reference/sensitivity_motor.csv
tmp="$out.tmp"
rm -f "$tmp"
for trial in '{}' '{"robot_overrides.motor_time_constant_s": 0.0}' \
    '{"robot_overrides.motor_time_constant_s": 0.1}' \
    '{"robot_overrides.motor_time_constant_s": 0.3}' \
    '{"robot": "robots/khepera_position_mode.yaml"}'; do
  python benchmarks/studies/ekm_search/tune_ekm.py --config configs/paper.yaml --set test \
    --steps 100000 --seeds 0 1 2 --trial "$trial" --out "$tmp"
done
mv "$tmp" "$out"
