# A held-out report set of the tuning study (sweeps/tune_study.py, tune_narrow_gaps.yaml):
# clutter scenarios of seed 12 (the spec trains on seed 10 and validates on seed 11), the
# tune spec's robot and static settings.
scenarios:
  - generator: clutter
    count: 48
    seed: 12
pipelines: [gap]
robot: {radius_m: 0.25}
static:
  samples: 1025
  max_steps: 600
