"""The control law's ceiling: an indirect map whose M_i are the exact fit to the robot's
kinematics (issue 20, section 2), tested through the unchanged ``hybridnav evaluate``.

The map keeps the w_i of the config's initial grid (``ekm``), or of a snapshot
(``--snapshot``), and replaces every M_i with the least-squares fit of Eq. 1 to the exact
one-period inverse kinematics around w_i (:mod:`hybridnav.control.ideal`: the samples, the
window, what a neuron no move reaches gets). It is not trained. It is saved as an ordinary
EKM snapshot (``ideal.npz``, its header's ``meta.ideal_map`` says what it is) and
evaluated with ``hybridnav evaluate`` on the test and the validation targets.

``--zero-row`` adds, beside every map evaluated, its twin with the outputs of the d_i = 0
row set to zero and nothing else (``ideal.zero_row``: the ``cols`` neurons with the
smallest d_i, which on the grid is its d_i = 0 row; with ``--zero-below-m X`` every neuron
with d_i < X m). ``--compare-learned`` also evaluates the snapshot itself
(the learned M_i on the same w_i), ``--oracle`` the kinematic oracle (the physical limit).
Every row uses the same noise seed (the snapshot's training seed, else 0; ``--seed``).

Printed per map and target set:

- E, E over stopped targets [mm], the stopped fraction, P(5/10/25 mm), T(10/25 mm)
  [steps/m] (hybridnav.analysis.metrics);
- the failure classes (``metrics.failure_mode``, as
  benchmarks/studies/failure_modes/failure_modes.py sorts them): stopped <= 10 mm,
  stopped 10-25 mm, false stop, circling, far at the cap;
- from the evaluation's MCAP log (/controller: u_p, the winner's M_k, c_p; /robot/pose):
  the share of target-reaching ticks whose command is Eq. 5's fallback M_k w_k (|M_k u_p|
  beyond c* in either wheel), over all ticks ("fb all", which circling near a target
  dilutes), over the approach ticks (until the target is first within 10 mm, "fb appr")
  and over the ticks with d > 0.16 m ("fb far"), and, while
  d > 0.16 m, the mean step length (the robot's displacement over the tick's period) and
  the mean progress (the drop of the distance to the target) [mm];
- steps per metre by distance band, from the evaluation table: the steps a target took
  until it first came within 10 mm, each counted in the band of its distance at the
  step's start (d > 0.16 m, 25 mm-0.16 m, 10-25 mm), over the metres of that band between
  the start and the target (targets never within 10 mm are left out, as in T).

Besides, the fit: how many neurons lie farther than the window from every one-period move,
how far the map's own command at w_i lands from w_i (from rest, no noise), and the pivot
gain of the d_i = 0 row's front neurons.

    python benchmarks/studies/ideal_map/ideal_map.py --sets test validation --oracle
    python benchmarks/studies/ideal_map/ideal_map.py --snapshot DIR/snap_100000.npz \
        --compare-learned --zero-row
    python benchmarks/studies/ideal_map/ideal_map.py --config configs/study_uniform_init.yaml \
        --snapshot ...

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

from hybridnav.analysis import metrics
from hybridnav.control import ideal
from hybridnav.control.ekm import EKM
from hybridnav.control.motion_model import MotionModel

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # benchmarks/: studylib
from studylib import add_fit_options, check_fit_options, fmt, run_cli, segments  # noqa: E402

FAR_M = 0.16  # [m] "far": beyond one step's reach straight ahead (c* for 1.024 s)
BANDS = (("far", FAR_M, math.inf), ("mid", 0.025, FAR_M), ("near", 0.010, 0.025))  # [m]


# ---------------------------------------------------------------------- the map
def motion(cfg) -> tuple[MotionModel, int, float]:
    """(the robot's motion model, physics steps per target-reaching period, beta)."""
    from hybridnav.architecture import period_steps

    robot = cfg.load_robot()
    return (MotionModel.from_robot(robot),
            period_steps(cfg.architecture.target_reaching_period_s, robot.physics_dt_s),
            cfg.architecture.beta)


def template(cfg, snapshot: str | None) -> tuple[EKM, dict]:
    """The map whose w_i are kept: the snapshot's, or a fresh map on the config's grid."""
    if snapshot is not None:
        return EKM.load(snapshot)
    from hybridnav.experiments.protocols import new_ekm

    ekm = new_ekm(cfg, "indirect", 0)  # the grid w_i do not depend on the seed
    return ekm, {"method": "indirect", "step": 0, "meta": {"seed": 0}}


def build(cfg, snapshot: str | None, *, bandwidth: float, command_step: float):
    """(the ideal map, its Fit, the template map, the template's header)."""
    tmpl, header = template(cfg, snapshot)
    model, n, beta = motion(cfg)
    ekm, fit = ideal.ideal_map(tmpl, model, n, beta, bandwidth=bandwidth, command_step=command_step)
    return ekm, fit, tmpl, header


def forward_error(ekm: EKM, cfg) -> np.ndarray:
    """Per neuron, how far [m] the command the map gives at its own w_i (beta M_i u(w_i),
    clipped to the motor's limit) takes the robot from w_i's position, from rest, without
    noise: 0 for an M_i that reproduces the exact kinematics at w_i."""
    model, n, beta = motion(cfg)
    u = ekm.w * ideal.input_scale(ekm)
    c = np.einsum("nab,nb->na", ekm.M, u)
    lim = model.limit_units
    r = model.rollout(np.zeros(2), np.clip(beta * c, -lim, lim) * model.unit_m_s, n)
    a, d = ekm.w[:, 0], ekm.w[:, 1]
    return np.hypot(r.x - d * np.cos(a), r.y - d * np.sin(a))


# ---------------------------------------------------------------------- evaluation
def evaluate(config: str, out: Path, set_name: str, seed: int, snapshot: Path | None = None,
             baseline: str | None = None) -> Path:
    """``hybridnav evaluate`` (the CLI's main, unchanged) on a snapshot or a baseline;
    returns the parquet (its MCAP log beside it)."""
    from hybridnav.cli import main as cli

    argv = ["evaluate", "--config", config, "--out", str(out), "--set", set_name, "--seed", str(seed)]
    argv += ["--snapshot", str(snapshot)] if snapshot is not None else ["--baseline", baseline]
    if cli(argv) != 0:
        raise SystemExit(f"ideal_map: hybridnav {' '.join(argv)} failed")
    return out


def tick_table(df: pd.DataFrame, mcap: Path, c_star: float | None, scale: np.ndarray | None) -> pd.DataFrame:
    """One row per target-reaching tick of an evaluation: its target, d at the tick [m],
    whether c_p was Eq. 5's fallback, the step length and progress over its period [m]."""
    from hybridnav.experiments.logging import read_poses
    from hybridnav.recording import read_topic

    ctrl = read_topic(mcap, "/controller")
    pose = read_poses(mcap)
    key = ["timestamp.sec", "timestamp.nsec"]
    pose = pose.drop_duplicates(key, keep="last").set_index(key)
    xy = pose.loc[list(zip(ctrl["timestamp.sec"], ctrl["timestamp.nsec"], strict=True)),
                  ["x", "y"]].to_numpy()
    target = np.full(len(ctrl), -1)
    approach = np.zeros(len(ctrl), dtype=bool)  # before the target is first within 10 mm
    for i, ((s, e), dmin) in enumerate(zip(segments(df), df["dist_min_m"], strict=True)):
        target[s:e] = i
        t10 = metrics.first_within(dmin, 0.01)
        approach[s:e] = np.arange(e - s) < (t10 if t10 is not None else e - s)
    fallback = np.full(len(ctrl), np.nan)  # unknown: a controller without M_k (a baseline)
    if c_star is not None and "winner_M.0.0" in ctrl:
        M = ctrl[["winner_M.0.0", "winner_M.0.1", "winner_M.1.0", "winner_M.1.1"]].to_numpy().reshape(-1, 2, 2)
        u = ctrl[["u_p.0", "u_p.1"]].to_numpy() * scale
        c = np.einsum("nab,nb->na", M, u)
        fallback = ((ctrl["winner"].to_numpy() >= 0) & (np.abs(c) > c_star).any(axis=1)).astype(float)  # Eq. 5
    tx = np.where(target >= 0, df["x"].to_numpy()[target], np.nan)
    ty = np.where(target >= 0, df["y"].to_numpy()[target], np.nan)
    nxt = np.vstack([xy[1:], [[np.nan, np.nan]]])
    step = np.hypot(*(nxt - xy).T)
    progress = np.hypot(xy[:, 0] - tx, xy[:, 1] - ty) - np.hypot(nxt[:, 0] - tx, nxt[:, 1] - ty)
    out = pd.DataFrame({"target": target, "d_m": ctrl["u_p.1"].to_numpy(), "fallback": fallback,
                        "approach": approach,
                        "step_m": step, "progress_m": progress})
    return out[(out["target"] >= 0) & np.isfinite(out["step_m"])]


def band_steps_per_metre(df: pd.DataFrame, start_xy) -> dict[str, float]:
    """Steps per metre in each band of ``BANDS`` (module docstring) [steps/m]."""
    steps = dict.fromkeys((b[0] for b in BANDS), 0)
    metres = dict.fromkeys((b[0] for b in BANDS), 0.0)
    prev = tuple(start_xy)
    for r in df.itertuples():
        d0 = math.hypot(r.x - prev[0], r.y - prev[1])
        prev = (r.final_x_m, r.final_y_m)
        t10 = metrics.first_within(r.dist_min_m, 0.01)
        if t10 is None:
            continue
        starts = [d0, *list(r.dist_end_m)[: t10 - 1]]  # d at the start of steps 1..t10
        for name, lo, hi in BANDS:
            steps[name] += sum(lo < d <= hi for d in starts)
            metres[name] += max(0.0, min(d0, hi) - lo)
    return {name: steps[name] / metres[name] if metres[name] > 0 else math.nan for name in steps}


def measure(df: pd.DataFrame, ticks: pd.DataFrame | None, start_xy) -> dict[str, float]:
    s = metrics.summary(df, [0.005, 0.01, 0.025])
    modes = metrics.failure_mode(df).value_counts()
    out = {"n": len(df), "E_mm": s["E_m"] * 1e3, "E_stopped_mm": s["E_stopped_m"] * 1e3,
           "stopped": s["stopped_frac"], "P5": s["P_5mm"], "P10": s["P_10mm"], "P25": s["P_25mm"],
           "T10": s["T_10mm"], "T25": s["T_25mm"],
           **{f"n_{m}": int(modes.get(m, 0)) for m in metrics.FAILURE_MODES}}
    if ticks is not None and len(ticks):
        far = ticks[ticks["d_m"] > FAR_M]
        out.update({"fallback_all": float(ticks["fallback"].mean()),
                    "fallback_approach": float(ticks.loc[ticks["approach"], "fallback"].mean()),
                    "fallback_far": float(far["fallback"].mean()) if len(far) else math.nan,
                    "step_far_mm": float(far["step_m"].mean() * 1e3) if len(far) else math.nan,
                    "progress_far_mm": float(far["progress_m"].mean() * 1e3) if len(far) else math.nan})
    out.update({f"spm_{k}": v for k, v in band_steps_per_metre(df, start_xy).items()})
    return out


# ---------------------------------------------------------------------- printing

def show(rows: list[dict]) -> None:
    head = (f"{'set':<10} {'map':<24} {'E':>6} {'E_stop':>6} {'stop':>5} {'P5':>5} {'P10':>5} {'P25':>5} "
            f"{'T10':>5} {'T25':>5}  {'<=10':>4} {'10-25':>5} {'false':>5} {'circ':>4} {'far':>4}")
    print(head)
    for r in rows:
        print(f"{r['set']:<10} {r['map']:<24} {fmt(r['E_mm'], '6.2f')} {fmt(r['E_stopped_mm'], '6.2f')} "
              f"{fmt(r['stopped'], '5.2f')} {fmt(r['P5'], '5.2f')} {fmt(r['P10'], '5.2f')} {fmt(r['P25'], '5.2f')} "
              f"{fmt(r['T10'], '5.1f')} {fmt(r['T25'], '5.1f')}  {r['n_stopped']:>4} "
              f"{r['n_stopped_10_25mm']:>5} {r['n_false_stop']:>5} {r['n_circling']:>4} {r['n_far_cap']:>4}")
    print(f"\n{'set':<10} {'map':<24} {'fb all':>6} {'fb appr':>7} {'fb far':>6} {'step far':>8} {'prog far':>8}   "
          f"steps/m: {'d>0.16':>6} {'25mm-.16':>8} {'10-25mm':>7}")
    for r in rows:
        print(f"{r['set']:<10} {r['map']:<24} {fmt(r.get('fallback_all'), '6.2f')} "
              f"{fmt(r.get('fallback_approach'), '7.2f')} "
              f"{fmt(r.get('fallback_far'), '6.2f')} {fmt(r.get('step_far_mm'), '8.1f')} "
              f"{fmt(r.get('progress_far_mm'), '8.1f')}            {fmt(r['spm_far'], '6.2f')} "
              f"{fmt(r['spm_mid'], '8.2f')} {fmt(r['spm_near'], '7.2f')}")


def describe_fit(name: str, ekm: EKM, fit: ideal.Fit, cfg, bandwidth: float) -> dict:
    """Print and return how well the fit describes the kinematics at the w_i."""
    err = forward_error(ekm, cfg)
    reach = fit.nearest <= bandwidth
    row0 = ekm.lattice[:, 0] == 0
    front = np.abs(ekm.w[:, 0]) < math.pi / 2
    gain = ideal.pivot_gain(ekm.M, ekm.config.alpha_scale_rad)
    info = {
        "neurons": len(ekm.w), "outside_reach": int((~reach).sum()),
        "forward_error_median_mm": float(np.median(err[reach]) * 1e3),
        "forward_error_p90_mm": float(np.quantile(err[reach], 0.9) * 1e3),
        "forward_error_max_mm": float(err[reach].max() * 1e3),
        "n_eff_min": float(fit.n_eff.min()),
        "pivot_gain_row0_front": float(np.mean(gain[row0 & front])),
    }
    print(f"{name}: {info['neurons']} neurons, {info['outside_reach']} farther than the window "
          f"(h = {bandwidth}) from every one-period move; at the others' own w_i, beta M_i u(w_i) "
          f"lands {info['forward_error_median_mm']:.2f} mm (median), {info['forward_error_p90_mm']:.2f} "
          f"(90 %), {info['forward_error_max_mm']:.2f} (max) from w_i; fewest effective samples "
          f"{info['n_eff_min']:.0f}; pivot gain of the first row's front neurons "
          f"{info['pivot_gain_row0_front']:.2f} units/rad")
    return info


# ---------------------------------------------------------------------- main
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(Path(__file__).resolve().parents[3] / "configs" / "paper.yaml"))
    ap.add_argument("--snapshot", default=None, help="keep this snapshot's w_i (default: the config's grid)")
    ap.add_argument("--zero-row", action="store_true", help="also every map with its d_i = 0 row's M_i zero")
    ap.add_argument("--zero-below-m", type=float, default=None,
                    help="--zero-row zeroes the neurons with d_i below this [m] instead of the first row")
    ap.add_argument("--compare-learned", action="store_true", help="also evaluate the snapshot itself")
    ap.add_argument("--oracle", action="store_true", help="also evaluate the kinematic oracle")
    ap.add_argument("--sets", nargs="+", default=["test", "validation"], choices=["test", "validation"])
    add_fit_options(ap)
    ap.add_argument("--seed", type=int, default=None, help="noise seed (default: the snapshot's seed, else 0)")
    ap.add_argument("--out", default=None, help="keep the maps, tables and logs here (default: a temp dir)")
    ap.add_argument("--json", default=None, help="write the numbers to this file")
    a = ap.parse_args(argv)
    check_fit_options(ap, a)
    if a.compare_learned and a.snapshot is None:
        ap.error("--compare-learned needs --snapshot")
    if a.zero_below_m is not None and not a.zero_row:
        ap.error("--zero-below-m goes with --zero-row")
    from hybridnav.experiments.config import load_experiment

    cfg = load_experiment(a.config)
    ekm, fit, tmpl, header = build(cfg, a.snapshot, bandwidth=a.bandwidth, command_step=a.command_step)
    seed = a.seed if a.seed is not None else int(header.get("meta", {}).get("seed", 0))
    src = a.snapshot or f"the initial grid of {a.config}"
    fit_info = describe_fit(f"ideal map on the w_i of {src}", ekm, fit, cfg, a.bandwidth)
    meta = {"seed": seed, "config": cfg.as_dict(),
            "ideal_map": {"w_from": str(a.snapshot) if a.snapshot else "grid", "bandwidth": a.bandwidth,
                          "command_step": a.command_step, "source_step": header.get("step"),
                          "what": "M_i = least-squares fit to the exact one-period kinematics "
                                  "(hybridnav.control.ideal); no training"}}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(a.out) if a.out else Path(tmp)
        out.mkdir(parents=True, exist_ok=True)
        maps: list[tuple[str, Path, EKM]] = []
        ekm.save(out / "ideal.npz", meta)
        maps.append(("ideal", out / "ideal.npz", ekm))
        if a.compare_learned:
            maps.append(("learned", Path(a.snapshot), tmpl))
        if a.zero_row:
            for name, path, _ in list(maps):
                z, _ = EKM.load(path)
                idx = ideal.zero_row(z, a.zero_below_m)
                d = z.w[idx, 1] * 1e3
                print(f"{name}+zero: {len(idx)} neurons' M_i set to 0 (d_i {d.min():.1f}-{d.max():.1f} mm)")
                zmeta = {**(meta if name == "ideal" else header.get("meta", {})), "seed": seed,
                         "zero_row": {"of": name, "below_m": a.zero_below_m, "neurons": idx.tolist()}}
                z.save(out / f"{name}_zero.npz", zmeta)
                maps.append((f"{name}+zero", out / f"{name}_zero.npz", z))
        world = cfg.load_train_world()
        rows = []
        for set_name in a.sets:
            for name, snap, m in maps:
                pq = evaluate(a.config, out / f"{name.replace('+', '_')}_{set_name}.parquet", set_name, seed, snap)
                df = pd.read_parquet(pq)
                ticks = tick_table(df, pq.with_suffix(".mcap"), m.c_star, ideal.input_scale(m))
                rows.append({"set": set_name, "map": name, **measure(df, ticks, world.start.xy)})
            if a.oracle:
                pq = evaluate(a.config, out / f"oracle_{set_name}.parquet", set_name, seed, baseline="oracle")
                df = pd.read_parquet(pq)
                ticks = tick_table(df, pq.with_suffix(".mcap"), None, None)
                rows.append({"set": set_name, "map": "oracle", **measure(df, ticks, world.start.xy)})
    print()
    show(rows)
    if a.json:
        Path(a.json).write_text(json.dumps({"argv": sys.argv[1:] if argv is None else argv, "fit": fit_info,
                                            "rows": rows}, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main, "ideal_map"))
