# A hand-written test world (issue 21): three rooms in a row joined by NARROW doorways
# (85 mm between the wall ends, the robot is 55 mm across) at opposite ends of their
# walls, so the route zigzags, and a fin wall in the middle room whose END stands near
# the path from one doorway to the next. Nothing the planner does not know: this world
# tests doorways and wall ends. Units: m, s, degrees (format: docs/formats.md).
# Run:  hybridnav scenario custom --world tests/worlds/zigzag.yaml --baseline proportional \
#           --variants 20 --out DIR
name: zigzag
bounds: [-0.45, -0.3, 0.45, 0.3]
walls:
  - {name: south, from: [-0.45, -0.3], to: [0.45, -0.3]}
  - {name: north, from: [-0.45, 0.3], to: [0.45, 0.3]}
  - {name: west, from: [-0.45, -0.3], to: [-0.45, 0.3]}
  - {name: east, from: [0.45, -0.3], to: [0.45, 0.3]}
  # west | middle: an 85 mm doorway near the north wall (centre lines 95 mm apart, less
  # the 5 mm by which each wall end extends)
  - {name: p1_s, from: [-0.15, -0.3], to: [-0.15, 0.12]}
  - {name: p1_n, from: [-0.15, 0.215], to: [-0.15, 0.3]}
  # middle | east: an 85 mm doorway near the south wall
  - {name: p2_n, from: [0.15, 0.3], to: [0.15, -0.12]}
  - {name: p2_s, from: [0.15, -0.215], to: [0.15, -0.3]}
  # a fin from the north wall whose end stands 20 cm into the middle room, beside the
  # diagonal from the first doorway to the second
  - {name: fin, from: [0.03, 0.3], to: [0.03, 0.1]}
start: {xy: [-0.35, -0.2], heading_deg: 90.0}
goal: [0.35, 0.2]
time_limit_s: 120.0
