"""Fig. 6: the neurons' weights w_i = (α_i, d_i) after training, (a) direct, (b) indirect.

One training trial per method (the first seed in ``neurons.csv``), axes like the paper's
(α in [−4, 4] rad, d in [0, 0.17] m). The largest d_i sampled (paper: 0.11 m direct,
0.16 m indirect) is printed in each panel and written to fig6.json.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hybridnav.figures.common import figure, need, parser, read_csv, run_main, savefig

N = 6
METHODS = ("direct", "indirect")  # panel (a), panel (b)
ALPHA_LIM = (-4.0, 4.0)  # [rad]
D_LIM = (0.0, 0.17)  # [m]


def inputs(aggregate: str | Path | None, snapshots: Sequence[str | Path] = ()) -> list[Path]:
    """neurons.csv if it exists (or no snapshot is given), else the snapshots."""
    p = Path(aggregate) / "neurons.csv" if aggregate is not None else None
    if p is not None and (p.is_file() or not snapshots):
        return [p]
    return [Path(s) for s in snapshots]


def _from_snapshots(snapshots: Sequence[str | Path]) -> dict[str, dict]:
    from hybridnav.control.ekm import EKM

    out: dict[str, dict] = {}
    for s in snapshots:
        ekm, header = EKM.load(s)
        seed = header.get("meta", {}).get("seed")
        if ekm.method not in out:
            out[ekm.method] = {"seed": seed, "alpha_rad": ekm.w[:, 0], "d_m": ekm.w[:, 1], "source": str(s)}
    return out


def _from_table(path: Path) -> dict[str, dict]:
    df = read_csv(path, "neuron weight table", ["method", "seed", "neuron", "alpha_rad", "d_m"])
    out: dict[str, dict] = {}
    for m, g in df.groupby("method", sort=True):
        seed = int(g["seed"].min())
        g = g[g["seed"] == seed].sort_values("neuron")
        out[str(m)] = {"seed": seed, "alpha_rad": g["alpha_rad"].to_numpy(float),
                       "d_m": g["d_m"].to_numpy(float), "source": str(path)}
    return out


def make(aggregate: str | Path | None, out_dir: str | Path, snapshots: Sequence[str | Path] = ()) -> dict:
    """Draw Fig. 6 from ``aggregate``/neurons.csv, or (fallback) from trained snapshots."""
    paths = inputs(aggregate, snapshots)
    for p in paths:
        need(p, "neuron weights (neurons.csv or an EKM snapshot)")
    maps = _from_table(paths[0]) if paths[0].suffix == ".csv" else _from_snapshots(paths)
    fig, axes = figure(1, 2, figsize=(6.4, 2.4), sharey=True)
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.2, top=0.9, wspace=0.12)
    numbers: dict = {"alpha_lim_rad": ALPHA_LIM, "d_lim_m": D_LIM, "methods": {}}
    d_top = max([D_LIM[1]] + [float(np.max(v["d_m"])) * 1.03 for v in maps.values() if len(v["d_m"])])
    for ax, m, tag in zip(axes, METHODS, ("(a)", "(b)"), strict=True):
        ax.set_title(f"{tag} {m}", loc="left")
        ax.set_xlim(*ALPHA_LIM)
        ax.set_ylim(D_LIM[0], d_top)
        ax.set_xlabel("α (rad)")
        ax.set_xticks(np.arange(-4, 5))
        if m not in maps:
            ax.text(0, 0.5 * d_top, f"no {m} map", ha="center", va="center", color="0.4")
            continue
        v = maps[m]
        ax.plot(v["alpha_rad"], v["d_m"], linestyle="none", marker=".", markersize=3,
                color="black")
        d_max = float(np.max(v["d_m"]))
        ax.axhline(d_max, color="0.6", linewidth=0.5, linestyle=":")
        ax.text(ALPHA_LIM[1] - 0.1, d_max, f"max d = {d_max:.3f} m", ha="right", va="bottom", fontsize=6,
                color="0.3")
        numbers["methods"][m] = {"seed": v["seed"], "alpha_rad": v["alpha_rad"], "d_m": v["d_m"],
                                 "d_max_m": d_max, "n_neurons": len(v["d_m"])}
    axes[0].set_ylabel("d (m)")
    return savefig(fig, out_dir, N, numbers)


def main(argv=None) -> int:
    def body(argv):
        p = parser(N, __doc__.splitlines()[0])
        p.add_argument("--aggregate", default="results/aggregate")
        p.add_argument("--snapshot", action="append", default=[],
                       help="EKM snapshot(s) to use when neurons.csv is missing (one per method)")
        a = p.parse_args(argv)
        make(a.aggregate, a.out, a.snapshot)

    return run_main(body, argv)


if __name__ == "__main__":
    raise SystemExit(main())
