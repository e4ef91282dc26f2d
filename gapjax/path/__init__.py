"""Path optimization (Sec 2.1.3): line of sight, gap-point pruning, turning points."""

from gapjax.path.prune import (
    GapCrossings,
    PruneConfig,
    PrunedPath,
    gap_points,
    polyline_length,
    prune_path,
    shared_radius,
    simplify_line_of_sight,
    with_clearance,
)
from gapjax.path.sight import line_of_sight
from gapjax.path.turns import turning_points

__all__ = [
    "GapCrossings",
    "PruneConfig",
    "PrunedPath",
    "gap_points",
    "line_of_sight",
    "polyline_length",
    "prune_path",
    "shared_radius",
    "simplify_line_of_sight",
    "turning_points",
    "with_clearance",
]
