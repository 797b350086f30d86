"""hybridnav evaluate: the fixed 50-target test of §3.1 on a frozen snapshot."""

from __future__ import annotations

import argparse

from hybridnav.commands.common import (
    add_config,
    add_live,
    existing_file,
    freeze_start_up,
    live_server,
    load_config,
    load_controller,
    load_policy,
)

HELP = "run the fixed target test on a snapshot (no learning); per-target traces to parquet"


def configure(p) -> None:
    add_config(p)
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--snapshot", nargs="+", metavar="SNAPSHOT",
                       help="snap_<step>.npz from hybridnav train; several are tested one after "
                            "the other in one process (then --out holds {step})")
    which.add_argument("--controller", metavar="FILE.py:NAME",
                       help="a target-reaching module of one's own instead of an EKM, e.g. "
                            "examples/proportional_controller.py:Proportional (docs/extending.md)")
    which.add_argument("--policy", metavar="MODULE:CALLABLE",
                       help="a policy of the Gymnasium env TargetReaching-v0 (observation -> "
                            "action; FILE.py:NAME works too), e.g. hybridnav.envs.ppo:Policy "
                            "with --policy-kwargs '{\"path\": \"model.zip\"}' (docs/gym.md)")
    which.add_argument("--baseline", metavar="NAME",
                       help="a registered baseline controller (proportional, proportional_reverse, "
                            "oracle, oracle_2step, dwa; hybridnav/experiments/baselines.py)")
    p.add_argument("--seed", type=int, default=None,
                   help="noise seed of the run (default: a snapshot's training seed, else 0)")
    p.add_argument("--out", required=True,
                   help="output .parquet (one row per target); '{step}' in it is replaced by "
                        "the snapshot's training step (required with several snapshots)")
    p.add_argument("--set", default="test", choices=["test", "validation", "holdout"],
                   help="target set: the fixed test set (default), the validation set (for "
                        "choosing hyper-parameters) or the holdout set (a check of the test)")
    p.add_argument("--mcap", default=None,
                   help="the run's log (MCAP; default OUT with .mcap; '{step}' as in --out)")
    p.add_argument("--holdout-out", metavar="PARQUET", default=None,
                   help="with --snapshot and the test set: then the last snapshot given on the "
                        "holdout set too, in the same process (the DAG's check of the test; "
                        "its log beside it with .mcap): the same outputs as a second call "
                        "with --set holdout, one start-up less")
    p.add_argument("--no-mcap", action="store_true", help="write no MCAP log")
    p.add_argument("--full-log", action="store_true",
                   help="log every avoidance tick (pose, IR scan) even in a world without "
                        "obstacles, where by default the log keeps the target-reaching ticks")
    p.add_argument("--policy-kwargs", metavar="JSON", default=None,
                   help="with --policy: keyword arguments (a JSON object) for CALLABLE when it "
                        "is a class or factory")
    add_live(p)


def run(args) -> int:
    from hybridnav.control.ekm import EKM
    from hybridnav.core.errors import UserError

    if not args.out.endswith(".parquet"):
        raise UserError(f"--out: {args.out!r} must end with .parquet")
    if args.seed is not None and args.seed < 0:
        raise UserError(f"--seed: {args.seed} is negative (allowed: >= 0)")
    snapshots = args.snapshot or [None]
    for opt, value in (("--out", args.out), ("--mcap", args.mcap)):
        if value is not None and len(snapshots) > 1 and "{step}" not in value:
            raise UserError(f"{opt}: {value!r} must contain {{step}} when several snapshots "
                            "are given (one output per snapshot)")
    if args.policy_kwargs is not None and args.policy is None:
        raise UserError("--policy-kwargs: only with --policy")
    if args.holdout_out is not None:
        if args.snapshot is None or args.set != "test":
            raise UserError("--holdout-out: only with --snapshot and the test set (--set test)")
        if not args.holdout_out.endswith(".parquet"):
            raise UserError(f"--holdout-out: {args.holdout_out!r} must end with .parquet")
    cfg = load_config(args)
    # every snapshot is read before any test runs: a bad one fails before anything is written
    maps = [None if s is None else EKM.load(existing_file(s, "snapshot")) for s in snapshots]
    if args.holdout_out is not None:
        _no_overwrite(args, snapshots, maps)
    for snap, loaded in zip(snapshots, maps, strict=True):
        if loaded is None:
            ekm, header, avoidance, source = _module(args, cfg)
        else:
            (ekm, header), avoidance, source = loaded, None, snap
        _test(args, cfg, ekm, header, avoidance, source, _file_step(snap, header))
    if args.holdout_out is not None:  # the last map, as `--snapshot LAST --set holdout` tests it
        (ekm, header), snap = EKM.load(snapshots[-1]), snapshots[-1]
        held = argparse.Namespace(**{**vars(args), "set": "holdout", "out": args.holdout_out,
                                     "mcap": None})
        _test(held, cfg, ekm, header, None, snap, _file_step(snap, header))
    return 0


