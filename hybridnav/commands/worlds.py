"""hybridnav worlds: the benchmark of generated worlds (issue 28; `snakemake -j2 benchmark`).

- ``hybridnav worlds generate --count N --seed S --out DIR``: N validated worlds of the
  generator's family (hybridnav/experiments/worldgen.py), each ``world_<i>.yaml`` with its
  ``world_<i>.metrics.json``, and ``suite.csv`` ordered by difficulty;
- ``hybridnav worlds run --suite DIR (--baseline NAME | --model SNAPSHOT | --controller
  FILE.py:NAME) --out DIR [--shard k/K] [--seed N] [--max-time S]``: one controller on
  the suite (or every K-th world from the k-th), each run in ``DIR/<world>/``;
- ``hybridnav worlds leaderboard --suite DIR --runs DIR --controllers A,B,... --out DIR``:
  runs.csv, leaderboard.csv, benchmark.json and the figure of success against difficulty.
"""

from __future__ import annotations

from hybridnav.commands.common import add_config

HELP = "generate a suite of worlds, run a controller on it, or write its leaderboard (benchmark)"


def configure(p) -> None:
    sub = p.add_subparsers(dest="step", metavar="STEP", required=True)
    g = sub.add_parser("generate", help="write N validated worlds with their difficulty metrics")
    add_config(g)
    g.add_argument("--count", type=int, required=True, help="number of worlds (>= 1)")
    g.add_argument("--seed", type=int, required=True, help="the suite's seed (>= 0)")
    g.add_argument("--out", required=True, help="output directory (world_<i>.yaml, .metrics.json, suite.csv)")
    r = sub.add_parser("run", help="one controller on every world of a suite (or a shard of it)")
    add_config(r)
    r.add_argument("--suite", required=True, help="a directory of hybridnav worlds generate")
    which = r.add_mutually_exclusive_group(required=True)
    which.add_argument("--baseline", metavar="NAME", help="a registered baseline (proportional, proportional_reverse, oracle, dwa, ...)")
    which.add_argument("--model", metavar="SNAPSHOT", help="an EKM snapshot (snap_<step>.npz)")
    which.add_argument("--controller", metavar="FILE.py:NAME", help="a target-reaching module of one's own")
    r.add_argument("--out", required=True, help="the controller's directory (one <world>/ per run)")
    r.add_argument("--shard", default=None, metavar="k/K", help="only every K-th world from the k-th (0-based)")
    r.add_argument("--seed", type=int, default=0, help="the benchmark's noise seed (default 0)")
    r.add_argument("--max-time", type=float, default=None, metavar="S",
                   help="cap every world's time limit at S simulated seconds (the CI variant)")
    r.add_argument("--no-mcap", action="store_true", help="no run.mcap per run")
    b = sub.add_parser("leaderboard", help="the runs' table, the leaderboard and the figure")
    b.add_argument("--suite", required=True, help="the suite directory (suite.csv)")
    b.add_argument("--runs", required=True, help="the runs' directory, <runs>/<controller>/<world>/")
    b.add_argument("--controllers", required=True, help="comma-separated controller directory names")
    b.add_argument("--out", required=True, help="output directory (leaderboard.csv, runs.csv, figure)")


def _generate(args) -> int:
    from hybridnav.commands.common import load_config
    from hybridnav.core.errors import UserError
    from hybridnav.experiments.worldgen import generate

    if args.count < 1:
        raise UserError(f"--count: {args.count} (allowed: >= 1)")
    if args.seed < 0:
        raise UserError(f"--seed: {args.seed} (allowed: an integer >= 0)")
    cfg = load_config(args)

    def show(i, m):
        print(f"  {m['world']}: {m['layout']} of {m['rooms']} rooms, narrowest doorway "
              f"{m['narrowest_doorway_m'] * 1000:.0f} mm, {m['unknown_obstacles']} unknown, {m['movers']} "
              f"movers, {m['closing_doors']} closing doors, optimal path {m['optimal_path_m']:.2f} m "
              f"({m['draws']} draws)")

    rows = generate(args.count, args.seed, args.out, cfg.load_robot(), cfg.architecture.checkpoint_reach_m,
                    progress=show)
    print(f"wrote {len(rows)} worlds of seed {args.seed} -> {args.out}/suite.csv")
    return 0


