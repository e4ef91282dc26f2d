"""gapjax: batched, differentiable gap-feature path planning (Wang et al. 2025) in JAX.

One subpackage per pipeline stage, each importing only the ones before it::

    core -> maps -> gaps -> search -> path -> trajectory -> local -> episode -> app

(`plot` draws figures and only `app` imports it; `testing` holds the reference
implementations the tests and benchmarks compare against). The names below are the stable
short ones users import.
"""

from gapjax.app import plan_queries
from gapjax.core import Status, label_components, status_name, validate_weights
from gapjax.episode import (
    PIPELINES,
    Episode,
    EpisodeConfig,
    GlobalPath,
    GlobalPlan,
    Metrics,
    PipelineConfig,
    Reference,
    plan_global,
    plan_paths,
    prepare_episode,
    run_episode,
    run_episodes,
    run_in_batches,
    stack_episodes,
)
from gapjax.gaps import GapConfig, GapMap, gap_map, obstacle_labels
from gapjax.local import DWAConfig, DWAWeights, LocalWorld, RobotConfig, local_world, make_discs
from gapjax.maps import (
    Grid,
    MapFormatError,
    Scenario,
    ScenTable,
    cell_to_world,
    default_scenario,
    distance_field,
    inflate,
    load_map,
    load_mpd,
    load_scen,
    make_grid,
    paper_scenario,
    world_to_cell,
    world_to_cell_float,
)
from gapjax.path import (
    PruneConfig,
    PrunedPath,
    line_of_sight,
    prune_path,
    simplify_line_of_sight,
    turning_points,
)
from gapjax.search import AStarConfig, AStarWeights, GapGuide, PlanResult, plan
from gapjax.trajectory import (
    Trajectory,
    TrajectoryConfig,
    TrajectoryResult,
    curvature,
    evaluate,
    fit_trajectory,
    heading,
    min_jerk_banded,
    trajectory_summary,
)

__all__ = [
    "local_world",
    "make_discs",
    "LocalWorld",
    "stack_episodes",
    "run_episodes",
    "run_in_batches",
    "run_episode",
    "prepare_episode",
    "Reference",
    "Metrics",
    "EpisodeConfig",
    "Episode",
    "PIPELINES",
    "AStarConfig",
    "AStarWeights",
    "DWAConfig",
    "DWAWeights",
    "GapConfig",
    "GapGuide",
    "GapMap",
    "GlobalPath",
    "GlobalPlan",
    "Grid",
    "MapFormatError",
    "PipelineConfig",
    "PlanResult",
    "PruneConfig",
    "PrunedPath",
    "RobotConfig",
    "ScenTable",
    "Scenario",
    "Status",
    "Trajectory",
    "TrajectoryConfig",
    "TrajectoryResult",
    "cell_to_world",
    "curvature",
    "default_scenario",
    "distance_field",
    "evaluate",
    "fit_trajectory",
    "gap_map",
    "heading",
    "inflate",
    "label_components",
    "line_of_sight",
    "load_map",
    "load_mpd",
    "load_scen",
    "make_grid",
    "min_jerk_banded",
    "obstacle_labels",
    "paper_scenario",
    "plan",
    "plan_global",
    "plan_paths",
    "plan_queries",
    "prune_path",
    "simplify_line_of_sight",
    "status_name",
    "trajectory_summary",
    "turning_points",
    "validate_weights",
    "world_to_cell",
    "world_to_cell_float",
]

__version__ = "0.1.0"
