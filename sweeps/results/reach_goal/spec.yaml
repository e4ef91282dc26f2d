# The DWA's reach at the goal (`EpisodeConfig.reach_goal`: while the robot steers to the
# goal, an arc that passes within the goal tolerance of it scores the full heading term)
# against the heading at the arc's end, on sets it was not chosen on (chosen on cluttered
# worlds and narrow-gap scenarios of seed 1, docs/decisions.md): the real maps of
# closed_loop_maps (five MovingAI maps and the ROS depot), 100 generated narrow-gap
# scenarios and 100 cluttered worlds of seed 2; both pipelines, the 0.25 m robot.
scenarios:
  - folder: closed_loop_maps
  - generator: narrow_gaps
    count: 100
    seed: 2
  - generator: clutter
    count: 100
    seed: 2
pipelines: [gap, conventional]
robot: {radius_m: 0.25}
static:
  samples: 4097
  max_steps: 3000
  reach_goal: [false, true]
