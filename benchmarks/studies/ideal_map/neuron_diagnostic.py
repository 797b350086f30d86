"""Where a trained indirect map falls short, neuron by neuron (issue 20, deliverable 3):
its learned M_i against (a) the exact fit at w_i and (b) the least-squares fit of the
samples the neuron actually won during training.

The training is re-run (same config and seed: it is deterministic) with a wrapper around
``EKM.train`` that records every update: (step, v_alpha, v_d, c_p, k), the displacement v
of the move, the command c_p that made it, and the winner k of Eq. 6's competition for v.
The re-run's snapshot must equal the given snapshot byte for byte, or the script stops.

Per neuron i, over the samples it won in the *late* part of training (step >= ``--late``
× the snapshot's step; default the second half, where eta and sigma are near their end
values and the updates reach little beyond the winner), with u_j = v_j scaled (Eq. 1):

- ``M_L`` the learned M_i (the snapshot), ``M_E`` the exact fit at the final w_i
  (:func:`hybridnav.control.ideal.fit_M`, ideal_map.py's map), ``M_W`` the least-squares fit of c_p = M u_j to the won samples (no offset; needs two independent
  samples), and ``M_X`` the same fit to the won inputs u_j with their exact commands
  (:func:`hybridnav.control.ideal.exact_command` of each v_j) in place of the recorded
  c_p: M_W and M_X see the same inputs, so they differ only by what the samples' c_p
  get wrong;
- d(A, B) = the RMS over the won u_j of |(A - B) u_j| [c_p units]: how differently two
  M command on the inputs the neuron handled (at u(w_i) when it won nothing late);
- the won samples' count, spread (standard deviation of alpha [rad] and d [mm]) and bias:
  the median distance [mm] between where the move ended and where its integer command
  (beta c_p, rounded as the motor does) takes the robot from rest without noise. A move
  that began at the previous command's speed, or was pushed by the noise, ends elsewhere;
- ``c_err``: the RMS over the won samples of |c_p - exact command for v| [c_p units],
  the samples' own error; ``c_rms``: the RMS of their |c_p|, the size the d's compare with,
  and ``rounding``: the RMS of |c_p - executed / beta|, how far the motor's rounding and
  clipping of beta c_p put the command carried out from the one recorded (a sample
  pairs v with c_p, not with what made v);
- pivot gain (``ideal.pivot_gain``): the turn per radian of bearing as d -> 0
  [c_p units / rad] of M_L and M_E (exact kinematics give 8.27 in front); for the won
  samples (``gain_W``) the least-squares slope of their turn command (c_right - c_left) / 2
  on their bearing v_alpha (through 0), which is what they teach about turning (M_W's own
  first column is ill-determined when the samples hardly spread in alpha).

Reading it: d(M_W, M_X) large means the samples themselves are biased (their own best fit
is far from the kinematics: moves that carry the previous speed, the motor's rounding);
d(M_L, M_W) large while d(M_W, M_X) is small means LMS has not converged to what it was
shown (learning rate, neighbourhood, too few or too little varied samples). Each neuron
is counted under the larger of the two; neurons with fewer than ``--few`` late samples
are counted apart. d(M_X, M_E) is what remains: the exact kinematics on the neuron's own
inputs against the ideal map's window at w_i (Eq. 1's linear misfit, w_i off its inputs).

Regions: small d (d_i < 4 mm), the first row (the ``cols`` neurons of smallest d_i, as
``--zero-row`` takes them), and the rest by bearing: front |alpha_i| < pi/4, side,
back |alpha_i| > 3 pi/4.

    hybridnav train --method indirect --seed 0 --out /tmp/t --no-mcap
    python benchmarks/studies/ideal_map/neuron_diagnostic.py --snapshot /tmp/t/snap_100000.npz

Chooses nothing: a diagnostic (results: ideal_map_results.md beside this script).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from hybridnav.control import ideal
from hybridnav.control.ekm import EKM
from hybridnav.core.kinematics import quantize_command

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # benchmarks/: studylib
sys.path.insert(0, str(Path(__file__).resolve().parent))  # ideal_map
from ideal_map import motion  # noqa: E402
from studylib import add_fit_options, check_fit_options, fmt, run_cli  # noqa: E402

SMALL_D_M = 0.004  # [m] "small-d" neurons


def record_training(cfg, seed: int, out_dir: Path) -> tuple[pd.DataFrame, list[Path]]:
    """Train as ``hybridnav train --method indirect`` does, recording every EKM update."""
    from hybridnav.experiments import protocols

    ekm = protocols.new_ekm(cfg, "indirect", seed)
    rows: list[tuple] = []
    train = ekm.train

    def recording_train(v_alpha, v_d, c_p):
        step = ekm.step
        k = train(v_alpha, v_d, c_p)  # Eqs. 6-8, unchanged
        rows.append((step, v_alpha, v_d, float(c_p[0]), float(c_p[1]), k))
        return k

    ekm.train = recording_train  # the Architecture calls self.ekm.train
    paths = protocols.train(cfg, "indirect", seed, out_dir, show_progress=False, initial=ekm)
    rec = pd.DataFrame(rows, columns=["step", "v_alpha", "v_d", "c_p0", "c_p1", "k"])
    return rec, paths


def from_rest_miss(rec: pd.DataFrame, cfg) -> tuple[np.ndarray, np.ndarray]:
    """Per record, the distance [m] between where the move ended (v) and where its integer
    command takes the robot from rest without noise, and that command over beta (the
    c_p the motor carried out) [c_p units]."""
    model, n, beta = motion(cfg)
    lim = model.limit_units
    cmd = np.array([[quantize_command(beta * a, lim), quantize_command(beta * b, lim)]
                    for a, b in zip(rec["c_p0"], rec["c_p1"], strict=True)], dtype=float)
    r = model.rollout(np.zeros(2), cmd * model.unit_m_s, n)
    a, d = rec["v_alpha"].to_numpy(), rec["v_d"].to_numpy()
    return np.hypot(r.x - d * np.cos(a), r.y - d * np.sin(a)), cmd / beta


def rms_diff(A: np.ndarray, B: np.ndarray, u: np.ndarray) -> float:
    """RMS over the rows of u of |(A - B) u| [c_p units]."""
    if np.isnan(A).any() or np.isnan(B).any():
        return math.nan
    return float(np.sqrt(np.mean(np.sum((u @ (A - B).T) ** 2, axis=1))))


def samples(ekm: EKM, rec: pd.DataFrame, late_from: int):
    """The recorded updates as arrays: the scaled inputs u (Eq. 1), the commands c_p, which
    are late (step >= ``late_from``) and the winner k of each."""
    u = rec[["v_alpha", "v_d"]].to_numpy() * ideal.input_scale(ekm)
    return u, rec[["c_p0", "c_p1"]].to_numpy(), rec["step"].to_numpy() >= late_from, rec["k"].to_numpy()


def per_neuron(ekm: EKM, exact: ideal.Fit, rec: pd.DataFrame, late_from: int, miss: np.ndarray,
               executed: np.ndarray, c_exact: np.ndarray) -> pd.DataFrame:
    u_all, c_all, late, k = samples(ekm, rec, late_from)
    gain_s = ekm.config.alpha_scale_rad
    rows = []
    for i in range(len(ekm.w)):
        sel = late & (k == i)
        u, c = u_all[sel], c_all[sel]
        M_L, M_E = ekm.M[i], exact.M[i]
        M_W = ideal.lstsq_M(u, c) if len(u) >= 2 else np.full((2, 2), np.nan)
        M_X = ideal.lstsq_M(u, c_exact[sel]) if len(u) >= 2 else np.full((2, 2), np.nan)
        at = u if len(u) else (ekm.w[i] * ideal.input_scale(ekm))[None, :]
        v = rec.loc[sel, ["v_alpha", "v_d"]].to_numpy()
        turn = 0.5 * (c[:, 1] - c[:, 0])  # [c_p units]
        rows.append({
            "i": i, "alpha_i": ekm.w[i, 0], "d_i_mm": ekm.w[i, 1] * 1e3,
            "won_all": int((k == i).sum()), "won_late": int(sel.sum()),
            "spread_alpha": float(v[:, 0].std()) if len(v) > 1 else math.nan,
            "spread_d_mm": float(v[:, 1].std() * 1e3) if len(v) > 1 else math.nan,
            "bias_mm": float(np.median(miss[sel]) * 1e3) if sel.any() else math.nan,
            "d_LE": rms_diff(M_L, M_E, at), "d_LW": rms_diff(M_L, M_W, at), "d_WX": rms_diff(M_W, M_X, at),
            "d_XE": rms_diff(M_X, M_E, at),
            "c_err": float(np.sqrt(np.mean(np.sum((c - c_exact[sel]) ** 2, axis=1)))) if len(c) else math.nan,
            "c_rms": float(np.sqrt(np.mean(np.sum(c * c, axis=1)))) if len(c) else math.nan,
            "rounding": float(np.sqrt(np.mean(np.sum((c - executed[sel]) ** 2, axis=1)))) if len(c) else math.nan,
            "gain_L": float(ideal.pivot_gain(M_L, gain_s)),
            "gain_W": float(np.dot(v[:, 0], turn) / np.dot(v[:, 0], v[:, 0])) if len(v) > 1 else math.nan,
            "gain_E": float(ideal.pivot_gain(M_E, gain_s)),
        })
    return pd.DataFrame(rows)


def write_own_fit(ekm: EKM, header: dict, rec: pd.DataFrame, late_from: int, few: int, out: Path) -> None:
    """The map with each M_i replaced by M_W, the least-squares fit c_p = M u of the late
    samples neuron i won (M_L kept where it won fewer than ``few`` or the fit is
    singular); the w_i unchanged. Chooses nothing: the ceiling of a learning rule that
    converges to each neuron's own samples (a per-neuron rate, a normalised Eq. 8)."""
    u_all, c_all, sel_late, k = samples(ekm, rec, late_from)
    M_L = ekm.M.copy()  # the learned map is given back unchanged
    replaced = 0
    for i in range(len(ekm.w)):
        sel = sel_late & (k == i)
        if sel.sum() < max(few, 2):
            continue
        M_W = ideal.lstsq_M(u_all[sel], c_all[sel])
        if np.all(np.isfinite(M_W)):
            ekm.M[i] = M_W
            replaced += 1
    ekm.save(out, meta={**header.get("meta", {}), "own_fit_of": header.get("step"), "replaced": replaced})
    ekm.M = M_L
    print(f"{out}: M_i replaced by the fit of their own late samples in {replaced} of {len(ekm.w)} neurons")


