# The DWA's gap weight (the paper's eta, Eq 10-11) against success, motion time and
# clearance: the gap pipeline with its other weights at their defaults, on 100 generated
# narrow-gap scenarios of seed 3 (not the choosing set, seed 1, nor the report set, seed 2)
# and 50 BARN-style cluttered worlds of seed 3.
scenarios:
  - generator: narrow_gaps
    count: 100
    seed: 3
  - generator: clutter
    count: 50
    seed: 3
pipelines: [gap]
weights:
  gap: [0.0, 0.1, 0.25, 0.5, 1.0, 2.0]
static:
  samples: 4097
  max_steps: 1000
