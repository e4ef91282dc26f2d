# Gradient tuning of the gap pipeline's DWA weights (gapjax tune): trained on generated
# continuous-narrow-gap scenarios and BARN-style clutter fields (seed 10), validated on
# seed 11; the held-out report sets (seed 12, other families, MovingAI maps) are the sweep
# specs of sweeps/specs/tune_held_out/ (run by sweeps/tune_study.py). The weights are tuned
# between 0.02 and 5 on a log scale, from the pipeline's defaults; the soft windows are 10
# steps long, 3 per episode (the last ending where the hard rollout ended), at temperature
# 0.05, small Adam steps (docs/decisions.md, "Tuning by gradients").
train:
  - generator: narrow_gaps
    count: 12
    seed: 10
  - generator: clutter
    count: 12
    seed: 10
validate:
  - generator: narrow_gaps
    count: 6
    seed: 11
  - generator: clutter
    count: 6
    seed: 11
pipelines: [gap]
robot: {radius_m: 0.25}
static:
  samples: 1025
  max_steps: 600
tune:
  parameters:
    heading: [0.02, 5.0]
    clearance: [0.02, 5.0]
    velocity: [0.02, 5.0]
    gap: [0.02, 5.0]
    wall: [0.02, 5.0]
    gap_width: [0.02, 5.0]   # m1 of Eq 8; m2 (gap_angle) stays 1: the hard choice reads m1 / m2
  method: adam
  budget: 600
  population: 8
  batch: 8
  window_steps: 10
  windows: 3
  learning_rate: 0.005
  clip: 1.0
  temperatures: {choice: 0.05, gap: 0.05}
  seed: 0
