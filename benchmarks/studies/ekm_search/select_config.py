"""The selection rule of tune_ekm_results.md (beside this script), applied to every recorded trial.

    python benchmarks/studies/ekm_search/select_config.py [--csv FILE] [--markdown]

(``--csv`` default: tune_ekm_results.csv beside this script.)

The rule (written in tune_ekm_results.md, "The selection rule", before the phases it
governs ran): among the settings with a complete validation row (100,000 training steps,
the validation targets, each of the validation seeds 10-14, both methods), the lowest mean
validation E of the indirect map; one set of values for both maps. A setting whose mean
lies within one paired standard error of the lowest (paired over the five seeds) ties
with it, and a tie goes to the setting with fewer switches the paper's text does not
describe (``SWITCHES``), then to the lower mean.

Rows are recorded as overrides of configs/paper.yaml *as it stood in their phase*. To
compare them, each row's overrides are resolved against its phase's base (``BASES``) into
the values of the keys that have varied since the speed-mode robot (phase H); rows of
earlier phases ran another robot and are left out. Prints every complete setting with its
mean E (per seed), P(10 mm), T(10 mm), stopped fraction, the direct map's numbers, its
switches, the paired difference from the best and the rule's verdict.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import pandas as pd

SEEDS = (10, 11, 12, 13, 14)  # the validation seeds (never the DAG's 0-4)
STEPS = 100_000

# configs/paper.yaml's values of the keys that differ between phase bases. A phase's row
# overrides its base; a key left out of every base has the value of the current paper.yaml.
_FB9045E = {  # phases H-M: paper.yaml of commit fb9045e (phase D's values, speed-mode robot)
    "ekm.a_set": "tolerance", "ekm.a_set_k": 8, "ekm.d_init_max_m": 0.16,
    "ekm.init_output_dist": "normal", "ekm.init_output_std": 5.0, "ekm.init_output_max": 25.0,
    "training.zero_step": "next_checkpoint", "training.train_target": "c_p",
    "ekm.alpha_scale_rad": math.pi, "ekm.eta_end": 0.01,
}
_PHASE_I = {**_FB9045E, "ekm.a_set": "count", "ekm.d_init_max_m": 0.1,  # phase N
            "ekm.init_output_dist": "uniform", "training.zero_step": "execute"}
_K8 = {**_FB9045E, "ekm.a_set": "count", "ekm.d_init_max_m": 0.1}  # phases O-P (phase N's choice)
_RULE_PICK = {**_K8, "ekm.init_output_std": 10.0, "training.zero_step": "execute"}  # phase Q
_PHASE_Q_PICK = {**_RULE_PICK, "ekm.alpha_scale_rad": 1.0, "ekm.eta_end": 0.03}  # from R on
BASES = {**dict.fromkeys("HIJKLM", _FB9045E), "N": _PHASE_I, "O": _K8, "P": _K8, "Q": _RULE_PICK}
LATER_BASE = _PHASE_Q_PICK  # phases after Q: paper.yaml as the rule left it (tune_ekm_results.md)

# Switches the paper's text does not describe: a value (other than the default) that adds a
# mechanism §2-3 do not mention. Hyper-parameters the paper leaves open (learning rates,
# widths, gamma, K, the grid's extent, the output initialisation, input scaling) are not
# switches; neither are readings of its text (Eq. 4's A(alpha), train_target "executed":
# the integer command the motors ran, which produced v).
SWITCHES = {
    "training.exploration_noise_units": lambda v: float(v) > 0,  # noise on c_p
    "training.attributable_within_units": lambda v: float(v) > 0,  # moves left out
    "training.zero_step": lambda v: v == "next_checkpoint",  # the paper trains after every move
    "training.checkpoint_reach_m": lambda v: float(v) > 0,  # training checkpoints end early
    "ekm.learn_alpha_min_d_m": lambda v: float(v) > 0,  # short moves leave alpha_i alone
}


def resolve(phase: str, overrides: str) -> dict:
    """The row's values of every key that has varied, as one dict."""
    base = BASES.get(phase, LATER_BASE)
    full = {**base, **json.loads(overrides)}
    for k in ("training.steps", "training.snapshot_every"):
        full.pop(k, None)
    # tune_ekm.py decays eta and sigma over the trial's steps unless a row sets its own
    # schedule: only a schedule other than the row's 100,000 steps is a setting of its own
    if float(full.get("ekm.schedule_steps", STEPS)) == STEPS:
        full.pop("ekm.schedule_steps", None)
    if full["ekm.init_output_dist"] == "uniform":  # the unused width of the other draw
        full.pop("ekm.init_output_std")
    else:
        full.pop("ekm.init_output_max")
    if full["ekm.a_set"] == "tolerance":
        full.pop("ekm.a_set_k")
    return full


