#!/usr/bin/env bash
# The DAG twice, in two fresh copies of the workflow, and what matched (issue 7, item 1).
#
#   benchmarks/perf/determinism_dag.sh [CONFIG] [JOBS]     # default configs/ci_small.yaml, 2
#
# Runs `snakemake -j JOBS --configfile CONFIG` in two temporary copies of the tree, then
# compares, between the copies:
#   - results/aggregate/*.csv and metrics.json          byte for byte (diff)
#   - results/eval/**/*.parquet, scenario trajectories   as pandas frames (exactly equal)
#   - results/train/**/*.npz                             byte for byte
#   - every results/**/*.mcap                            decoded messages (topic, schema,
#                                                        time, JSON body) with
#                                                        hybridnav.recording.iter_messages
#   - scenario summary.json                              all keys but wall_time_s
# Prints one line per group and exits 1 if anything differed. Wall times (benchmark TSVs,
# logs, REPORT.md's timing table, MCAP metadata with host and date) are not compared.
# See docs/reliability.md.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
CONFIG="${1:-configs/ci_small.yaml}"
JOBS="${2:-2}"
WORK="$(mktemp -d "${TMPDIR:-/tmp}/hybridnav-determinism.XXXXXX")"
trap 'rm -rf "$WORK"' EXIT

run_copy() {
    local dst="$1"
    mkdir -p "$dst"
    cp "$ROOT/Snakefile" "$dst/"
    cp -r "$ROOT/workflow" "$ROOT/configs" "$dst/"
    [ -d "$ROOT/docs" ] && cp -r "$ROOT/docs" "$dst/"   # REPORT.md includes docs/findings.md
    [ -e "$ROOT/profiles" ] && cp -P "$ROOT/profiles" "$dst/profiles"
    local t0=$SECONDS
    # The final `check` job may fail on a small config's metrics (it is a real check);
    # everything up to REPORT.md must exist.
    if ! (cd "$dst" && snakemake -j "$JOBS" --configfile "$CONFIG" >"$dst/snakemake.log" 2>&1); then
        if [ ! -f "$dst/results/REPORT.md" ]; then
            echo "snakemake failed in $dst:" >&2
            tail -40 "$dst/snakemake.log" >&2
            exit 2
        fi
    fi
    echo "run $(basename "$dst"): $((SECONDS - t0)) s"
}

echo "config $CONFIG, -j $JOBS, in $WORK"
run_copy "$WORK/a"
run_copy "$WORK/b"

status=0
n_csv=0
for f in "$WORK"/a/results/aggregate/*.csv "$WORK"/a/results/aggregate/metrics.json; do
    rel="${f#"$WORK"/a/}"
    if diff -q "$f" "$WORK/b/$rel" >/dev/null; then
        n_csv=$((n_csv + 1))
    else
        echo "DIFFER  $rel"
        diff "$f" "$WORK/b/$rel" | head -10
        status=1
    fi
done
echo "aggregate: $n_csv files byte-identical (results/aggregate/*.csv, metrics.json)"

python - "$WORK/a/results" "$WORK/b/results" <<'EOF' || status=1
import json
import sys
from pathlib import Path

import pandas as pd

from hybridnav.recording import iter_messages

a, b = Path(sys.argv[1]), Path(sys.argv[2])
bad = 0


def compare(kind, files, same):
    global bad
    ok = 0
    for f in files:
        rel = f.relative_to(a)
        g = b / rel
        if not g.exists():
            print(f"MISSING {rel} in the second run")
            bad += 1
        elif same(f, g):
            ok += 1
        else:
            print(f"DIFFER  {rel}")
            bad += 1
    print(f"{kind}: {ok} of {len(files)} identical")


def frames(f, g):
    try:
        pd.testing.assert_frame_equal(pd.read_parquet(f), pd.read_parquet(g), check_exact=True)
        return True
    except AssertionError:
        return False


def summaries(f, g):
    x, y = json.loads(f.read_text()), json.loads(g.read_text())
    for d in (x, y):
        d.pop("wall_time_s", None)
        for v in d.get("variants", []):
            v.pop("wall_time_s", None)
    return x == y


n_msgs = 0


def mcap(f, g):
    global n_msgs
    x, y = list(iter_messages(f)), list(iter_messages(g))
    n_msgs += len(x)
    return x == y


compare("snapshots (.npz bytes)", sorted(a.rglob("*.npz")), lambda f, g: f.read_bytes() == g.read_bytes())
compare("tables (.parquet frames)", sorted(a.rglob("*.parquet")), frames)
compare("scenario summaries (json, without wall_time_s)",
        sorted(a.rglob("summary.json")) + sorted(a.rglob("variants.json")), summaries)
compare("events (.json bytes)", sorted(a.rglob("events.json")), lambda f, g: f.read_bytes() == g.read_bytes())
compare("MCAP logs (decoded messages)", sorted(a.rglob("*.mcap")), mcap)
print(f"  ({n_msgs} MCAP messages compared)")
sys.exit(1 if bad else 0)
EOF

if [ "$status" -eq 0 ]; then
    echo "IDENTICAL: both runs gave the same results"
else
    echo "DIFFERENT: see the lines above" >&2
fi
exit "$status"
