# The paper's shape experiment: each object at (0, 0.6), turned by 90, 45, 0,
# -45 and -90 degrees about the vertical (the can, round, once), 10 repetitions.
name: shapes
description: 5 objects at (0, 0.6), rotations 90, 45, 0, -45, -90 deg (the can once)
tree: clear_table
reps: 10
grid:
  - object: can
    x: 0.0
    y: 0.6
    yaw_deg: [0]
    label: "{object} {yaw}"
  - object: [block, windex, mustard, bleach]
    x: 0.0
    y: 0.6
    yaw_deg: [90, 45, 0, -45, -90]
    label: "{object} {yaw}"
