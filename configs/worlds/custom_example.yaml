# A hand-written world (not one of the paper's three): two rooms side by side, 0.8 m x
# 0.4 m, joined by two doorways in the dividing wall x = 0. The lower doorway has a door
# that is open at the start and closes at t = 1 s, while the robot heads for it; the
# world model tells the planner, which sends the robot through the upper doorway. A
# pillar (a cylinder the planner knows) stands in the left room.
# Run:  hybridnav scenario custom --world configs/worlds/custom_example.yaml \
#           --model SNAPSHOT --out DIR
# Format: the same as configs/worlds/three_rooms.yaml (hybridnav/core/world.py, WorldConfig).
# Units: m, s, degrees. Walls are centre lines `from` -> `to`, `thickness_m` wide.
name: custom_example
bounds: [-0.4, -0.2, 0.4, 0.2]   # [m] xmin, ymin, xmax, ymax
wall_height_m: 0.05              # [m] tall enough for the IR sensors (at 0.015 m)
walls:
  # the outer box
  - {name: south, from: [-0.4, -0.2], to: [0.4, -0.2], thickness_m: 0.01}
  - {name: north, from: [-0.4, 0.2], to: [0.4, 0.2], thickness_m: 0.01}
  - {name: west, from: [-0.4, -0.2], to: [-0.4, 0.2], thickness_m: 0.01}
  - {name: east, from: [0.4, -0.2], to: [0.4, 0.2], thickness_m: 0.01}
  # the dividing wall: lower doorway y in [-0.15, -0.05], upper doorway y in [0.05, 0.15]
  - {name: divider_s, from: [0.0, -0.2], to: [0.0, -0.15], thickness_m: 0.01}
  - {name: divider_c, from: [0.0, -0.05], to: [0.0, 0.05], thickness_m: 0.01}
  - {name: divider_n, from: [0.0, 0.15], to: [0.0, 0.2], thickness_m: 0.01}
cylinders:
  # a pillar in the left room, known to the planner (it plans around it)
  - {name: pillar, center: [-0.2, 0.1], radius_m: 0.025, known_to_planner: true}
doors:
  # the lower doorway's door: open at t = 0, closes at t = 1 s (toggle_at_s toggles it
  # once; toggle_after_checkpoint: N would instead toggle it when checkpoint N is reached)
  - {name: lower_gate, wall: divider_s, from: [0.0, -0.15], to: [0.0, -0.05], thickness_m: 0.01,
     open: true, toggle_at_s: 1.0}
start: {xy: [-0.3, -0.1], heading_deg: 0.0}   # [m], [deg] from +x, anticlockwise
goal: [0.3, -0.1]                             # [m] the robot must stop here
time_limit_s: 120.0                           # [s] simulated time limit of a run