def regions(ekm: EKM, df: pd.DataFrame) -> dict[str, np.ndarray]:
    a = np.abs(df["alpha_i"].to_numpy())
    small = df["d_i_mm"].to_numpy() < SMALL_D_M * 1e3
    first = np.zeros(len(df), dtype=bool)
    first[np.argsort(ekm.w[:, 1], kind="stable")[: ekm.config.cols]] = True
    return {
        "small d (<4 mm)": small,
        "small d, front": small & (a < math.pi / 2),
        "small d, back": small & (a >= math.pi / 2),
        "first row": first,
        "front (d>=4mm)": ~small & (a < math.pi / 4),
        "side (d>=4mm)": ~small & (a >= math.pi / 4) & (a <= 3 * math.pi / 4),
        "back (d>=4mm)": ~small & (a > 3 * math.pi / 4),
        "all": np.ones(len(df), dtype=bool),
    }


def summarise(ekm: EKM, df: pd.DataFrame, few: int) -> list[dict]:
    out = []
    for name, m in regions(ekm, df).items():
        r = df[m]
        enough = r["won_late"] >= few
        biased = enough & (r["d_WX"] >= r["d_LW"])
        out.append({
            "region": name, "neurons": int(m.sum()),
            "won_all": int(r["won_all"].sum()), "won_late": int(r["won_late"].sum()),
            "won_late_med": float(r["won_late"].median()) if len(r) else math.nan,
            **{f"{c}_med": float(r.loc[enough, c].median()) if enough.any() else math.nan
               for c in ("spread_alpha", "spread_d_mm", "bias_mm", "c_err", "rounding", "c_rms", "d_LE", "d_LW",
                         "d_WX", "d_XE")},
            "d_LE_med_all": float(r["d_LE"].median()) if len(r) else math.nan,
            "gain_L": float(r["gain_L"].mean()) if len(r) else math.nan,
            "gain_W": float(r.loc[enough, "gain_W"].mean()) if enough.any() else math.nan,
            "gain_E": float(r["gain_E"].mean()) if len(r) else math.nan,
            "biased": int(biased.sum()), "unconverged": int((enough & ~biased).sum()),
            "few": int((~enough).sum()),
        })
    return out