def switches(full: dict) -> list[str]:
    return [k for k, on in SWITCHES.items() if k in full and on(full[k])]


def label(full: dict) -> str:
    """The setting relative to the rule's pick (what changes against configs/paper.yaml)."""
    ref = resolve("R", "{}")
    diff = {k: v for k, v in full.items() if ref.get(k) != v}
    diff.update({k: None for k in ref if k not in full})
    return json.dumps(diff, sort_keys=True) if diff else "(the rule's pick: configs/paper.yaml)"


def table(csv_path: Path) -> pd.DataFrame:
    d = pd.read_csv(csv_path)
    d = d[(d.steps == STEPS) & (d.set == "validation") & d.seed.isin(SEEDS)
          & ~d.phase.isin(list("ABCDEFG"))].copy()
    d["setting"] = [json.dumps(resolve(p, o), sort_keys=True) for p, o in zip(d.phase, d.overrides, strict=True)]
    rows = []
    for setting, g in d.groupby("setting", sort=False):
        ind = g[g.method == "indirect"].drop_duplicates("seed", keep="last").set_index("seed")
        dirm = g[g.method == "direct"].drop_duplicates("seed", keep="last").set_index("seed")
        complete = set(SEEDS) <= set(ind.index) and set(SEEDS) <= set(dirm.index)
        full = json.loads(setting)
        rows.append({
            "setting": label(full), "phases": "".join(sorted(set(g.phase))),
            "complete": complete, "seeds": sorted(ind.index),
            "E_by_seed": ", ".join(f"{float(ind.E_mm.get(s, math.nan)):.1f}" for s in SEEDS),
            "E": ind.E_mm.reindex(SEEDS).mean() if complete else ind.E_mm.mean(),
            "stopped": ind.stopped.mean(), "P10": ind.P10.mean(), "T10": ind.T10.mean(),
            "E_direct": dirm.E_mm.mean(), "P10_direct": dirm.P10.mean(),
            "T10_direct": dirm.T10.mean(), "switches": ", ".join(switches(full)) or "-", "_E": ind.E_mm,
        })
    return pd.DataFrame(rows)


def apply_rule(t: pd.DataFrame) -> pd.DataFrame:
    """The verdict of the rule for each complete setting (see the module docstring)."""
    c = t[t.complete].copy()
    best = c.E.idxmin()
    e_best = c.loc[best, "_E"].reindex(SEEDS)
    diff, se = [], []
    for i in c.index:
        dd = c.loc[i, "_E"].reindex(SEEDS) - e_best
        diff.append(dd.mean())
        se.append(dd.std(ddof=1) / math.sqrt(len(SEEDS)) if i != best else 0.0)
    c["diff_from_lowest"], c["paired_se"] = diff, se
    c["ties_lowest"] = [i == best or abs(dm) <= s for i, dm, s in zip(c.index, diff, se, strict=True)]
    tied = c[c.ties_lowest]
    n_sw = tied.switches.map(lambda s: 0 if s == "-" else len(s.split(", ")))
    pick = tied[n_sw == n_sw.min()].E.idxmin()
    c["verdict"] = ["CHOSEN" if i == pick else ("tie, loses on switches/E" if c.loc[i, "ties_lowest"]
                    else "worse by more than 1 SE") for i in c.index]
    return c.sort_values("E")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--csv", default=str(Path(__file__).with_name("tune_ekm_results.csv")))
    ap.add_argument("--markdown", action="store_true", help="print a Markdown table")
    a = ap.parse_args(argv)
    t = table(Path(a.csv))
    r = apply_rule(t)
    cols = ["verdict", "setting", "phases", "E_by_seed", "E", "diff_from_lowest", "paired_se",
            "stopped", "P10", "T10", "E_direct", "P10_direct", "T10_direct", "switches"]
    if a.markdown:
        print("| " + " | ".join(cols) + " |")
        print("|" + "---|" * len(cols))
        for _, row in r.iterrows():
            cells = [f"{row[c]:.3g}" if isinstance(row[c], float) else str(row[c]) for c in cols]
            print("| " + " | ".join(cells) + " |")
    else:
        with pd.option_context("display.width", 250, "display.max_colwidth", 90):
            print(r[cols].to_string(index=False, float_format=lambda x: f"{x:.3g}"))
    inc = t[~t.complete]
    if len(inc):
        print(f"\n{len(inc)} incomplete settings (not all of seeds {list(SEEDS)} for both maps; "
              "the rule cannot weigh them):")
        for _, row in inc.iterrows():
            print(f"  {row.phases}: {row.setting}  indirect seeds {row.seeds}, mean E {row.E:.3g} mm")
    return 0


if __name__ == "__main__":
    sys.exit(main())
