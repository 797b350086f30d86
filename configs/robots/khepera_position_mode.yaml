# Khepera I in POSITION MODE: a study robot (DESIGN.md §10, benchmarks/studies/motor_sensitivity/sensitivity_motor.sh).
# Khepera I, simulated. Every key: unit and source. See DESIGN.md §3 and README "Robot format".
name: khepera_position_mode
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
# STUDY ROBOT, never the default: the Khepera BIOS's position-mode profile ("J": max 20,
# acc 64) applied to speed commands, as the first robot file of this project did. Every
# other key is khepera.yaml's (tests hold it so).
motor_response: accel_limit  # the trapezoidal ramp of the position controller
motor_time_constant_s: 0.03  # [s] unused by accel_limit (khepera.yaml's value)
accel_limit_m_s2: 0.2      # [m/s^2] Khepera "J" default "Acc 64": 64 × 3.125 mm/s² = 0.2 m/s²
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
# Braitenberg type-3C avoidance (Eq. 9): the same Z as configs/robots/khepera.yaml, where
# its shape (front crossed negative, rear crossed positive, the rest small positive) and
# its choice on validation variants are written down.
avoidance_Z:
  #  90   45    10   -10   -45  -90  rear-R rear-L   (sensor directions, deg)
  - [4,   4,    4, -160, -120,  4,  280,    4]    # left motor
  - [4, -120, -160,   4,    4,  4,    4,  280]    # right motor
wheels:                    # only for dynamics: wheels
  lateral_friction: 1.0    # [-] wheel-floor Coulomb friction (rubber on wood, typical)
  caster_friction: 0.0     # [-] the two ball casters slide freely
  max_wheel_torque_Nm: 0.05  # [N m] motor torque bound for velocity control
