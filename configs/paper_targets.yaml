# The paper's quantitative claims (Low, Leow & Ang, AAMAS 2002, §3.1) and the bands the
# reproduction must land in. NEVER widen a band. A band becomes `strict: true` (failing
# `hybridnav check`'s exit) as soon as the reproduction meets it, and never goes back.
#
# Each band measures one number from results/aggregate/metrics.json, named by dotted key
# (method.key) and combined by `measure`:
#   value:      a                      ratio: a / b
#   diff:       a - b                  rel_change: |a - b| / b
# and checks it against `min` / `max` (inclusive) and `gt` (exclusive). `paper` is the
# paper's value of the same measured quantity (null if the paper gives none).
bands:
  - name: E_final_indirect
    claim: "E after 100k steps, indirect: 3 mm"
    measure: value
    of: [indirect.E_final_m]
    paper: 0.003
    max: 0.0045
    strict: false
  - name: E_final_direct
    claim: "E after 100k steps, direct: 8 mm"
    measure: value
    of: [direct.E_final_m]
    paper: 0.008
    min: 0.005
    max: 0.012
    strict: false
  - name: E_final_ratio
    claim: "E after training, direct / indirect (paper 8 mm / 3 mm)"
    measure: ratio
    of: [direct.E_final_m, indirect.E_final_m]
    paper: 2.6667
    min: 1.8
    strict: true
  - name: E_stabilised_indirect
    claim: "E stabilised by 50k steps, indirect: |E(50k) - E(100k)| <= 0.3 E(100k)"
    measure: rel_change
    of: [indirect.E_50k_m, indirect.E_final_m]
    paper: null
    max: 0.3
    strict: true
  - name: E_stabilised_direct
    claim: "E stabilised by 50k steps, direct: |E(50k) - E(100k)| <= 0.3 E(100k)"
    measure: rel_change
    of: [direct.E_50k_m, direct.E_final_m]
    paper: null
    max: 0.3
    strict: false
  - name: P_10mm_indirect
    claim: "P(10 mm) after training, indirect >= 0.9"
    measure: value
    of: [indirect.P_10mm]
    paper: null
    min: 0.9
    strict: false
  - name: P_10mm_indirect_gt_direct
    claim: "P(10 mm) after training, indirect greater than direct"
    measure: diff
    of: [indirect.P_10mm, direct.P_10mm]
    paper: null
    gt: 0.0
    strict: true
  - name: T_10mm_indirect
    claim: "T(10 mm) after training, indirect: about 9 steps/m"
    measure: value
    of: [indirect.T_10mm]
    paper: 9.0
    min: 6.5
    max: 11.5
    strict: false
  - name: T_10mm_direct
    claim: "T(10 mm) after training, direct: about 17.5 steps/m"
    measure: value
    of: [direct.T_10mm]
    paper: 17.5
    min: 13.0
    max: 22.0
    strict: false
  - name: T_10mm_ratio
    claim: "T(10 mm) after training, direct / indirect (paper 17.5 / 9)"
    measure: ratio
    of: [direct.T_10mm, indirect.T_10mm]
    paper: 1.9444
    min: 1.4
    strict: true
  - name: d_max_indirect_gt_direct
    claim: "Fig. 6: the largest d_i is larger for indirect than direct (0.16 m vs 0.11 m)"
    measure: diff
    of: [indirect.d_max_m, direct.d_max_m]
    paper: 0.05
    gt: 0.0
    strict: true              # met by the speed-mode run (0.143 vs 0.100 m): the d grid to 0.1 m

# The paper's qualitative claims (hybridnav/analysis/check.py, claim_checks). A claim is strict
# (fails `hybridnav check`'s exit) unless listed here with strict: false. Same ratchet as
# the bands: set strict: true as soon as the reproduction meets a claim, never back.
# The scenario claims are not yet met (see results/reference/REPORT.md); the ordering
# claims were met by the first full run and are strict.
claims:
  E_indirect_lt_direct: {strict: true}
  P_10mm_indirect_ge_direct: {strict: true}
  T_10mm_indirect_lt_direct: {strict: true}
  scenario_static_obstacle_indirect_succeeds: {strict: false, note: "not yet met"}
  scenario_moving_obstacle_indirect_succeeds: {strict: false, note: "not yet met"}
  scenario_changed_environment_indirect_succeeds: {strict: false, note: "not yet met"}
