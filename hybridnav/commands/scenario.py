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
    p.add_argument("--with-variants", type=int, default=0, metavar="K",
                   help="the run, then K seeded variants in the same process into OUT/variants "
                        "(the same files as a second call with --variants K --out OUT/variants, "
                        "one start-up less; the DAG's scenario job; --live serves the run only)")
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
    if args.with_variants < 0:
        raise UserError(f"--with-variants: {args.with_variants} (allowed: >= 0)")
    if args.with_variants and args.variants:
        raise UserError("--with-variants: not with --variants (that runs the variants alone)")
    cfg = load_config(args)

    def module():
        """The controller and its avoidance, as read from the arguments (again for the
        variants of --with-variants: what a second call would read; a --controller or
        --policy named by an importable module path is imported once, so an object that
        keeps state between runs without a reset() would carry it into the variants)."""
        if args.baseline is not None:
            from hybridnav.experiments.baselines import make_baseline

            return make_baseline(cfg, args.baseline)
        if args.controller is not None:
            return load_controller(args.controller, cfg.architecture, cfg.load_robot()), None
        if args.policy is not None:
            return load_policy(args.policy, args.policy_kwargs, cfg), None
        return EKM.load(existing_file(args.model, "snapshot"))[0], None

    def scenario_world():
        if args.world is not None:
            w = load_world(existing_file(args.world, "world file"))
            return w if name == "custom" else S.get_scenario(name).world(w)
        return S.scenario_world(cfg, name)

    ekm, avoidance = module()
    world = scenario_world()
    label = world.name if name == "custom" else name

    def variants(k: int, out) -> None:
        def show(i, s):
            print(f"  variant {i}: {one_line(s)}")

        freeze_start_up()
        res = S.run_variants(cfg, label if name != "custom" else "custom", ekm, k,
                             seed=args.seed, out_dir=out, world=world, progress=show,
                             avoidance=avoidance)
        fails = ", ".join(f"{k} {v}" for k, v in res["failures"].items())
        print(f"{label}: {res['n']} variants, success rate {res['success_rate']:.2f}"
              f"{f' (failures: {fails})' if fails else ''} -> {out}/variants.json")
        warn_planner(res["variants"])

    if args.variants:
        variants(args.variants, args.out)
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
    if args.with_variants:
        from pathlib import Path

        (ekm, avoidance), world = module(), scenario_world()  # fresh, as a second call's
        variants(args.with_variants, str(Path(args.out) / "variants"))
    return 0
