# A hand-written test world (issue 21): one long hall with a partition from the south
# wall whose END the route passes, a pillar the planner knows (it plans around it), and
# three obstacles it does NOT know (known_to_planner: false) standing on the straight
# lines between checkpoints, which only obstacle avoidance deals with.
# Units: m, s, degrees (format: docs/formats.md).
# Run:  hybridnav scenario custom --world tests/worlds/hall_obstacles.yaml \
#           --baseline proportional --variants 20 --out DIR
name: hall_obstacles
bounds: [-0.5, -0.25, 0.5, 0.25]
walls:
  - {name: south, from: [-0.5, -0.25], to: [0.5, -0.25]}
  - {name: north, from: [-0.5, 0.25], to: [0.5, 0.25]}
  - {name: west, from: [-0.5, -0.25], to: [-0.5, 0.25]}
  - {name: east, from: [0.5, -0.25], to: [0.5, 0.25]}
  # a partition from the south wall; its end at y = 0.05 leaves a 19 cm passage
  - {name: partition, from: [0.0, -0.25], to: [0.0, 0.05]}
cylinders:
  - {name: pillar, center: [-0.1, 0.05], radius_m: 0.03, known_to_planner: true}
  - {name: post, center: [0.2, 0.0], radius_m: 0.015, known_to_planner: false}
boxes:
  - {name: crate, center: [-0.3, -0.04], size: [0.04, 0.04], known_to_planner: false}
  - {name: bin, center: [0.32, -0.03], size: [0.03, 0.05], yaw_deg: 30.0, known_to_planner: false}
start: {xy: [-0.42, -0.17], heading_deg: 0.0}
goal: [0.4, -0.15]
time_limit_s: 120.0
