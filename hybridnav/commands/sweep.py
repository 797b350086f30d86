"""hybridnav sweep: the steps of `snakemake sweeps` (configs/sweeps.yaml).

- ``hybridnav sweep config --base CONFIG --set KEY=VALUE ... --out FILE``: one point's
  experiment config (the base with dotted keys set; paths rewritten for the new place);
- ``hybridnav sweep results --sweeps FILE --sweep NAME --points DIR --point VALUE=ID ...
  --out DIR``: the sweep's table (one row per point, method and seed), its summary (mean
  and 95 % bootstrap interval over seeds) and its figure.
"""

from __future__ import annotations

HELP = "a sweep point's config, or a sweep's table and figure (snakemake -j2 sweeps)"
PATH_KEYS = ("robot", "train_world", "scenario_world", "sweeps")


def configure(p) -> None:
    sub = p.add_subparsers(dest="step", metavar="STEP", required=True)
    c = sub.add_parser("config", help="write one sweep point's experiment config")
    c.add_argument("--base", required=True, help="the experiment config the point changes")
    c.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="a dotted key and its value (YAML), e.g. ekm.rows=5 (repeatable)")
    c.add_argument("--out", required=True, help="the point's config file (.yaml)")
    r = sub.add_parser("results", help="a sweep's table, summary and figure")
    r.add_argument("--sweeps", required=True, help="the sweeps file (configs/sweeps.yaml)")
    r.add_argument("--sweep", required=True, help="the sweep's name in it")
    r.add_argument("--points", required=True, help="directory of the points, <dir>/<id>/<method>/seed<s>/")
    r.add_argument("--point", action="append", default=[], metavar="VALUE=ID",
                   help="a swept value and its point's directory name (one per value)")
    r.add_argument("--out", required=True, help="output directory (<sweep>.csv, _summary.csv, .png, .pdf, .json)")


def parse_set(items: list[str]) -> dict:
    import yaml

    from hybridnav.core.errors import UserError

    out = {}
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep or not key:
            raise UserError(f"--set {item!r}: expected KEY=VALUE")
        try:
            out[key] = yaml.safe_load(raw)
        except yaml.YAMLError:
            raise UserError(f"--set {item!r}: the value is not valid YAML") from None
    return out


def write_config(base: str, sets: dict, out: str) -> None:
    import os
    from pathlib import Path

    import yaml

    from hybridnav.core.errors import ConfigError
    from hybridnav.experiments.config import load_experiment
    from hybridnav.experiments.sweeps import apply

    bp = Path(base)
    if not bp.is_file():
        raise ConfigError(f"{bp}: config not found")
    data = yaml.safe_load(bp.read_text()) or {}
    data = apply(data, sets)
    op = Path(out)
    op.parent.mkdir(parents=True, exist_ok=True)
    for k in PATH_KEYS:  # relative to the config file: re-anchor at the new place
        if isinstance(data.get(k), str) and not os.path.isabs(data[k]):
            data[k] = os.path.relpath(os.path.normpath(bp.parent / data[k]), op.parent)
    text = ("# Written by hybridnav sweep config: one sweep point. Do not edit.\n"
            f"# base: {base}; set: {', '.join(f'{k}={v}' for k, v in sets.items()) or 'nothing'}\n"
            + yaml.safe_dump(data, sort_keys=False))
    tmp = op.with_name(f".{op.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    try:
        load_experiment(tmp)  # a point that is not a valid experiment fails here, named
    except ConfigError as e:
        tmp.unlink()
        raise ConfigError(str(e).replace(str(tmp), str(op))) from None
    os.replace(tmp, op)


def results(args) -> int:
    import math
    from pathlib import Path

    import pandas as pd
    import yaml

    from hybridnav.analysis import metrics
    from hybridnav.analysis.aggregate import write_atomic
    from hybridnav.analysis.intervals import mean_ci
    from hybridnav.core.errors import DataError, UserError
    from hybridnav.experiments.sweeps import load_sweeps
    from hybridnav.figures import sweep as fig

    sw = load_sweeps(args.sweeps)
    s = sw.get(args.sweep)
    ids = {}
    for item in args.point:
        v, sep, pid = item.partition("=")
        if not sep or not pid:
            raise UserError(f"--point {item!r}: expected VALUE=ID")
        ids[float(v)] = pid
    missing = [v for v in s.values if float(v) not in ids]
    if missing:
        raise UserError(f"--point: no point given for value(s) {missing} of sweep {s.name}")
    rows = []
    for v in s.values:
        pid = ids[float(v)]
        cfg_path = Path(args.points) / pid / "config.yaml"
        period = 1.024
        if cfg_path.is_file():
            period = float((yaml.safe_load(cfg_path.read_text()) or {}).get("architecture", {})
                           .get("target_reaching_period_s", period))
        for m in sw.methods:
            for seed in sw.seeds:
                p = Path(args.points) / pid / m / f"seed{seed}" / "test.parquet"
                if not p.is_file():
                    raise DataError(f"{p}: evaluation of sweep point {pid} not found")
                try:
                    df = pd.read_parquet(p)
                except Exception as e:  # noqa: BLE001
                    raise DataError(f"{p}: cannot read parquet ({e})") from None
                sm = metrics.summary(df, [0.005, 0.01, 0.025])
                rows.append({"sweep": s.name, "value": v, "point": pid, "method": m, "seed": seed,
                             "E_m": sm["E_m"], "E_stopped_m": sm["E_stopped_m"],
                             "stopped_frac": sm["stopped_frac"],
                             **{f"{k}_{e}": sm[f"{k}_{e}"] for k in ("P", "T") for e in ("5mm", "10mm", "25mm")},
                             "period_s": period,
                             "T_10mm_s_per_m": sm["T_10mm"] * period if math.isfinite(sm["T_10mm"]) else math.nan})
    table = pd.DataFrame(rows)
    summ = []
    for (v, m), g in table.groupby(["value", "method"], sort=False):
        for key in ("E_m", "E_stopped_m", "stopped_frac", "P_5mm", "P_10mm", "P_25mm", "T_5mm", "T_10mm",
                    "T_25mm", "T_10mm_s_per_m"):
            ci = mean_ci(g[key])
            summ.append({"sweep": s.name, "value": v, "method": m, "metric": key, "mean": ci["mean"],
                         "ci_low": ci["ci_low"], "ci_high": ci["ci_high"], "n": ci["n"]})
    summary = pd.DataFrame(summ)
    out = Path(args.out)
    tp, sp = out / f"{s.name}.csv", out / f"{s.name}_summary.csv"
    write_atomic(tp, table.to_csv(index=False, float_format="%.9g", lineterminator="\n"))
    write_atomic(sp, summary.to_csv(index=False, float_format="%.9g", lineterminator="\n"))
    fig.make(tp, sp, out, s.name, s.label, s.axis)
    print(f"sweep {s.name}: {len(s.values)} points x {len(sw.methods)} methods x {len(sw.seeds)} seeds "
          f"-> {tp}, {sp}, {out / s.name}.{{png,pdf,json}}")
    return 0


def run(args) -> int:
    if args.step == "config":
        write_config(args.base, parse_set(args.set), args.out)
        print(f"wrote {args.out}")
        return 0
    return results(args)