def _run(args) -> int:
    from hybridnav.commands.common import (
        existing_file,
        freeze_start_up,
        load_config,
        load_controller,
    )
    from hybridnav.core.errors import UserError
    from hybridnav.experiments.benchmark import run_suite, shard_of, suite_worlds

    if args.seed < 0:
        raise UserError(f"--seed: {args.seed} (allowed: an integer >= 0)")
    files = suite_worlds(args.suite)
    k, n, mine = shard_of(files, args.shard)
    cfg = load_config(args)
    avoidance = None
    if args.baseline is not None:
        from hybridnav.experiments.baselines import make_baseline

        module, avoidance = make_baseline(cfg, args.baseline)
        label = args.baseline
    elif args.controller is not None:
        module = load_controller(args.controller, cfg.architecture, cfg.load_robot())
        label = args.controller.rsplit(":", 1)[-1]
    else:
        from hybridnav.control.ekm import EKM

        module, _header = EKM.load(existing_file(args.model, "snapshot"))
        label = str(module.method)

    def show(row):
        print(f"  {row['world']}: {'SUCCESS' if row['success'] else 'FAIL ' + str(row['failure'])}, "
              f"{row['contacts']} contacts ({row['contacts_at_fault']} at fault), {row['wall_s']:.1f} s")

    freeze_start_up()
    rec = run_suite(cfg, mine, module, avoidance, args.out, controller=label, seed=args.seed,
                    max_time_s=args.max_time, mcap=not args.no_mcap, shard=(k, n), progress=show)
    ok = sum(r["success"] for r in rec["runs"])
    print(f"{label}: {ok} of {len(rec['runs'])} worlds -> {args.out}/shard{k}.json")
    return 0


def _leaderboard(args) -> int:
    import json
    from pathlib import Path

    from hybridnav.analysis import benchmark as B
    from hybridnav.core.errors import UserError
    from hybridnav.experiments.scenarios import outcome_line, write_json
    from hybridnav.figures.benchmark import plot

    controllers = [c for c in args.controllers.split(",") if c]
    if not controllers or len(set(controllers)) != len(controllers):
        raise UserError(f"--controllers {args.controllers!r} (allowed: distinct comma-separated names)")
    rows = B.run_rows(args.suite, args.runs, controllers, outcome=outcome_line)
    board = B.leaderboard(rows)
    out = Path(args.out)
    B.write_csv(rows, B.RUN_COLUMNS, out / "runs.csv")
    B.write_csv(board, B.BOARD_COLUMNS, out / "leaderboard.csv")
    plot(rows, out)
    suite = B.read_suite(args.suite)
    shard = next(iter(sorted((Path(args.runs) / controllers[0]).glob("shard*.json"))), None)
    noise = json.loads(shard.read_text()).get("seed") if shard else None
    write_json({"suite_seed": int(suite[0]["seed"]) if suite else None, "worlds": len(suite),
                "noise_seed": noise, "controllers": controllers,
                "score": {"fast": B.SCORE_FAST, "slow": B.SCORE_SLOW}}, out / "benchmark.json")
    for r in board:
        print(f"  {r['controller']}: success {100 * r['success']:.0f} % [{100 * r['success_ci_low']:.0f}, "
              f"{100 * r['success_ci_high']:.0f}], score {r['score']:.3f}; {r['failures'] or 'no failures'}")
    print(f"wrote {out}/leaderboard.csv, runs.csv, benchmark_success.png")
    return 0


def run(args) -> int:
    return {"generate": _generate, "run": _run, "leaderboard": _leaderboard}[args.step](args)
