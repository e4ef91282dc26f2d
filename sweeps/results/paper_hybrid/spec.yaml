# The paper's hybrid experiments (Sec 3.2, Tables 3-6), reconstructed: every pipeline of
# gapjax.episode.PIPELINES (the gap pipeline, the conventional one, each ablation) on the
# reconstructed scenarios 3-4 and 200 generated continuous-narrow-gap scenarios (30 x 30
# cells at 1/3 m, walls 1-4, gap width 1.5-4 robot widths, gaps offset). Seed 2 is the report
# set; seed 1 is the set the episode defaults were chosen on (docs/decisions.md).
scenarios:
  - paper: [3, 4]
  - generator: narrow_gaps
    count: 200
    seed: 2
pipelines:
  - gap
  - conventional
  - conventional_pythonrobotics
  - no_gap_search
  - no_gap_pruning
  - no_trajectory
  - no_gap_dwa
  - conventional_clear
static:
  samples: 4097
  max_steps: 1000
