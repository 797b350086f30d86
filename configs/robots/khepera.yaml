# Khepera I, simulated. Every key: unit and source. See DESIGN.md §3 and README "Robot format".
name: khepera
# Dynamics: "planar" (default; a velocity-driven planar base, PyBullet resolves contacts
# and casts the IR rays) or "wheels" (real wheel joints on a floor with friction, slow;
# for checking that the planar model is faithful).
dynamics: planar
physics_dt_s: 0.016        # [s] physics step; 1.024 s = 64 steps, 0.128 s = 8 steps (DESIGN.md §3)
body_radius_m: 0.0275      # [m] Khepera I is 55 mm across (Mondada et al. 1993)
body_height_m: 0.030       # [m] Khepera I base height (Mondada et al. 1993)
mass_kg: 0.07              # [kg] Khepera I weighs about 70 g (K-Team user manual)
reach_radius_m: 0.025      # [m] "the radius of the robot is 25 mm" (the paper, §3.1); used by metrics
axle_length_m: 0.053       # [m] wheel separation (real robot; KiKS simulator)
wheel_radius_m: 0.0078     # [m] (real robot; KiKS simulator)
speed_unit_m_s: 0.008      # [m/s per unit] Khepera protocol: 1 speed unit = 8 mm/s (KiKS uses 8.2)
speed_limit_units: 20      # [units] c* = ±20 units = 0.16 m/s (Khepera simulator "Max 20"; the paper's 0.16 m per step)
# Wheel-speed response (DESIGN.md §10). The paper sends a speed command every 1.024 s: the
# protocol's "D", which sets the targets of the BIOS's speed controller (a PID loop on the
# wheel encoders, speeds in pulses per 10 ms). The trapezoidal profile of "J" (max 20,
# acc 64 = 0.2 m/s²) shapes only the position controller's moves ("C"); it is the study
# robot khepera_position_mode.yaml, never this one.
motor_response: first_order  # speed mode: each wheel follows its command as a first-order lag
motor_time_constant_s: 0.03  # [s] ASSUMPTION (no step response of the Khepera's speed loop is
                           # published): "tens of ms", three of the loop's 10 ms periods. 95 % of a
                           # step in 0.09 s, 9 % of a target-reaching step. Studied: 0, 0.1, 0.3 s and
                           # the position-mode ramp (benchmarks/studies/motor_sensitivity/sensitivity_motor.sh).
motion_noise: 0.1          # [-] each wheel speed × U[1-n, 1+n] (Webots slip noise 0.1; Khepera simulator ±10 %)
motion_noise_per: physics_step  # drawn anew every physics step, as both simulators do per simulation step ("command": held per motor command)
ir:
  # Sensor i faces directions_deg[i] and sits on the body edge at positions_deg[i]
  # (0° = forward, positive = left). Order: left side, front-left 45°, front-left 10°,
  # front-right 10°, front-right 45°, right side, rear-right, rear-left (KiKS, Khepera simulator).
  directions_deg: [90, 45, 10, -10, -45, -90, 180, 180]
  positions_deg: [68, 43, 13, -13, -43, -68, -158, 158]
  range_m: 0.05            # [m] reading falls to 0 at ~5 cm (Khepera simulator, Webots Khepera1)
  max_reading: 1023        # [-] 10-bit reading, 1023 at contact (Khepera simulator)
  response_exponent: 2.0   # [-] reading = max · (1 − x/range)^exponent, x = distance to the hit; a monotone fit of the simulator's lookup table
  noise: 0.1               # [-] reading × U[1-n, 1+n] (Khepera simulator)
  background_max: 6        # [-] reading when nothing is in range: uniform integer 0…6 (Khepera simulator)
  # Each sensor is a cone, not a ray: the SFH 900 emitter/receiver pair sees a wide lobe,
  # which is why the 8 real sensors leave no blind spot at the body's sides. Modelled as a
  # fan of rays (all in the same rayTestBatch); the nearest hit sets the reading.
  rays_per_sensor: 5       # [-]
  aperture_deg: 60         # [deg] full width of the cone (an approximation of the lobe; Webots DistanceSensor "aperture")
# Braitenberg type-3C avoidance, c_o = Z u_o (Eq. 9): rows = (left motor, right motor),
# columns = the 8 sensors above, u_o = max(0, reading - background_max) / (max_reading -
# background_max) in [0, 1] (the dead-band: c_o = 0 in free space), result in speed units.
# One fixed matrix for all situations and both directions of travel (docs/formats.md,
# "Decisions"):
# - front (the paper, Fig. 3): the forward-facing sensors of one side connect to the
#   OPPOSITE motor with large NEGATIVE weights (obstacle front-left -> right motor
#   backward -> the robot backs off and turns right, away);
# - rear (the paper describes only the forward connections; DESIGN.md §11 leaves the rear
#   to decide): the mirror image of the front through the axle. Reflected front to back,
#   a forward-facing sensor becomes a rear-facing one and "backward" becomes "forward", so
#   each rear sensor connects to the OPPOSITE motor with a large POSITIVE weight (obstacle
#   rear-left -> right motor forward -> backward travel is braked and the rear swings
#   right, away). Driving backward, the rear pair is the front of the mirrored vehicle,
#   crossed and inhibitory as the front is when driving forward: still type 3C, one Z,
#   nothing switched on the direction of travel. A side has one rear sensor where it has
#   two front ones (10 and 45 deg), so its weight is theirs together: 160 + 120 = 280
#   (the "side" rule of the search below);
# - every other connection small positive (+4: the paper's "others small positive"),
#   the side sensors (90, -90 deg) included: an added weight pushes the same way whatever
#   the wheels do, so a large one turns the robot away from a side obstacle in one
#   direction of travel and toward it in the other (tried on validation variants: +20 to
#   +120, to one or both motors, all worse; benchmarks/studies/scen2_validation/scen2_validation_results.csv,
#   docs/formats.md "Decisions").
# Controller parameters, not robot specifications. The sizes were chosen on VALIDATION
# variants (variant seed 777, never the DAG's seed 0) of the three scenarios with the
# accurate controllers of issue 21 (proportional, oracle) and of the hand-written worlds of
# tests/worlds/ with the proportional one, with the clearance-aware planner:
# benchmarks/studies/avoidance_weights/choose_z.py -> benchmarks/studies/avoidance_weights/choose_z_rear_results.csv (phase 3), rule: the
# highest lowest success over controllers x runs. Front x1 (the shipped -160, -120, 4x the
# first hand-set -40, -30) with the rear +280: lowest 0.75 (the oracle's static obstacle),
# mean 0.91; x1 with the rear +160 (the 10-degree sensor's alone): 0.35; x1.5: 0.55-0.60;
# x2 (phase 2) holds the robot off the 85 mm doorways of tests/worlds/zigzag.yaml (0.05);
# the rear +4 of the paper read literally: 0.00-0.30 (phases 1-2). The first search (front
# scale for EKM maps of seeds 13-14 with the planner of the time) is
# benchmarks/studies/avoidance_weights/choose_z_results.csv.
avoidance_Z:
  #  90   45    10   -10   -45  -90  rear-R rear-L   (sensor directions, deg)
  - [4,   4,    4, -160, -120,  4,  280,    4]    # left motor
  - [4, -120, -160,   4,    4,  4,    4,  280]    # right motor
wheels:                    # only for dynamics: wheels
  lateral_friction: 1.0    # [-] wheel-floor Coulomb friction (rubber on wood, typical)
  caster_friction: 0.0     # [-] the two ball casters slide freely
  max_wheel_torque_Nm: 0.05  # [N m] motor torque bound for velocity control
