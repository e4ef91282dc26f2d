"""gapjax: batched, differentiable gap-feature path planning (Wang et al. 2025) in JAX.

Stages, in pipeline order (each module imports only earlier ones): `grid`/`io`/`scenarios`
-> `gapmap` -> `astar` -> `prune` -> `trajectory`/`trajectory_qp` -> `pipeline`.
"""

from gapjax.astar import AStarConfig, AStarWeights, GapGuide, PlanResult, plan
from gapjax.config import DWAConfig, RobotConfig
from gapjax.gapmap import GapConfig, GapMap, gap_map, label_components, obstacle_labels
from gapjax.global_plan import plan_queries
from gapjax.grid import (
    Grid,
    cell_to_world,
    distance_field,
    inflate,
    make_grid,
    world_to_cell,
    world_to_cell_float,
)
from gapjax.io import MapFormatError, ScenTable, load_map, load_mpd, load_scen
from gapjax.params import DWAWeights, validate_weights
from gapjax.pipeline import GlobalPlan, PipelineConfig, plan_global
from gapjax.prune import (
    PruneConfig,
    PrunedPath,
    line_of_sight,
    prune_path,
    simplify_line_of_sight,
    turning_points,
)
from gapjax.scenarios import Scenario, default_scenario, paper_scenario
from gapjax.status import Status, status_name
from gapjax.trajectory import (
    Trajectory,
    TrajectoryConfig,
    TrajectoryResult,
    curvature,
    evaluate,
    heading,
    min_jerk_banded,
)
from gapjax.trajectory_qp import fit_trajectory, trajectory_summary

__all__ = [
    "AStarConfig",
    "AStarWeights",
    "DWAConfig",
    "DWAWeights",
    "GapConfig",
    "GapGuide",
    "GapMap",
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
