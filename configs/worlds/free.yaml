# Obstacle-free plane for training and the 50-target test (§3.1 of the paper).
# World format: see README "World format".
name: free
bounds: [-10.0, -10.0, 10.0, 10.0]   # [m] xmin, ymin, xmax, ymax: far beyond any target
start: {xy: [0.0, 0.0], heading_deg: 0.0}
time_limit_s: 1000000000.0                 # [s] training runs set their own length
