"""The quintic trajectory stage (Eq 17-19): Bernstein basis, banded min-jerk solve,
corridors, the corridor QP (ProxQP), its `custom_vjp`, and guidance sub-goals (Sec 2.2.2)."""

from gapjax.trajectory.banded import block_thomas, min_jerk_banded
from gapjax.trajectory.bernstein import jerk_cost, jerk_cost_matrix
from gapjax.trajectory.config import Trajectory, TrajectoryConfig, TrajectoryResult
from gapjax.trajectory.evaluate import (
    curvature,
    duration,
    evaluate,
    evaluate_segments,
    heading,
    sample_times,
)
from gapjax.trajectory.fit import fit_trajectory, solve_corridor_qp, trajectory_summary
from gapjax.trajectory.guidance import (
    GuidanceConfig,
    clear_subgoals,
    current_subgoal,
    distance_to_polyline,
    equal_arc_subgoals,
    guidance_subgoals,
    next_subgoal_index,
    path_progress,
    resample_polyline,
    visible_subgoal,
)
from gapjax.trajectory.timing import allocate_times
from gapjax.trajectory.vjp import corridor_control_points

__all__ = [
    "GuidanceConfig",
    "Trajectory",
    "TrajectoryConfig",
    "TrajectoryResult",
    "allocate_times",
    "block_thomas",
    "clear_subgoals",
    "corridor_control_points",
    "current_subgoal",
    "curvature",
    "distance_to_polyline",
    "duration",
    "equal_arc_subgoals",
    "evaluate",
    "evaluate_segments",
    "fit_trajectory",
    "guidance_subgoals",
    "heading",
    "jerk_cost",
    "jerk_cost_matrix",
    "min_jerk_banded",
    "next_subgoal_index",
    "path_progress",
    "resample_polyline",
    "sample_times",
    "solve_corridor_qp",
    "trajectory_summary",
    "visible_subgoal",
]
