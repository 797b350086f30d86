"""hybridnav train: the online training trial of §3.1."""

from __future__ import annotations

from hybridnav.commands.common import (
    add_config,
    add_live,
    freeze_start_up,
    live_server,
    load_config,
)

HELP = "train a direct or indirect EKM online in the free world; snapshots every N steps"


def configure(p) -> None:
    add_config(p)
    p.add_argument("--method", required=True, choices=["indirect", "direct"])
    p.add_argument("--seed", required=True, type=int)
    p.add_argument("--out", required=True, help="output directory for snap_<step>.npz")
    p.add_argument("--steps", type=int, default=None, help="override training.steps")
    p.add_argument("--mcap", default=None,
                   help="the training log (MCAP; default OUT/train.mcap; none if training.log_every is 0)")
    p.add_argument("--no-mcap", action="store_true", help="write no MCAP log")
    p.add_argument("--test-out", metavar="PARQUET", default=None,
                   help="then the final snapshot on the test set, in the same process, with no "
                        "log (a sweep trial): the same parquet as `hybridnav evaluate --snapshot "
                        "FINAL --out PARQUET --no-mcap`, one start-up less")
    add_live(p)


def run(args) -> int:
    import dataclasses

    from hybridnav.core.errors import UserError
    from hybridnav.experiments import protocols

    if args.test_out is not None and not args.test_out.endswith(".parquet"):
        raise UserError(f"--test-out: {args.test_out!r} must end with .parquet")
    cfg = load_config(args)
    if args.seed < 0:
        raise UserError(f"--seed: {args.seed} is negative (allowed: >= 0)")
    if args.steps is not None:
        if args.steps < 1:
            raise UserError(f"--steps: {args.steps} (allowed: >= 1)")
        t = dataclasses.replace(cfg.training, steps=args.steps,
                                snapshot_every=min(cfg.training.snapshot_every, args.steps))
        cfg = dataclasses.replace(cfg, training=t)
    logging = not args.no_mcap and cfg.training.log_every > 0
    with live_server(args, logging) as live:
        factory = None
        if logging:
            from pathlib import Path

            from hybridnav.experiments.logging import training_logger_factory

            mcap = args.mcap or str(Path(args.out) / "train.mcap")
            factory = training_logger_factory(mcap, cfg, args.method, args.seed, live=live)
        freeze_start_up()
        paths = protocols.train(cfg, args.method, args.seed, args.out, logger_factory=factory)
    print(f"wrote {len(paths)} snapshots to {args.out}")
    if args.test_out is not None:
        _test_final(args, cfg, paths[-1])
    return 0


def _test_final(args, cfg, snapshot) -> None:
    """The final map on the test set as `hybridnav evaluate --snapshot SNAPSHOT --out
    TEST_OUT --no-mcap` tests it: read back from its file, the noise seed its header's."""
    import argparse

    from hybridnav.commands.evaluate import _file_step, _test
    from hybridnav.control.ekm import EKM

    ekm, header = EKM.load(snapshot)
    test = argparse.Namespace(out=args.test_out, set="test", seed=None, no_mcap=True,
                              mcap=None, full_log=False, live=None)
    _test(test, cfg, ekm, header, None, str(snapshot), _file_step(str(snapshot), header))
