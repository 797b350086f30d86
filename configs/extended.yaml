# EKM+ (issue 27): configs/paper.yaml with the EKM+ keys that the rule of
# benchmarks/studies/ekm_plus/README.md picked on the validation targets (seeds 10-14).
# Phase 5's pick: among the settings with mean E <= 2 mm and >= 95 % stopped, the lowest
# T(10 mm), a tie within one paired SE going to fewer extensions: rls + a stop tolerance of
# 2 mm + far steps scaled to the motor limit + exploration noise of 4 speed units on c_p
# while training (validation E 1.38 mm, stopped 1.000, P(10 mm) 1.000, T(10 mm) 9.28,
# farthest end 9 mm; benchmarks/studies/ekm_plus/results.csv). The noise is what lets the
# far-step rows stop and reach: without it the same keys gave E 4.16 mm at 0.83 stopped
# (phase 1); phase 2's pick (rls + offset + tolerance + floor, no noise) had E 2.21 mm,
# T 11.2 and a far end of 184 mm. Phase 6 (an avoidance gain for EKM+'s speeds, on the
# scenarios' validation variants of the validation maps): architecture.avoidance_gain 1.5.
# Every other key is the paper config's. The same values serve both maps; the direct map
# uses those that apply to it (output_rule, stop_tolerance_m and the exploration noise; the
# others are indirect only). `snakemake -j2` runs it beside the faithful run (results/extended/).
# The experiment of the paper (§3.1-3.2). Paths are relative to this file.
# Every key is validated (hybridnav/experiments/config.py); `snakemake -j2` reads this too.
robot: robots/khepera.yaml
train_world: worlds/free.yaml
scenario_world: worlds/three_rooms.yaml
methods: [indirect, direct]
seeds: [0, 1, 2, 3, 4]          # five training trials per method (§3.1)
scenarios: [static_obstacle, moving_obstacle, changed_environment]
scenario_methods: [indirect, direct]
scenario_variants: 20           # seeded variants per scenario for the robustness check

architecture:
  target_reaching_period_s: 1.024   # [s] §3.1
  avoidance_period_s: 0.128         # [s] §3.2
  planner_delay_s: 0.256            # [s] from a world-model change to the new checkpoints
  planner_period_s: 0.0             # [s] 0: plan only at the start and on changes
  beta: 0.8                         # Eq. 10 weight of target reaching. c_p is realisable up
                                    # to c* / beta (Eq. 5), so beta c_p can reach the motor limit.
  use_planner: true
  checkpoint_reach_m: 0.005         # [m] §3.2
  avoidance_gain: 1.5               # EKM+ phase 6, not in the paper: c_o x 1.5 before fusion, for EKM+'s
                                    # speeds (validation variants: lowest scenario 0.47 -> 0.69; 1 in paper.yaml)

