"""Matplotlib figures, every one in world metres (x right, y up; `gapjax.plot.grid`), so the
helpers overlay each other: the map (`grid.plot_grid`), the gap overlay (`gaps.plot_gap_map`),
a global plan with its closed cells (`paths.plot_global_plan`), a trajectory with its
corridor (`trajectory.plot_trajectory`), one DWA step's sample fan (`dwa.plot_dwa_step`),
episodes and their animation (`episode.plot_episode`, `episode.save_animation`), metrics with
intervals and heatmaps (`sweeps.plot_intervals`, `sweeps.plot_heatmap`), learning curves
(`tuning.learning_curves`). Nothing in the numerical core imports this package."""
