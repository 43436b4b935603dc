# The paper's clutter experiment with three objects: every ordered triple of
# distinct objects at (0.25, 0.75), (-0.2, 0.55) and (0, 0.6), 10 repetitions.
name: clutter-3
description: all 60 ordered triples at (0.25, 0.75), (-0.2, 0.55) and (0, 0.6)
tree: clear_table
reps: 10
permutations:
  objects: [can, block, windex, mustard, bleach]
  positions: [[0.25, 0.75], [-0.2, 0.55], [0.0, 0.6]]
