# The paper's gap thresholds: the widest gap as a fraction of the map size (its 1/6) and the
# narrowest as a multiple of the robot width (its 1.5), against success and motion time; the
# gap pipeline on 50 generated narrow-gap scenarios of seed 3 and the paper's scenarios 3-4.
# The points differ in the global half only: one compiled closed loop for all nine.
scenarios:
  - paper: [3, 4]
  - generator: narrow_gaps
    count: 50
    seed: 3
pipelines: [gap]
static:
  max_gap_fraction: [0.0833, 0.1667, 0.3333]
  passable_factor: [1.0, 1.5, 2.0]
  samples: 4097
  max_steps: 1000
