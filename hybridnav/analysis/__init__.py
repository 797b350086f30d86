"""From evaluation tables to the numbers, the check and the report. No simulator.

::

    evaluation tables (hybridnav evaluate: one row per target, per snapshot and seed)
      -> metrics      E, P(eps), T(eps) (Eqs. 11-12) and the navigation metrics
      -> aggregate    tidy CSVs and metrics.json, with intervals over seeds (intervals)
      -> check        the paper's bands and claims, and the regression against the reference
      -> report       REPORT.md (beyond_paper: its baselines and sweeps sections)
      -> compare      every controller (EKMs and baselines) side by side

Each step reads the files the one before wrote, so any of them can be rerun alone.
"""
