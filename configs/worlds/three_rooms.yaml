# The three-room world of Figs. 7-9: 1 m × 0.5 m, three rooms, one doorway from the left
# room into the middle room, two doorways from the middle room into the right room.
# Start in the left room, goal in the right room. Optional elements (optional: true) exist
# only when a scenario lists them in `enable` (see hybridnav/experiments/scenarios.py).
# World format: see README "World format". Units: m, s, degrees.
name: three_rooms
bounds: [-0.5, -0.25, 0.5, 0.25]
wall_height_m: 0.05
walls:
  - {name: south, from: [-0.5, -0.25], to: [0.5, -0.25], thickness_m: 0.01}
  - {name: north, from: [-0.5, 0.25], to: [0.5, 0.25], thickness_m: 0.01}
  - {name: west, from: [-0.5, -0.25], to: [-0.5, 0.25], thickness_m: 0.01}
  - {name: east, from: [0.5, -0.25], to: [0.5, 0.25], thickness_m: 0.01}
  # left | middle: one doorway, y in [-0.06, 0.06]
  - {name: left_mid_s, from: [-0.17, -0.25], to: [-0.17, -0.06], thickness_m: 0.01}
  - {name: left_mid_n, from: [-0.17, 0.06], to: [-0.17, 0.25], thickness_m: 0.01}
  # middle | right: lower doorway y in [-0.17, -0.05], upper doorway y in [0.05, 0.17]
  - {name: mid_right_s, from: [0.17, -0.25], to: [0.17, -0.17], thickness_m: 0.01}
  - {name: mid_right_c, from: [0.17, -0.05], to: [0.17, 0.05], thickness_m: 0.01}
  - {name: mid_right_n, from: [0.17, 0.17], to: [0.17, 0.25], thickness_m: 0.01}
boxes:
  # Fig. 7: an unforeseen static obstacle between the first and the second checkpoint.
  - {name: static_box, center: [0.0, -0.055], size: [0.04, 0.04], known_to_planner: false, optional: true}
doors:
  # Fig. 9: the lower doorway closes once the robot has passed the left doorway (so while it
  # heads for the lower doorway); the world model tells the planner, which replans. The
  # planner keeps checkpoints where avoidance falls silent (hybridnav/planning/checkpoints.py),
  # so each of these 110 mm doorways gets a checkpoint before it (0) and after it (1) on
  # its centre line: "after checkpoint 1" is the paper's "after the first checkpoint".
  - {name: lower_door, wall: mid_right_s, from: [0.17, -0.17], to: [0.17, -0.05], thickness_m: 0.01,
     open: true, toggle_after_checkpoint: 1, optional: true}
moving_obstacles:
  # Fig. 8: a second Khepera driving an anticlockwise circle in the middle room.
  - {name: circler, center: [0.0, -0.02], radius_m: 0.08, speed_m_s: 0.03, direction: ccw,
     phase_deg: 90.0, optional: true}
start: {xy: [-0.36, -0.12], heading_deg: 0.0}
goal: [0.36, -0.04]
time_limit_s: 120.0    # [s] simulated time limit of a scenario run
