# Heldout scenes: 20 single objects drawn with seed 2027 by
# `python campaigns/make_heldout.py --seed 2027 --n 20 --name heldout`; never used for tuning.
name: heldout
description: 20 random single-object scenes (seed 2027), held out from tuning
tree: clear_table_plus
reps: 1
scenes:
  - {name: 'heldout 01 mustard', objects: [{type: mustard, xy: [-0.068, 0.350], yaw_deg: -0}]}
  - {name: 'heldout 02 can', objects: [{type: can, xy: [-0.031, 0.723], yaw_deg: -36}]}
  - {name: 'heldout 03 can', objects: [{type: can, xy: [0.037, 0.354], yaw_deg: -88}]}
  - {name: 'heldout 04 mustard', objects: [{type: mustard, xy: [-0.071, 0.838], yaw_deg: -85}]}
  - {name: 'heldout 05 bleach', objects: [{type: bleach, xy: [0.147, 0.734], yaw_deg: -57}]}
  - {name: 'heldout 06 bleach', objects: [{type: bleach, xy: [0.052, 0.730], yaw_deg: 74}]}
  - {name: 'heldout 07 windex', objects: [{type: windex, xy: [-0.239, 0.882], yaw_deg: 53}]}
  - {name: 'heldout 08 can', objects: [{type: can, xy: [-0.085, 0.381], yaw_deg: 26}]}
  - {name: 'heldout 09 bleach', objects: [{type: bleach, xy: [-0.175, 0.736], yaw_deg: -57}]}
  - {name: 'heldout 10 bleach', objects: [{type: bleach, xy: [0.134, 0.384], yaw_deg: 88}]}
  - {name: 'heldout 11 bleach', objects: [{type: bleach, xy: [-0.085, 0.685], yaw_deg: 22}]}
  - {name: 'heldout 12 can', objects: [{type: can, xy: [-0.198, 0.360], yaw_deg: -35}]}
  - {name: 'heldout 13 bleach', objects: [{type: bleach, xy: [0.142, 0.505], yaw_deg: 33}]}
  - {name: 'heldout 14 block', objects: [{type: block, xy: [0.284, 0.715], yaw_deg: -26}]}
  - {name: 'heldout 15 block', objects: [{type: block, xy: [0.234, 0.583], yaw_deg: 14}]}
  - {name: 'heldout 16 mustard', objects: [{type: mustard, xy: [-0.129, 0.702], yaw_deg: -53}]}
  - {name: 'heldout 17 bleach', objects: [{type: bleach, xy: [0.268, 0.741], yaw_deg: -60}]}
  - {name: 'heldout 18 mustard', objects: [{type: mustard, xy: [-0.206, 0.833], yaw_deg: 26}]}
  - {name: 'heldout 19 can', objects: [{type: can, xy: [0.213, 0.641], yaw_deg: -16}]}
  - {name: 'heldout 20 can', objects: [{type: can, xy: [0.191, 0.609], yaw_deg: 45}]}
