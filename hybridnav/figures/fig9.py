"""Fig. 9: the robot in the three-room world, scenario ``changed_environment`` (§3.2), drawn to scale.

See :mod:`hybridnav.figures.scenario_plot` for what is drawn and read.
"""

from __future__ import annotations

from pathlib import Path

from hybridnav.figures import scenario_plot

N = 9
SCENARIO = scenario_plot.SCENARIO_OF_FIGURE[N]


def inputs(scenarios: str | Path, method: str = "indirect") -> list[Path]:
    return scenario_plot.inputs(scenarios, method, SCENARIO)


def make(cfg, scenarios: str | Path, out_dir: str | Path, method: str = "indirect",
         overlay: str | None = "direct") -> dict:
    """Draw Fig. 9 from the ``method`` run in ``scenarios``; returns fig9.json's numbers."""
    return scenario_plot.make(N, cfg, scenarios, out_dir, method, overlay)


def main(argv=None) -> int:
    return scenario_plot.main_for(N, __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    raise SystemExit(main())
