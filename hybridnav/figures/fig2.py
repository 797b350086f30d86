"""Fig. 2: the indirect mapping U → M → C of a trained EKM.

(a) U: each neuron's sensory weights w_i = (α_i, d_i), joined along the lattice;
(b) M: each neuron's control parameters M_i (Eq. 1), embedded in 2-D as its turning gain
    (M_i[r, α] − M_i[l, α]) / 2 and its forward gain (M_i[l, d] + M_i[r, d]) / 2, in speed
    units per unit of the scaled input u = (α / alpha_scale, d / d_scale);
(c) C: each neuron's motor command M_i w_i = (v_l, v_r) [speed units].
Two highlighted neurons are linked across the panels; for each, the inputs u_p it wins
(Eqs. 2-4) are shaded in U and their commands c_p (Eq. 5) in C: a region maps to a region.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.patches import ConnectionPatch, Rectangle

from hybridnav.core.errors import DataError
from hybridnav.figures.common import figure, need, parser, run_main, savefig

N = 2
HIGHLIGHT_COLORS = ("#d62728", "#2ca02c")
GRID_ALPHA = 121  # input samples over alpha in [-pi, pi]
GRID_D = 41  # input samples over d in [0, d_max of the map]


def inputs(snapshot: str | Path | None) -> list[Path]:
    return [Path(snapshot) if snapshot is not None else Path("<--snapshot not given>")]


def _embed(M: np.ndarray) -> np.ndarray:
    """(n, 2, 2) M_i -> (n, 2): (turning gain, forward gain)."""
    turn = 0.5 * (M[:, 1, 0] - M[:, 0, 0])  # right minus left response to alpha
    fwd = 0.5 * (M[:, 0, 1] + M[:, 1, 1])  # common response to d
    return np.stack([turn, fwd], axis=1)


def _highlight(w: np.ndarray) -> list[int]:
    """Two neurons to link: the farthest-reaching forward one (|α| ≤ 1 rad) and the
    farthest-reaching left-turning one (α ≥ 1 rad); any farthest one if a set is empty."""
    picks: list[int] = []
    for mask in (np.abs(w[:, 0]) <= 1.0, w[:, 0] >= 1.0):
        idx = np.nonzero(mask)[0]
        if idx.size == 0:
            idx = np.arange(len(w))
        idx = idx[~np.isin(idx, picks)] if len(idx) > 1 else idx
        picks.append(int(idx[np.argmax(w[idx, 1])]))
    return picks


def _lattice_lines(ax, pts: np.ndarray, rows: int, cols: int, **kw) -> None:
    g = pts.reshape(rows, cols, 2)
    for r in range(rows):
        ax.plot(g[r, :, 0], g[r, :, 1], **kw)
    for c in range(cols):
        ax.plot(g[:, c, 0], g[:, c, 1], **kw)


def make(snapshot: str | Path, out_dir: str | Path) -> dict:
    """Draw Fig. 2 from an indirect EKM snapshot; returns fig2.json's numbers."""
    from hybridnav.control.ekm import EKM

    path = need(inputs(snapshot)[0], "EKM snapshot (an indirect map)")
    ekm, header = EKM.load(path)
    if ekm.method != "indirect":
        raise DataError(f"{path}: a {ekm.method} map; Fig. 2 needs an indirect map (output weights M_i)")
    cfg = ekm.config
    scale = np.array([1.0 / cfg.alpha_scale_rad, 1.0 / cfg.d_scale_m])
    w, M = ekm.w, ekm.M
    emb = _embed(M)
    c = np.einsum("nij,nj->ni", M, w * scale)  # C: M_i w_i [speed units]
    picks = _highlight(w)
    d_hi = max(float(w[:, 1].max()), 0.01)
    grid = [(a, d) for d in np.linspace(0.0, d_hi, GRID_D) for a in np.linspace(-np.pi, np.pi, GRID_ALPHA)]
    regions: dict[int, dict] = {k: {"u": [], "c": []} for k in picks}
    for a, d in grid:
        cp, k = ekm.control(float(a), float(d))
        if k in regions:
            regions[k]["u"].append((a, d))
            regions[k]["c"].append(cp)

    fig, (ax_u, ax_m, ax_c) = figure(1, 3, figsize=(7.2, 2.6))
    fig.subplots_adjust(left=0.08, right=0.99, bottom=0.18, top=0.9, wspace=0.48)
    line = {"color": "0.8", "linewidth": 0.4, "zorder": 1}
    dot = {"linestyle": "none", "marker": ".", "markersize": 2.5, "color": "black", "zorder": 2}
    _lattice_lines(ax_u, w, cfg.rows, cfg.cols, **line)
    _lattice_lines(ax_m, emb, cfg.rows, cfg.cols, **line)
    ax_u.plot(w[:, 0], w[:, 1], **dot)
    ax_m.plot(emb[:, 0], emb[:, 1], **dot)
    ax_c.plot(c[:, 0], c[:, 1], **dot)
    numbers_hi = []
    for k, col in zip(picks, HIGHLIGHT_COLORS, strict=True):
        reg_u = np.array(regions[k]["u"]).reshape(-1, 2)
        reg_c = np.array(regions[k]["c"]).reshape(-1, 2)
        ax_u.plot(reg_u[:, 0], reg_u[:, 1], linestyle="none", marker="s", markersize=1.2, color=col, alpha=0.35,
                  zorder=1.5)
        ax_c.plot(reg_c[:, 0], reg_c[:, 1], linestyle="none", marker="s", markersize=1.2, color=col, alpha=0.35,
                  zorder=1.5)
        for ax, p in ((ax_u, w[k]), (ax_m, emb[k]), (ax_c, c[k])):
            ax.plot([p[0]], [p[1]], marker="o", markersize=5, markerfacecolor="none", markeredgecolor=col,
                    markeredgewidth=1.2, zorder=4)
        for (a0, p0), (a1, p1) in (((ax_u, w[k]), (ax_m, emb[k])), ((ax_m, emb[k]), (ax_c, c[k]))):
            fig.add_artist(ConnectionPatch(xyA=tuple(p0), coordsA=a0.transData, xyB=tuple(p1),
                                           coordsB=a1.transData, color=col, linewidth=0.7,
                                           linestyle=(0, (4, 2)), arrowstyle="->", zorder=5))
        numbers_hi.append({"neuron": k, "row": int(ekm.lattice[k, 0]), "col": int(ekm.lattice[k, 1]),
                           "w": w[k], "M": M[k], "M_embedding": emb[k], "c": c[k],
                           "region_n_inputs": len(reg_u),
                           "region_c_min": reg_c.min(axis=0) if len(reg_c) else None,
                           "region_c_max": reg_c.max(axis=0) if len(reg_c) else None})
    ax_u.set_title("(a) U: sensory input space", loc="left")
    ax_u.set_xlabel("α (rad)")
    ax_u.set_ylabel("d (m)")
    ax_u.set_xlim(-4, 4)
    ax_m.set_title("(b) M: control parameters", loc="left")
    ax_m.set_xlabel("turning gain $(M_{r\\alpha} - M_{l\\alpha})/2$")
    ax_m.set_ylabel("forward gain $(M_{ld} + M_{rd})/2$")
    ax_c.set_title("(c) C: motor control space", loc="left")
    ax_c.set_xlabel("$v_l$ (speed units)")
    ax_c.set_ylabel("$v_r$ (speed units)")
    lim = ekm.c_star
    ax_c.add_patch(Rectangle((-lim, -lim), 2 * lim, 2 * lim, fill=False, edgecolor="0.5", linestyle=":",
                             linewidth=0.6))  # c* of Eq. 5
    numbers = {
        "snapshot": path.name, "method": ekm.method, "step": ekm.step, "seed": header.get("meta", {}).get("seed"),
        "rows": cfg.rows, "cols": cfg.cols, "alpha_scale_rad": cfg.alpha_scale_rad, "d_scale_m": cfg.d_scale_m,
        "c_star_units": ekm.c_star,
        "w": w, "M": M, "M_embedding": emb, "c": c, "highlighted": numbers_hi,
    }
    return savefig(fig, out_dir, N, numbers)


def main(argv=None) -> int:
    def body(argv):
        p = parser(N, __doc__.splitlines()[0])
        p.add_argument("--snapshot", required=True, help="a trained indirect EKM snapshot (.npz)")
        a = p.parse_args(argv)
        make(a.snapshot, a.out)

    return run_main(body, argv)


if __name__ == "__main__":
    raise SystemExit(main())
