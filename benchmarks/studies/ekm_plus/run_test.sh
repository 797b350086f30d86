#!/bin/sh
# The pick (configs/extended.yaml) on the test and holdout sets with the DAG's protocol:
# `hybridnav train` for each method and seed of the config, `hybridnav evaluate` of the
# final snapshot on the default set (test) and on holdout. Outputs under results/ekm_plus/.
#   nice sh benchmarks/studies/ekm_plus/run_test.sh
set -e
OUT=${OUT:-results/ekm_plus}
for m in indirect direct; do
  for s in 0 1 2 3 4; do
    d=$OUT/$m/seed$s
    hybridnav train --config configs/extended.yaml --method $m --seed $s --out $d --no-mcap
    hybridnav evaluate --config configs/extended.yaml --snapshot $d/snap_100000.npz --out $d/test.parquet --no-mcap
    hybridnav evaluate --config configs/extended.yaml --snapshot $d/snap_100000.npz --set holdout --out $d/holdout.parquet --no-mcap
  done
done
