# Closed loop on real maps: 8 queries on each of five MovingAI maps (room-32-32-4,
# maze-32-32-2, random-32-32-20, random-64-64-10, den312d; rows of each map's
# random-1.scen spread over the file, kept where both ends leave room for the robot) and 4 on
# the ROS depot map (random cells of its largest free region, 5 m apart), both pipelines, the
# 0.25 m robot. The queries are in closed_loop_maps/queries.json, drawn by
# sweeps/closed_loop_maps.py's query rule. The step budget is one for all: 3,000 steps.
scenarios:
  - folder: closed_loop_maps
pipelines: [gap, conventional]
robot: {radius_m: 0.25}
static:
  samples: 4097
  max_steps: 3000
