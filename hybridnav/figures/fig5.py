"""Fig. 5: (a) the target reaching probability P(ε) and (b) the normalised time-to-target
T(ε) (Eq. 12) after training, both methods: the mean over seeds and its 95 % bootstrap
interval (shaded; the JSON also has the std), ε in mm."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hybridnav.figures.common import (
    aggregate_main,
    figure,
    method_order,
    read_csv,
    savefig,
    style_of,
)

N = 5


def inputs(aggregate: str | Path) -> list[Path]:
    return [Path(aggregate) / "PT_summary.csv"]


def make(aggregate: str | Path, out_dir: str | Path) -> dict:
    """Draw Fig. 5 from ``aggregate``/PT_summary.csv; returns fig5.json's numbers."""
    (path,) = inputs(aggregate)
    df = read_csv(path, "P/T summary table", ["method", "eps_m", "P_mean", "P_std", "T_mean", "T_std"])
    fig, (ax_p, ax_t) = figure(1, 2, figsize=(6.4, 2.5))
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.2, top=0.93, wspace=0.3)
    numbers: dict = {"methods": {}}
    for m in method_order(df["method"]):
        st = style_of(m)
        g = df[df["method"] == m].sort_values("eps_m")
        eps_mm = g["eps_m"].to_numpy(float) * 1000.0
        out = {"eps_m": g["eps_m"].to_numpy(float)}
        for ax, key in ((ax_p, "P"), (ax_t, "T")):
            mean = g[f"{key}_mean"].to_numpy(float)
            std = g[f"{key}_std"].fillna(0.0).to_numpy(float)
            ok = np.isfinite(mean)  # T is undefined where no target came that close
            if f"{key}_ci_low" in g:  # the 95 % bootstrap interval over seeds (hybridnav.analysis.intervals)
                lo, hi = g[f"{key}_ci_low"].to_numpy(float), g[f"{key}_ci_high"].to_numpy(float)
            else:  # an older table: mean ± std
                lo, hi = mean - std, mean + std
            band = ok & np.isfinite(lo) & np.isfinite(hi)
            ax.fill_between(eps_mm[band], lo[band], hi[band], color=st["color"], alpha=0.18, linewidth=0)
            out[f"{key}_ci_low"], out[f"{key}_ci_high"] = lo, hi
            ax.plot(eps_mm[ok], mean[ok], color=st["color"], linestyle=st["linestyle"], marker=st["marker"],
                    markersize=2.5, label=m)
            out[f"{key}_mean"] = mean
            out[f"{key}_std"] = std
        numbers["methods"][m] = out
    ax_p.set_xlabel("ε (mm)")
    ax_p.set_ylabel("P(ε)")
    ax_p.set_ylim(0, 1.02)
    ax_t.set_xlabel("ε (mm)")
    ax_t.set_ylabel("T(ε) (time steps per m)")
    ax_t.set_ylim(bottom=0)
    for ax, tag in ((ax_p, "(a)"), (ax_t, "(b)")):
        ax.set_xlim(left=0)
        ax.set_title(tag, loc="left")
    ax_p.legend(frameon=False, loc="lower right")
    return savefig(fig, out_dir, N, numbers)


def main(argv=None) -> int:
    return aggregate_main(N, __doc__.splitlines()[0], make, argv)


if __name__ == "__main__":
    raise SystemExit(main())
