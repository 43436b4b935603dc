# The paper's position experiment: the can on a 16 x 16 grid, 4 cm apart,
# x -0.30..0.30 m and y 0.30..0.90 m (robot base frame), 5 repetitions.
name: position-grid
description: the can on the 16 x 16 grid (x -0.30..0.30, y 0.30..0.90, 4 cm)
tree: clear_table
reps: 5
grid:
  object: can
  x: [-0.30, 0.30, 0.04]
  y: [0.30, 0.90, 0.04]
  yaw_deg: [0]
  label: "{object} @ ({x:+.2f}, {y:.2f})"
