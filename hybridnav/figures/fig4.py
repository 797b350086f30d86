"""Fig. 4: the mean positioning error E (Eq. 11) against training steps, both methods.

Mean ± std over seeds (shaded) from ``E_summary.csv``, each seed thin from ``E.csv``;
steps on the x-axis in units of 10,000 like the paper.
"""

from __future__ import annotations

from pathlib import Path

from hybridnav.figures.common import (
    aggregate_main,
    figure,
    method_order,
    read_csv,
    savefig,
    style_of,
)

N = 4
STEP_UNIT = 10_000  # x-axis unit [steps], as in the paper


def inputs(aggregate: str | Path) -> list[Path]:
    a = Path(aggregate)
    return [a / "E.csv", a / "E_summary.csv"]


def make(aggregate: str | Path, out_dir: str | Path) -> dict:
    """Draw Fig. 4 from ``aggregate``/E.csv and E_summary.csv; returns fig4.json's numbers."""
    per_seed_path, summary_path = inputs(aggregate)
    per_seed = read_csv(per_seed_path, "per-seed E table", ["method", "seed", "snapshot_step", "E_m"])
    summ = read_csv(summary_path, "E summary table",
                    ["method", "snapshot_step", "E_mean_m", "E_std_m", "n_seeds"])
    fig, ax = figure(figsize=(3.4, 2.5))
    fig.subplots_adjust(left=0.17, right=0.97, bottom=0.17, top=0.96)
    numbers: dict = {"step_unit": STEP_UNIT, "methods": {}}
    for m in method_order(summ["method"]):
        st = style_of(m)
        s = summ[summ["method"] == m].sort_values("snapshot_step")
        x = s["snapshot_step"].to_numpy(float) / STEP_UNIT
        mean = s["E_mean_m"].to_numpy(float)
        std = s["E_std_m"].fillna(0.0).to_numpy(float)
        seeds = {}
        for seed, g in per_seed[per_seed["method"] == m].groupby("seed", sort=True):
            g = g.sort_values("snapshot_step")
            ax.plot(g["snapshot_step"].to_numpy(float) / STEP_UNIT, g["E_m"].to_numpy(float),
                    color=st["color"], linewidth=0.4, alpha=0.45)
            seeds[str(int(seed))] = {"snapshot_step": g["snapshot_step"].astype(int).tolist(),
                                     "E_m": g["E_m"].tolist()}
        # spread: min-max over seeds (mean ± std would go below zero on the log axis)
        lo = s["E_min_m"].to_numpy(float) if "E_min_m" in s else mean - std
        hi = s["E_max_m"].to_numpy(float) if "E_max_m" in s else mean + std
        ax.fill_between(x, lo, hi, color=st["color"], alpha=0.18, linewidth=0)
        ax.plot(x, mean, color=st["color"], linestyle=st["linestyle"], marker=st["marker"], markersize=2.5,
                label=m)
        numbers["methods"][m] = {
            "snapshot_step": s["snapshot_step"].astype(int).tolist(),
            "E_mean_m": mean, "E_std_m": std, "E_min_m": lo, "E_max_m": hi,
            "n_seeds": s["n_seeds"].astype(int).tolist(),
            # 95 % bootstrap interval of the mean over seeds (hybridnav.analysis.intervals)
            "E_ci_low_m": s["E_ci_low_m"].to_numpy(float) if "E_ci_low_m" in s else None,
            "E_ci_high_m": s["E_ci_high_m"].to_numpy(float) if "E_ci_high_m" in s else None,
            "seeds": seeds,
        }
    ax.set_xlabel(f"time steps (×{STEP_UNIT:,})")
    # log scale: untrained maps (and any that drive off) are metres off, trained ones mm
    ax.set_yscale("log")
    ax.set_ylabel("E (m, log scale)")
    ax.set_xlim(left=0)
    ax.legend(frameon=False)
    return savefig(fig, out_dir, N, numbers)


def main(argv=None) -> int:
    return aggregate_main(N, __doc__.splitlines()[0], make, argv)


if __name__ == "__main__":
    raise SystemExit(main())
