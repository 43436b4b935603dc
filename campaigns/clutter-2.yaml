# The paper's clutter experiment with two objects: every ordered pair of two
# distinct objects at (0.25, 0.75) and (-0.2, 0.55), 10 repetitions.
name: clutter-2
description: all 20 ordered pairs at (0.25, 0.75) and (-0.2, 0.55)
tree: clear_table
reps: 10
permutations:
  objects: [can, block, windex, mustard, bleach]
  positions: [[0.25, 0.75], [-0.2, 0.55]]
