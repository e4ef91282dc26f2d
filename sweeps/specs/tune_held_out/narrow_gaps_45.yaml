# A held-out report set of the tuning study (sweeps/tune_study.py, tune_narrow_gaps.yaml):
# larger narrow-gap maps than the spec trains on (45 x 45 cells, 3-6 walls), seed 12, with
# a step budget for their longer paths.
scenarios:
  - generator: narrow_gaps
    count: 32
    seed: 12
    size: [45, 45]
    params: {walls: [3, 6]}
pipelines: [gap]
robot: {radius_m: 0.25}
static:
  samples: 1025
  max_steps: 1000