def _no_overwrite(args, snapshots, maps) -> None:
    """--holdout-out (and its log) must not be one of the test's outputs."""
    from pathlib import Path

    from hybridnav.core.errors import UserError

    held = Path(args.holdout_out).resolve()
    outs = set()
    for snap, (_, header) in zip(snapshots, maps, strict=True):
        step = _file_step(snap, header)
        outs.add(Path(args.out.replace("{step}", step)).resolve())
        if not args.no_mcap:
            outs.add(Path(_mcap_path(args, step)).resolve())
    mine = {held} | (set() if args.no_mcap else {held.with_suffix(".mcap")})
    if mine & outs:
        raise UserError(f"--holdout-out: {args.holdout_out!r} would overwrite an output of the "
                        "test (--out, --mcap)")


def _mcap_path(args, step_text: str) -> str:
    """The test's log: --mcap, else --out with .mcap; '{step}' filled in."""
    return (args.mcap or args.out[: -len(".parquet")] + ".mcap").replace("{step}", step_text)


def _file_step(snapshot, header) -> str:
    """What {step} stands for: the step in the name snap_<step>.npz that hybridnav train
    gives a snapshot (the DAG's file step), else the step in the snapshot's header."""
    import re
    from pathlib import Path

    m = re.fullmatch(r"snap_(\d+)\.npz", Path(snapshot).name) if snapshot else None
    return str(int(m.group(1))) if m else str(header.get("step"))


def _module(args, cfg):
    """A baseline or a module of one's own: (controller, header, avoidance, source)."""
    if args.baseline is not None:
        from hybridnav.experiments.baselines import make_baseline

        ekm, avoidance = make_baseline(cfg, args.baseline)
        return ekm, {"method": args.baseline, "step": None, "meta": {}}, avoidance, \
            f"baseline {args.baseline}"
    from hybridnav.experiments.scenarios import model_info

    if args.policy is not None:
        ekm = load_policy(args.policy, args.policy_kwargs, cfg)
        return ekm, {"method": ekm.method, "step": None, "meta": {}}, None, args.policy
    ekm = load_controller(args.controller, cfg.architecture, cfg.load_robot())
    info = model_info(ekm)
    return ekm, {"method": info["method"], "step": info["step"], "meta": {}}, None, args.controller


def _test(args, cfg, ekm, header, avoidance, source, step_text) -> None:
    """One test of one controller: its parquet, its log and its summary line."""
    from hybridnav.analysis import metrics
    from hybridnav.experiments import protocols

    out = args.out.replace("{step}", step_text)
    test = getattr(cfg, args.set)  # test, validation or holdout
    seed = args.seed if args.seed is not None else int(header.get("meta", {}).get("seed", 0))
    if args.seed is not None:
        header = {**header, "meta": {**header.get("meta", {}), "seed": seed}}
    with live_server(args, not args.no_mcap) as live:
        factory = None
        if not args.no_mcap:
            from pathlib import Path

            from hybridnav.experiments.logging import evaluation_logger_factory

            mcap = _mcap_path(args, step_text)
            Path(mcap).parent.mkdir(parents=True, exist_ok=True)
            factory = evaluation_logger_factory(mcap, cfg, header, source, live=live,
                                                 full=True if args.full_log else None)
        freeze_start_up()
        df = protocols.evaluate(cfg, ekm, test, seed=seed, logger_factory=factory,
                                avoidance=avoidance)
    df.insert(0, "method", header["method"])
    df.insert(1, "seed", int(header.get("meta", {}).get("seed", -1)))
    df.insert(2, "snapshot_step", header["step"])
    protocols.write_parquet(df, out)
    s = metrics.summary(df, [0.01])
    print(f"{source}: E = {s['E_m'] * 1000:.2f} mm, P(10 mm) = {s['P_10mm']:.2f}, "
          f"T(10 mm) = {s['T_10mm']:.1f} steps/m", flush=True)
