"""The benchmark's figure (issue 28): each controller's success against the worlds' difficulty.

The worlds in order of difficulty (``difficulty_rank`` of the suite, 1 = the easiest) cut
into ``BINS`` groups of about equal size; each controller's success rate in a group is
plotted at the group's mean difficulty, and every run is a tick at its world's difficulty
(top row: success, bottom row: failure) under the curves. Written to
``benchmark_success.{png,pdf,json}`` with the rates it plots.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hybridnav.figures.common import figure, save_named

STEM = "benchmark_success"
BINS = 5


def plot(rows: list[dict], out_dir: str | Path) -> dict:
    """Draw ``rows`` (runs.csv rows of :func:`hybridnav.analysis.benchmark.run_rows`)."""
    fig, ax = figure(figsize=(7.0, 4.2))
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    numbers: dict = {"bins": BINS, "controllers": {}}
    for k, c in enumerate(controllers):
        mine = sorted((r for r in rows if r["controller"] == c), key=lambda r: float(r["difficulty"]))
        d = np.array([float(r["difficulty"]) for r in mine])
        s = np.array([float(bool(r["success"])) for r in mine])
        groups = np.array_split(np.arange(len(mine)), min(BINS, len(mine)))
        x = [float(d[g].mean()) for g in groups if g.size]
        y = [float(s[g].mean()) for g in groups if g.size]
        line, = ax.plot(x, y, "o-", label=f"{c} ({100 * s.mean():.0f} %)")
        jitter = 0.012 * (k - (len(controllers) - 1) / 2)
        ax.plot(d, np.where(s > 0, 1.06, -0.06) + jitter, "|", color=line.get_color(), ms=6, alpha=0.7)
        numbers["controllers"][c] = {"difficulty": x, "success_rate": y, "worlds": len(mine),
                                     "success": float(s.mean()) if len(s) else None}
    ax.set_xlabel("world difficulty (mean oriented percentile rank of the metrics)")
    ax.set_ylabel("success rate (at-fault rule)")
    ax.set_ylim(-0.12, 1.12)
    ax.set_title("Success against difficulty; ticks: each run (top: success)")
    ax.legend(fontsize=7, loc="lower left")
    return save_named(fig, out_dir, STEM, numbers)
