# The can with the faults the paper saw on hardware: pads that drop out for a while,
# more noise, and a biased wrist sensor until it is zeroed.
name: faulty_skin
seed: 3
objects:
  - {type: can, xy: [0.1, 0.7]}
noise: {skin: 0.3, ft: 0.8}
faults:
  pad_dropout: 0.1       # fraction of time each pad reads nothing
  dropout_s: 0.4         # mean length of a dropout (s)
  ft_bias: 5.0           # N, removed by zeroing
detector: {kind: sigma, k: 5, window: 30, threshold: 1.5}
