# The paper's baseline: the skin tree against the end-effector-only tree on the
# empty table and with the can at (0, 0.6), 5 repetitions. The end-effector-only
# scan of the whole table takes about 1200 s on the real robot (FACTS.md), so
# runs may take 40 minutes of rig time instead of the usual 10.
name: baseline
description: empty table and one object, skin tree vs end-effector-only tree (rig times)
trees:
  - {tree: clear_table, label: skin}
  - {tree: baseline_ee_only, label: end-effector only}
reps: 5
max_time: 2400
scenes:
  - {name: empty, objects: []}
  - name: one object
    objects: [{type: can, xy: [0.0, 0.6]}]
