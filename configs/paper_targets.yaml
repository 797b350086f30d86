# The paper's quantitative claims (Low, Leow & Ang, AAMAS 2002, §3.1) as bands that
# `hybridnav check` and REPORT.md's scorecard test the reproduction against. The bands
# are outcomes, never gates: none of them sets the exit code (hybridnav/analysis/check.py;
# only the regression against results/reference/ and missing metrics do).
# NEVER widen a band: it may be tightened toward the paper's number, never widened.
#
# Each band measures one number from results/aggregate/metrics.json, named by dotted key
# (method.key) and combined by `measure`:
#   value:      a                      ratio: a / b
#   diff:       a - b                  rel_change: |a - b| / b
# and checks it against `min` / `max` (inclusive) and `gt` (exclusive). `paper` is the
# paper's value of the same measured quantity (null if the paper gives none). The
# qualitative claims (indirect beats direct on E, P(10 mm), T(10 mm); the indirect robot
# completes every scenario) are defined beside the check: CLAIMS in hybridnav/analysis/check.py.
bands:
  - name: E_final_indirect
    claim: "E after 100k steps, indirect: 3 mm"
    measure: value
    of: [indirect.E_final_m]
    paper: 0.003
    max: 0.0045
  - name: E_final_direct
    claim: "E after 100k steps, direct: 8 mm"
    measure: value
    of: [direct.E_final_m]
    paper: 0.008
    min: 0.005
    max: 0.012
  - name: E_final_ratio
    claim: "E after training, direct / indirect (paper 8 mm / 3 mm)"
    measure: ratio
    of: [direct.E_final_m, indirect.E_final_m]
    paper: 2.6667
    min: 1.8
  - name: E_stabilised_indirect
    claim: "E stabilised by 50k steps, indirect: |E(50k) - E(100k)| <= 0.3 E(100k)"
    measure: rel_change
    of: [indirect.E_50k_m, indirect.E_final_m]
    paper: null
    max: 0.3
  - name: E_stabilised_direct
    claim: "E stabilised by 50k steps, direct: |E(50k) - E(100k)| <= 0.3 E(100k)"
    measure: rel_change
    of: [direct.E_50k_m, direct.E_final_m]
    paper: null
    max: 0.3
  - name: P_10mm_indirect
    claim: "P(10 mm) after training, indirect >= 0.9"
    measure: value
    of: [indirect.P_10mm]
    paper: null
    min: 0.9
  - name: P_10mm_indirect_gt_direct
    claim: "P(10 mm) after training, indirect greater than direct"
    measure: diff
    of: [indirect.P_10mm, direct.P_10mm]
    paper: null
    gt: 0.0
  - name: T_10mm_indirect
    claim: "T(10 mm) after training, indirect: about 9 steps/m"
    measure: value
    of: [indirect.T_10mm]
    paper: 9.0
    min: 6.5
    max: 11.5
  - name: T_10mm_direct
    claim: "T(10 mm) after training, direct: about 17.5 steps/m"
    measure: value
    of: [direct.T_10mm]
    paper: 17.5
    min: 13.0
    max: 22.0
  - name: T_10mm_ratio
    claim: "T(10 mm) after training, direct / indirect (paper 17.5 / 9)"
    measure: ratio
    of: [direct.T_10mm, indirect.T_10mm]
    paper: 1.9444
    min: 1.4
  - name: d_max_indirect_gt_direct
    claim: "Fig. 6: the largest d_i is larger for indirect than direct (0.16 m vs 0.11 m)"
    measure: diff
    of: [indirect.d_max_m, direct.d_max_m]
    paper: 0.05
    gt: 0.0