def show(rows: list[dict]) -> None:
    print(f"{'region':<17} {'n':>3} {'won':>6} {'late':>6} {'med':>5} {'sd_a':>5} {'sd_d':>5} {'bias':>5} "
          f"{'c_err':>5} {'rnd':>5} {'c_rms':>5} {'L-E':>5} {'L-W':>5} {'W-X':>5} {'X-E':>5}  {'biased':>6} "
          f"{'unconv':>6} {'few':>4}  {'gain L':>6} {'W':>6} {'E':>6}")
    for r in rows:
        print(f"{r['region']:<17} {r['neurons']:>3} {r['won_all']:>6} {r['won_late']:>6} "
              f"{fmt(r['won_late_med'], '5.0f')} {fmt(r['spread_alpha_med'], '5.2f')} "
              f"{fmt(r['spread_d_mm_med'], '5.1f')} {fmt(r['bias_mm_med'], '5.1f')} {fmt(r['c_err_med'], '5.2f')} "
              f"{fmt(r['rounding_med'], '5.2f')} {fmt(r['c_rms_med'], '5.2f')} {fmt(r['d_LE_med'], '5.2f')} "
              f"{fmt(r['d_LW_med'], '5.2f')} {fmt(r['d_WX_med'], '5.2f')} {fmt(r['d_XE_med'], '5.2f')}  "
              f"{r['biased']:>6} {r['unconverged']:>6} {r['few']:>4}  {fmt(r['gain_L'], '6.2f')} "
              f"{fmt(r['gain_W'], '6.2f')} {fmt(r['gain_E'], '6.2f')}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--snapshot", required=True, help="snap_<step>.npz of hybridnav train --method indirect")
    ap.add_argument("--config", default=str(Path(__file__).resolve().parents[3] / "configs" / "paper.yaml"),
                    help="the config it was trained with (checked against the snapshot's header)")
    ap.add_argument("--late", type=float, default=0.5, help="late samples: step >= this x the snapshot's step")
    ap.add_argument("--few", type=int, default=10, help="neurons with fewer late samples are counted apart")
    add_fit_options(ap)
    ap.add_argument("--neurons", default=None, help="write the per-neuron table to this .csv")
    ap.add_argument("--json", default=None, help="write the region table to this file")
    ap.add_argument("--own-fit-out", default=None, metavar="FILE.npz",
                    help="write a snapshot whose M_i are M_W (the least-squares fit of each neuron's "
                         "own late samples; M_L kept where it won fewer than --few): what a rule that "
                         "converges to its samples could do. Evaluate it with hybridnav evaluate")
    a = ap.parse_args(argv)
    check_fit_options(ap, a)
    from hybridnav.experiments.config import load_experiment

    snap = Path(a.snapshot)
    ekm, header = EKM.load(snap)
    if ekm.method != "indirect":
        raise SystemExit(f"neuron_diagnostic: {snap} is a {ekm.method} map (needs indirect)")
    meta = header.get("meta", {})
    cfg = load_experiment(a.config)
    if meta.get("config") is not None and meta["config"] != cfg.as_dict():
        raise SystemExit(f"neuron_diagnostic: {snap} was trained with another config than {a.config}")
    seed = int(meta["seed"])
    with tempfile.TemporaryDirectory() as tmp:
        rec, paths = record_training(cfg, seed, Path(tmp))
        again = Path(tmp) / snap.name
        if not again.is_file() or again.read_bytes() != snap.read_bytes():
            raise SystemExit(f"neuron_diagnostic: re-running seed {seed} did not give {snap}'s bytes")
    print(f"{snap}: re-ran the training (seed {seed}, {len(rec)} updates recorded); its {snap.name} "
          "is the snapshot's bytes")
    rec = rec[rec["step"] < ekm.step]
    late_from = int(a.late * ekm.step)
    model, n, beta = motion(cfg)
    exact = ideal.fit_M(ekm.w, ideal.input_scale(ekm), ideal.exact_samples(model, n, beta, a.command_step),
                        a.bandwidth)
    miss, executed = from_rest_miss(rec, cfg)
    c_exact = ideal.exact_command(model, n, beta, rec[["v_alpha", "v_d"]].to_numpy())
    df = per_neuron(ekm, exact, rec, late_from, miss, executed, c_exact)
    last = rec["step"] >= int(0.9 * ekm.step)
    full = (np.maximum(np.abs(rec["c_p0"]), np.abs(rec["c_p1"])) * beta >= model.limit_units - 0.5)
    late = rec["step"] >= late_from
    print(f"late samples: steps {late_from}-{ekm.step - 1}; from-rest miss of every late move: median "
          f"{np.median(miss[late]) * 1e3:.2f} mm, 90 % {np.quantile(miss[late], 0.9) * 1e3:.2f} mm; commands "
          f"at full speed in the last 10 % of training: {full[last].mean() * 100:.2f} %; "
          f"{int((df['won_all'] == 0).sum())} neurons never won")
    rows = summarise(ekm, df, a.few)
    print("(n: neurons; won, late: samples won, all and late; med: late samples per neuron (median); "
          "sd_a [rad], sd_d [mm]: their spread; bias [mm]: from-rest miss; c_err: RMS |c_p - exact|; "
          "rnd: RMS |c_p - executed / beta|; c_rms: RMS |c_p|; L-E, L-W, W-X, X-E: d(M_L, M_E), "
          "d(M_L, M_W), d(M_W, M_X), d(M_X, M_E); all in c_p units, medians over the neurons with >= "
          f"{a.few} late samples; biased / unconv: neurons where W-X / L-W is the larger; gain: mean "
          "pivot gain [c_p units/rad] of M_L, of the won samples, of M_E)")
    show(rows)
    if a.neurons:
        df.to_csv(a.neurons, index=False)
    if a.own_fit_out:
        write_own_fit(ekm, header, rec, late_from, a.few, Path(a.own_fit_out))
    if a.json:
        Path(a.json).write_text(json.dumps({"snapshot": str(snap), "config": a.config, "seed": seed,
                                            "late_from": late_from, "rows": rows}, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main, "neuron_diagnostic"))