# EKM hyper-parameters: not in the paper; the same for both methods. Chosen by the
# recorded search in benchmarks/studies/ekm_search/tune_ekm.py on the validation targets (seed below),
# never on the test targets; result table in benchmarks/studies/ekm_search/tune_ekm_results.csv.
ekm:
  rows: 15                  # 15 x 15 neurons (§3.1)
  cols: 15
  d_init_max_m: 0.1         # [m] initial d grid over [0, 0.1]: inside what one 1.024 s step can
                            # reach at most bearings (0.16 m straight ahead or back, ~0.08 m at
                            # ±pi/2); a grid to 0.16 m leaves 52 neurons no move ever selects, which
                            # win far targets at side bearings and spin the robot (phase H); this
                            # grid leaves 12 (tests/test_ekm.py; docs/findings.md item 3a)
  alpha_scale_rad: 1.0      # [rad] input scaling of the linear model M (Eq. 1 sees alpha / this).
                            # Eq. 8 moves M's bearing column in proportion to it: with pi the turn
                            # was not learned (benchmarks/studies/ideal_map/ideal_map_results.md §4); phase Q
  d_scale_m: 0.16           # [m] (phase K: 0.08 and 0.05 stop less often: worse)
  gamma_alpha: 1.0          # [1/rad^2] Eq. 3
  gamma_d: 100.0            # [1/m^2] Eq. 3 (search: 100 beat 400 on validation E and T)
  a_set: count              # Eq. 4: A(alpha) = the a_set_k neurons nearest in angle (DESIGN.md
  a_set_k: 8                # §10; phase H: better than "within 0.05 rad", which holds 1-2
  alpha_tolerance_rad: 0.05 # neurons where the map is sparse); tolerance used only by "tolerance"
  eta_start: 0.1            # learning rate, exponential decay to eta_end over schedule_steps;
  eta_end: 0.03             # (phases C-D; 0.03: phase Q, benchmarks/studies/ekm_search/tune_ekm_results.md)
  sigma_start: 0.7          # Gaussian neighbourhood width [lattice units], same decay;
                            # wider starts collapse every d_i to small moves (DESIGN.md §9;
  sigma_end: 0.3            # phase J: sigma_start 2 leaves the direct map at d_max 4 mm)
  schedule_steps: 100000
  neighbourhood_cutoff: 0.001
  init_output_dist: normal  # every entry of M_i (or c_i) ~ N(0, init_output_std^2) from the seed.
  init_output_std: 10.0     # [speed units] The selection rule (benchmarks/studies/ekm_search/tune_ekm_results.md, "The
                            # selection rule"): the lowest mean validation E of the indirect map
                            # over seeds 10-14. With this draw and zero steps executed (phase N,
                            # 4.66 mm), then alpha_scale_rad 1 and eta_end 0.03 (phase Q, 2.81 mm).
                            # Uniform +-25 (= c*/beta, configs/study_uniform_init.yaml) tied phase
                            # N's row; N(0, 5^2) with zero steps replaced (configs/study_small_init.yaml,
                            # the orderings' condition) is 2.9 mm worse than it
  init_output_max: 25.0     # [speed units] used by init_output_dist: uniform only
  learn_alpha_min_d_m: 0.0  # [m] moves shorter than this leave alpha_i unchanged
  # ---- EKM+ (README "Decisions", EKM+; hybridnav/control/ekm.py EKMConfig)
  output_rule: rls          # each M_i (c_i) the exact minimiser of Eq. 7 over its samples, weighted
                            # by G(k, i): recursive least squares instead of Eq. 8's gradient step
  rls_forgetting: 0.99      # per update, older samples discounted by 1 - (1 - this) G(k, i)
  rls_p0: 10.0              # P_i at the start (x identity): a weak prior on the initial M_i
  output_offset: false      # indirect: c = M_i u + b_i (the local linear map): not picked (phase 5;
                            # phase 2's pick had it)
  stop_tolerance_m: 0.002   # [m] c_p = 0 once the target is nearer than this (a goal checker)
  min_command_units: 0.0    # no stop far from the target (a command that would round to the stop
                            # scaled up to 1.25 units): not picked (phase 5; a tie, one extension more)
  far_scale: true           # an unrealisable M_k u_p scaled uniformly to c* (wheel ratio, hence the
                            # arc, kept) instead of Eq. 5's fallback M_k w_k: far steps at the motor limit
  stop_row: false           # the structural stop (row 0 pinned at d = 0, zero output): not picked
  far_clamp: false          # far targets seen at the winner's d_k: not picked

training:
  steps: 100000             # target-reaching steps of 1.024 s (§3.1)
  snapshot_every: 10000     # a frozen map is tested every 10,000 steps (§3.1)
  region: [-0.5, -0.5, 0.5, 0.5]  # [m] used when checkpoints: region
  # Training checkpoints drawn around the robot (bearing uniform, distance uniform in
  # around_distance_m from where the robot is): a map that drives off cannot run away
  # from its training data (search phase D: no seed diverged, "region" let some run off).
  checkpoints: around_robot
  around_distance_m: [0.0, 0.5]   # [m]
  step_cap: 30              # steps before an unreached training checkpoint is replaced
  exploration_noise_units: 4.0    # EKM+ (phase 4), not in the paper: N(0, s^2) [speed units]
                            # added to c_p while training, so that some moves go to the side
                            # bearings, which the map's own moves seldom do (0.1-0.5 % without it)
  attributable_within_units: 0.0  # not in the paper, which trains at every step: > 0 skips
                            # the moves whose wheels started further than this [speed
                            # units] from their command (coasting, reversing). Off; search
                            # phase E in benchmarks/studies/ekm_search/tune_ekm_results.md has it on.
  zero_step: execute        # a step whose command rounds to zero is carried out and trained, as
                            # the paper trains "at each time step after the robot had made a move";
                            # "next_checkpoint" (the next checkpoint's command replaces it at once,
                            # so no map ever learns to stop) is a switch the paper does not describe
  checkpoint_reach_m: 0.0   # [m] 0: a training checkpoint ends on a zero command or the step cap
  log_every: 2              # MCAP: log every n-th target-reaching step (0: no log). 2: the
                            # /tf and /controller of every other step (every 2.048 s), all
                            # /log events; ~9 MB per 100,000 steps (1: 18 MB; no result
                            # changes either way). docs/foxglove.md, Cost

test:                       # the fixed test (§3.1): the same 50 targets for every run
  seed: 20020715
  n_targets: 50
  region: [-0.5, -0.5, 0.5, 0.5]  # [m] test targets uniform in this square (a 1 m arena)
  step_cap: 60              # steps before a target counts as "not stopped"

validation:                 # for hyper-parameter search only; never the test targets
  seed: 777
  n_targets: 50
  region: [-0.5, -0.5, 0.5, 0.5]
  step_cap: 60

holdout:                    # a third target set of the same region, its own seed: the DAG tests
  seed: 4711                # every final map on it too, to check the test's numbers; it chooses
  n_targets: 50             # nothing
  region: [-0.5, -0.5, 0.5, 0.5]
  step_cap: 60

epsilons_m: [0.002, 0.003, 0.005, 0.0075, 0.01, 0.015, 0.02, 0.025, 0.03, 0.04, 0.05]
