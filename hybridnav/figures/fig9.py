"""Fig. 9: the robot in the three-room world, scenario ``changed_environment`` (§3.2), drawn to scale.

See :mod:`hybridnav.figures.scenario_plot` for what is drawn and read.
"""

from hybridnav.figures import scenario_plot

N = 9
SCENARIO = scenario_plot.SCENARIO_OF_FIGURE[N]
inputs, make, main = scenario_plot.figure_api(N, __doc__)

if __name__ == "__main__":
    raise SystemExit(main())
