# The DWA's sample count and prediction horizon against success and time: the gap pipeline
# on 50 generated narrow-gap scenarios of seed 3 and 30 cluttered worlds of seed 3; one
# compile per (samples, horizon) point.
scenarios:
  - generator: narrow_gaps
    count: 50
    seed: 3
  - generator: clutter
    count: 30
    seed: 3
pipelines: [gap]
static:
  samples: [257, 1025, 4097]
  horizon_s: [0.8, 1.0, 2.0]
  max_steps: 1000
