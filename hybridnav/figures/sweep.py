"""One sweep's figure: E, P(10 mm) and T(10 mm) of the final maps against the swept
parameter, per method: the mean over seeds (line), the 95 % bootstrap interval (shaded)
and every seed (dots). Reads ``<sweep>_summary.csv`` and ``<sweep>.csv`` (``hybridnav
sweep results``); writes ``<sweep>.{png,pdf,json}``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hybridnav.figures.common import figure, method_order, read_csv, save_named, style_of

PANELS = (("E_m", "E (mm, log)", 1000.0), ("P_10mm", "P(10 mm)", 1.0), ("T_10mm", "T(10 mm) (steps per m)", 1.0))


def make(table: str | Path, summary: str | Path, out_dir: str | Path, name: str, label: str,
         axis: str = "linear") -> dict:
    """Draw sweep ``name`` (x label ``label``, ``axis`` linear or log2); returns its numbers."""
    per = read_csv(table, f"sweep {name} table", ["value", "method", "seed", *[p[0] for p in PANELS]])
    summ = read_csv(summary, f"sweep {name} summary", ["value", "method", "metric", "mean", "ci_low", "ci_high"])
    fig, axes = figure(1, 3, figsize=(7.2, 2.4))
    fig.subplots_adjust(left=0.07, right=0.99, bottom=0.2, top=0.9, wspace=0.35)
    numbers: dict = {"sweep": name, "label": label, "interval": "95 % bootstrap over seeds", "methods": {}}
    for m in method_order(summ["method"]):
        st = style_of(m)
        out: dict = {}
        for ax, (key, ylabel, scale) in zip(axes, PANELS, strict=True):
            g = summ[(summ["method"] == m) & (summ["metric"] == key)].sort_values("value")
            x = g["value"].to_numpy(float)
            mean, lo, hi = (g[c].to_numpy(float) for c in ("mean", "ci_low", "ci_high"))
            band = np.isfinite(lo) & np.isfinite(hi)
            ax.fill_between(x[band], lo[band] * scale, hi[band] * scale, color=st["color"], alpha=0.18,
                            linewidth=0)
            ok = np.isfinite(mean)
            ax.plot(x[ok], mean[ok] * scale, color=st["color"], linestyle=st["linestyle"], marker=st["marker"],
                    markersize=3, label=m)
            s = per[per["method"] == m]
            ax.plot(s["value"].to_numpy(float), s[key].to_numpy(float) * scale, linestyle="none", marker=".",
                    markersize=2.5, color=st["color"], alpha=0.5)
            ax.set_ylabel(ylabel)
            ax.set_xlabel(label)
            if axis == "log2":
                ax.set_xscale("log", base=2)
            out[key] = {"value": x, "mean": mean, "ci_low": lo, "ci_high": hi,
                        "seeds": {"value": s["value"].to_numpy(float), "seed": s["seed"].to_numpy(int),
                                  "y": s[key].to_numpy(float)}}
        numbers["methods"][m] = out
    axes[1].set_ylim(0, 1.02)
    axes[0].set_yscale("log")  # E runs from millimetres to the metres of a map that drives off
    axes[2].set_ylim(bottom=0)
    axes[0].legend(frameon=False, fontsize=6)
    return save_named(fig, out_dir, name, numbers)
