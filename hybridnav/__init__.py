"""hybridnav: Low, Leow & Ang's hybrid mobile-robot architecture (AAMAS 2002), reproduced.

The layers, bottom up (an import only ever points down; tests/test_layers.py holds it):

- ``core``: kinematics, the robot and world files, config loading, errors, provenance;
- ``sim`` (the only package that imports PyBullet), ``control`` (EKM, avoidance, fusion,
  baselines; pure numpy) and ``planning`` (cell decomposition, checkpoints);
- ``architecture``: the modules of Fig. 1 at their own rates, fused into one motor state;
- ``recording`` (MCAP logs) and ``analysis`` (metrics, intervals, aggregate, check, report);
- ``experiments``: the paper's protocols, the scenarios, the baselines and sweeps, composed
  from the configs above;
- ``figures`` (one module per figure) and ``commands`` (one module per CLI command), run by
  ``cli``.
"""

__version__ = "0.1.0"
