"""hybridnav scenario: run a scenario of §3.2 (Figs. 7-9) or a world file with a snapshot."""

from __future__ import annotations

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

HELP = "run a scenario (static_obstacle, moving_obstacle, changed_environment, or custom --world FILE)"


def configure(p) -> None:
    add_config(p)
    p.add_argument("name", metavar="NAME",
                   help="a registered scenario, or 'custom' with --world FILE")
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--model", help="EKM snapshot (snap_<step>.npz from hybridnav train)")
    which.add_argument("--controller", metavar="FILE.py:NAME",
                       help="a target-reaching module of one's own instead of an EKM, e.g. "
                            "examples/proportional_controller.py:Proportional (docs/extending.md)")
    which.add_argument("--policy", metavar="MODULE:CALLABLE",
                       help="a policy of the Gymnasium env TargetReaching-v0 (observation -> "
                            "action; FILE.py:NAME works too), e.g. hybridnav.envs.ppo:Policy "
                            "with --policy-kwargs '{\"path\": \"model.zip\"}' (docs/gym.md)")
    which.add_argument("--baseline", metavar="NAME",
                       help="a registered baseline controller with its avoidance (proportional, "
                            "proportional_reverse, oracle, oracle_2step, dwa; "
                            "hybridnav/experiments/baselines.py)")
    p.add_argument("--out", required=True, help="output directory (summary.json, trajectory.parquet, ...)")
    p.add_argument("--world", default=None,
                   help="world file to run instead of the config's scenario world; with a "
                        "registered NAME, that scenario's elements are enabled in it")
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    p.add_argument("--variants", type=int, default=0,
                   help="run K seeded variants and write DIR/variants.json (default: one run)")
    p.add_argument("--policy-kwargs", metavar="JSON", default=None,
                   help="with --policy: keyword arguments (a JSON object) for CALLABLE when it "
                        "is a class or factory")
    add_live(p)


def _fmt_mm(v) -> str:
    return "-" if v is None else f"{v * 1000:.1f}"


def one_line(s: dict) -> str:
    n_ok = sum(s["checkpoints_reached"])
    dist = ", ".join(_fmt_mm(d) for d in s["checkpoint_distances_m"])
    ttg = "not reached" if s["time_to_goal_s"] is None else f"{s['time_to_goal_s']:.1f} s"
    return (f"{s['scenario']} seed {s['seed']}: {'SUCCESS' if s['success'] else 'FAIL'}; "
            f"checkpoints {n_ok}/{len(s['checkpoints_reached'])} (closest {dist} mm), "
            f"{'stopped' if s['stopped_at_goal'] else 'not stopped'} at goal "
            f"(error {_fmt_mm(s['final_error_m'])} mm, time {ttg}), {s['contacts']} contacts, "
            f"{s['replans']} replans, {s['end_reason']}"
            + (f"; {s['failure']}" if s.get("failure") else ""))


def warn_planner(summaries) -> None:
    """Each distinct planner warning of the runs, once, as ``hybridnav: warning: ...``."""
    import sys

    said: list[str] = []
    for s in summaries:
        said += [w for w in s.get("planner_warnings") or [] if w not in said]
    for w in said:
        print(f"hybridnav: warning: {w}", file=sys.stderr)


def run(args) -> int:
    from hybridnav.control.ekm import EKM
    from hybridnav.core.errors import UserError
    from hybridnav.core.world import load_world
    from hybridnav.experiments import scenarios as S

    name = args.name
    if name == "custom":
        if args.world is None:
            raise UserError("scenario custom needs --world FILE")
    else:
        S.get_scenario(name)  # unknown name: one-line error listing the names
    if args.seed < 0:
        raise UserError(f"--seed: {args.seed} is negative (allowed: >= 0)")
    if args.variants < 0:
        raise UserError(f"--variants: {args.variants} (allowed: >= 0)")
    if args.variants and args.live is not None:
        raise UserError("--live serves one run's log: not with --variants (each writes its own file)")
    cfg = load_config(args)
    avoidance = None
    if args.baseline is not None:
        from hybridnav.experiments.baselines import make_baseline

        ekm, avoidance = make_baseline(cfg, args.baseline)
    elif args.controller is not None:
        ekm = load_controller(args.controller, cfg.architecture, cfg.load_robot())
    elif args.policy is not None:
        ekm = load_policy(args.policy, args.policy_kwargs, cfg)
    else:
        ekm, _header = EKM.load(existing_file(args.model, "snapshot"))
    if args.world is not None:
        world = load_world(existing_file(args.world, "world file"))
        if name != "custom":
            world = S.get_scenario(name).world(world)
    else:
        world = S.scenario_world(cfg, name)
    label = world.name if name == "custom" else name

    if args.variants:
        def show(i, s):
            print(f"  variant {i}: {one_line(s)}")

        freeze_start_up()
        res = S.run_variants(cfg, label if name != "custom" else "custom", ekm, args.variants,
                             seed=args.seed, out_dir=args.out, world=world, progress=show,
                             avoidance=avoidance)
        fails = ", ".join(f"{k} {v}" for k, v in res["failures"].items())
        print(f"{label}: {res['n']} variants, success rate {res['success_rate']:.2f}"
              f"{f' (failures: {fails})' if fails else ''} -> {args.out}/variants.json")
        warn_planner(res["variants"])
        return 0
    with live_server(args) as live:
        factory = None
        if live is not None:
            from pathlib import Path

            from hybridnav.experiments.logging import scenario_logger_factory

            Path(args.out).mkdir(parents=True, exist_ok=True)
            factory = scenario_logger_factory(Path(args.out) / "run.mcap", cfg, world, label,
                                              args.seed, live=live)
        freeze_start_up()
        s = S.run_scenario(cfg, world, ekm, seed=args.seed, out_dir=args.out, name=label,
                           logger_factory=factory, avoidance=avoidance)
    print(f"{one_line(s)} -> {args.out}")
    warn_planner([s])
    return 0
