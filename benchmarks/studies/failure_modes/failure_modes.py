"""Why targets fail: sort an evaluation's targets into the failure modes of issue 12 and
show, from its MCAP log, which neuron won and what it commanded at the end of each.

Modes (per target of the 50-target test or the validation set):

- ``stopped``: the command rounded to zero within 10 mm (the paper's case);
- ``stopped_10_25mm``: stopped 10-25 mm from the target;
- ``false_stop``: stopped more than 25 mm away (e.g. the Eq. 5 fallback M_k w_k rounding to
  zero far from the target);
- ``circling``: never stopped (the step cap ended it) although it came within 10 mm: the
  robot circles or dithers near the target;
- ``far_cap``: never stopped and never came within 10 mm (spinning or orbiting far away).

For each mode it prints the count and the last steps of its first example: bearing and
distance (u_p), the winner k and its w_k, c_p, whether Eq. 5 fell back to M_k w_k
(indirect), and the command applied.

    hybridnav evaluate --snapshot DIR/snap_100000.npz --out /tmp/val.parquet --set validation
    python benchmarks/studies/failure_modes/failure_modes.py /tmp/val.parquet \
        --snapshot DIR/snap_100000.npz

Chooses nothing; a tool for reading logs (docs/findings.md, failure modes).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from hybridnav.analysis.metrics import FAILURE_MODES as MODES
from hybridnav.analysis.metrics import failure_mode as classify  # the mode of every target

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # benchmarks/: studylib
from studylib import segments  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("parquet", help="evaluation table (hybridnav evaluate --out)")
    ap.add_argument("--mcap", default=None, help="its log (default: beside, .mcap)")
    ap.add_argument("--snapshot", default=None, help="the map (for the Eq. 5 fallback test)")
    ap.add_argument("--last", type=int, default=8, help="steps shown per example")
    a = ap.parse_args(argv)
    from hybridnav.control.ekm import EKM
    from hybridnav.recording import read_topic

    df = pd.read_parquet(a.parquet)
    df["mode"] = classify(df)
    counts = df["mode"].value_counts()
    print(f"{a.parquet}: {len(df)} targets, E = {df['final_error_m'].mean() * 1e3:.2f} mm")
    print("  " + ", ".join(f"{m} {int(counts.get(m, 0))}" for m in MODES))
    mcap = Path(a.mcap) if a.mcap else Path(a.parquet).with_suffix(".mcap")
    if not mcap.is_file():
        print(f"(no log at {mcap}: counts only)")
        return 0
    log = read_topic(mcap, "/controller")
    ekm = EKM.load(a.snapshot)[0] if a.snapshot else None
    segs = segments(df)
    pd.set_option("display.width", 200)
    for mode in MODES[1:]:
        idx = df.index[df["mode"] == mode]
        if not len(idx):
            continue
        i = int(idx[0])
        s, e = segs[i]
        rows = log.iloc[max(s, e - a.last):e].copy()
        r = df.loc[i]
        print(f"\n{mode}: target {i} at ({r.x:.3f}, {r.y:.3f}), final error "
              f"{r.final_error_m * 1e3:.1f} mm, closest {min(r.dist_min_m) * 1e3:.1f} mm")
        show = pd.DataFrame({
            "alpha": rows["u_p.0"], "d_mm": rows["u_p.1"] * 1e3, "k": rows["winner"].astype(int),
            "w_alpha": rows["winner_w.0"], "w_d_mm": rows["winner_w.1"] * 1e3,
            "c_p_l": rows["c_p.0"], "c_p_r": rows["c_p.1"], "c_l": rows["c.0"], "c_r": rows["c.1"],
        })
        if ekm is not None and ekm.method == "indirect":
            fb = []
            for al, d, k in zip(rows["u_p.0"], rows["u_p.1"], rows["winner"], strict=True):
                k = int(k)
                if k < 0:
                    fb.append(False)
                    continue
                u = np.array([al / ekm.config.alpha_scale_rad, d / ekm.config.d_scale_m])
                fb.append(bool(np.any(np.abs(ekm.M[k] @ u) > ekm.c_star)))
            show["fallback"] = fb
        print(show.round(3).to_string(index=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
