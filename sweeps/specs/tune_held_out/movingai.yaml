# A held-out report set of the tuning study (sweeps/tune_study.py, tune_narrow_gaps.yaml):
# the real-map queries of the closed-loop study (MovingAI maps and the ROS depot), with a
# step budget for their long paths.
scenarios:
  - folder: ../closed_loop_maps
pipelines: [gap]
robot: {radius_m: 0.25}
static:
  samples: 1025
  max_steps: 3000
