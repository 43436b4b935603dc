# Tuning scenes: 30 single objects drawn with seed 7 by
# `python campaigns/make_heldout.py --seed 7 --n 30 --name tuning`; the plus tree is tuned on these.
name: tuning
description: 30 random single-object scenes (seed 7), for tuning
tree: clear_table_plus
reps: 1
scenes:
  - {name: 'tuning 01 bleach', objects: [{type: bleach, xy: [0.238, 0.765], yaw_deg: -49}]}
  - {name: 'tuning 02 mustard', objects: [{type: mustard, xy: [-0.120, 0.824], yaw_deg: -89}]}
  - {name: 'tuning 03 windex', objects: [{type: windex, xy: [0.178, 0.581], yaw_deg: -35}]}
  - {name: 'tuning 04 bleach', objects: [{type: bleach, xy: [-0.133, 0.453], yaw_deg: -10}]}
  - {name: 'tuning 05 windex', objects: [{type: windex, xy: [0.032, 0.897], yaw_deg: 53}]}
  - {name: 'tuning 06 windex', objects: [{type: windex, xy: [0.073, 0.893], yaw_deg: -51}]}
  - {name: 'tuning 07 bleach', objects: [{type: bleach, xy: [0.068, 0.326], yaw_deg: -84}]}
  - {name: 'tuning 08 can', objects: [{type: can, xy: [0.009, 0.580], yaw_deg: 75}]}
  - {name: 'tuning 09 bleach', objects: [{type: bleach, xy: [0.008, 0.598], yaw_deg: -45}]}
  - {name: 'tuning 10 mustard', objects: [{type: mustard, xy: [-0.293, 0.415], yaw_deg: 35}]}
  - {name: 'tuning 11 bleach', objects: [{type: bleach, xy: [-0.078, 0.302], yaw_deg: 59}]}
  - {name: 'tuning 12 block', objects: [{type: block, xy: [-0.207, 0.461], yaw_deg: 68}]}
  - {name: 'tuning 13 can', objects: [{type: can, xy: [0.208, 0.684], yaw_deg: 44}]}
  - {name: 'tuning 14 windex', objects: [{type: windex, xy: [-0.245, 0.625], yaw_deg: 1}]}
  - {name: 'tuning 15 mustard', objects: [{type: mustard, xy: [-0.083, 0.659], yaw_deg: -79}]}
  - {name: 'tuning 16 bleach', objects: [{type: bleach, xy: [-0.067, 0.494], yaw_deg: -63}]}
  - {name: 'tuning 17 block', objects: [{type: block, xy: [-0.072, 0.887], yaw_deg: 16}]}
  - {name: 'tuning 18 bleach', objects: [{type: bleach, xy: [0.063, 0.683], yaw_deg: 32}]}
  - {name: 'tuning 19 bleach', objects: [{type: bleach, xy: [-0.036, 0.444], yaw_deg: -18}]}
  - {name: 'tuning 20 can', objects: [{type: can, xy: [-0.242, 0.881], yaw_deg: -51}]}
  - {name: 'tuning 21 can', objects: [{type: can, xy: [-0.120, 0.824], yaw_deg: 29}]}
  - {name: 'tuning 22 mustard', objects: [{type: mustard, xy: [-0.221, 0.807], yaw_deg: 80}]}
  - {name: 'tuning 23 mustard', objects: [{type: mustard, xy: [0.042, 0.387], yaw_deg: -55}]}
  - {name: 'tuning 24 bleach', objects: [{type: bleach, xy: [0.257, 0.631], yaw_deg: -58}]}
  - {name: 'tuning 25 block', objects: [{type: block, xy: [0.085, 0.642], yaw_deg: -22}]}
  - {name: 'tuning 26 bleach', objects: [{type: bleach, xy: [-0.053, 0.444], yaw_deg: -83}]}
  - {name: 'tuning 27 bleach', objects: [{type: bleach, xy: [-0.019, 0.629], yaw_deg: -32}]}
  - {name: 'tuning 28 bleach', objects: [{type: bleach, xy: [0.151, 0.315], yaw_deg: -23}]}
  - {name: 'tuning 29 bleach', objects: [{type: bleach, xy: [-0.226, 0.880], yaw_deg: 28}]}
  - {name: 'tuning 30 can', objects: [{type: can, xy: [-0.043, 0.614], yaw_deg: 67}]}
