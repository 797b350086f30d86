# A hand-written test world (issue 21): a loop of two corridors around a walled island.
# Each corridor has a gate (a door across it, between a short post on the outer wall and
# the island). The south gate is open at the start and closes at t = 3.5 s, while the robot
# heads for it; the north gate is closed at the start and opens at t = 2 s. The world
# model tells the planner of each change, which replans: the robot turns back and takes
# the north corridor. Units: m, s, degrees (format: docs/formats.md).
# Run:  hybridnav scenario custom --world tests/worlds/gates.yaml --baseline proportional \
#           --variants 20 --out DIR
name: gates
bounds: [-0.45, -0.24, 0.45, 0.24]
walls:
  - {name: south, from: [-0.45, -0.24], to: [0.45, -0.24]}
  - {name: north, from: [-0.45, 0.24], to: [0.45, 0.24]}
  - {name: west, from: [-0.45, -0.24], to: [-0.45, 0.24]}
  - {name: east, from: [0.45, -0.24], to: [0.45, 0.24]}
  # the island in the middle: x in [-0.2, 0.2], y in [-0.06, 0.06]
  - {name: island_s, from: [-0.2, -0.06], to: [0.2, -0.06]}
  - {name: island_n, from: [-0.2, 0.06], to: [0.2, 0.06]}
  - {name: island_w, from: [-0.2, -0.06], to: [-0.2, 0.06]}
  - {name: island_e, from: [0.2, -0.06], to: [0.2, 0.06]}
  # the gate posts on the outer walls (the gates fill the gaps from them to the island)
  - {name: post_s, from: [0.0, -0.24], to: [0.0, -0.22]}
  - {name: post_n, from: [0.0, 0.24], to: [0.0, 0.22]}
doors:
  - {name: south_gate, wall: post_s, from: [0.0, -0.22], to: [0.0, -0.06], open: true, toggle_at_s: 3.5}
  - {name: north_gate, wall: post_n, from: [0.0, 0.22], to: [0.0, 0.06], open: false, toggle_at_s: 2.0}
start: {xy: [-0.36, -0.15], heading_deg: 0.0}
goal: [0.36, -0.15]
time_limit_s: 120.0
