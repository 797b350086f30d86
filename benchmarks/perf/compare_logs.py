"""Do two MCAP logs of the same run give the same tables? (``read_topic`` of every topic)

    python benchmarks/perf/compare_logs.py OLD.mcap NEW.mcap

For issue 13: a log of the hand-written JSON writer against the SDK's log of the same run
(same config, snapshot and seed). Same topics, same columns in the same order, the same
number of rows; numbers equal to 9 significant digits (what the old writer wrote for the
per-step messages), text equal, lists of objects (scene entities) equal as parsed JSON.
Exit status 0 if they agree, 1 if not (each difference printed).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from hybridnav.recording import read_topic, summarize  # noqa: E402

REL = 5e-9  # half a unit in the 9th significant digit


def compare(old: str, new: str) -> list[str]:
    problems = []
    topics = summarize(old)["topics"]
    if summarize(new)["topics"] != topics:
        return [f"topics: {topics} vs {summarize(new)['topics']}"]
    for topic in topics:
        a, b = read_topic(old, topic), read_topic(new, topic)
        if list(a.columns) != list(b.columns) or len(a) != len(b):
            problems.append(f"{topic}: {len(a)} x {list(a.columns)} vs {len(b)} x {list(b.columns)}")
            continue
        worst = 0.0
        for col in a.columns:
            x, y = a[col], b[col]
            if x.dtype.kind in "fiub" and y.dtype.kind in "fiub":
                xa, ya = x.to_numpy(float), y.to_numpy(float)
                ok = np.array_equal(np.isnan(xa), np.isnan(ya))
                diff = np.abs(xa - ya)[~np.isnan(xa)] if ok else np.array([np.inf])
                scale = np.maximum(np.abs(xa[~np.isnan(xa)]), 1e-12) if ok else 1.0
                rel = float(np.max(diff / scale, initial=0.0))
                worst = max(worst, rel)
                if rel > REL:
                    problems.append(f"{topic} {col}: relative difference {rel:.3g}")
            elif any(json.loads(p) != json.loads(q) if col in ("entities", "deletions") else
                     str(p) != str(q) for p, q in zip(x, y, strict=True)):
                problems.append(f"{topic} {col}: values differ")
        print(f"{topic}: {len(a)} rows x {len(a.columns)} columns, the same columns; largest "
              f"relative difference of a number {worst:.2g}")
    return problems


def main(argv=None) -> int:
    old, new = (argv if argv is not None else sys.argv[1:])[:2]
    problems = compare(old, new)
    for p in problems:
        print("DIFFERENT:", p)
    print("the same tables" if not problems else f"{len(problems)} differences")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
