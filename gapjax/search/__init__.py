"""Global search (Sec 2.1.1-2.1.2, 2.1.4): a wavefront-style A* on occupancy grids, in an
exact classical mode and the paper's gap-weighted mode, with engines registered by name."""

from gapjax.search.base import PlanResult, SearchOutcome, SearchProblem
from gapjax.search.config import AStarConfig, AStarWeights, GapGuide
from gapjax.search.defaults import (
    PLANNERS,
    RELAX_TILING,
    default_config,
    default_guide,
    default_weights,
)
from gapjax.search.dispatch import check_query, plan
from gapjax.search.gap_terms import dynamic_weight, relevant_gap
from gapjax.search.route import RoomGraph, gap_rooms, gap_route_bound

__all__ = [
    "PLANNERS",
    "RELAX_TILING",
    "AStarConfig",
    "AStarWeights",
    "GapGuide",
    "PlanResult",
    "RoomGraph",
    "SearchOutcome",
    "SearchProblem",
    "check_query",
    "default_config",
    "default_guide",
    "default_weights",
    "dynamic_weight",
    "gap_rooms",
    "gap_route_bound",
    "plan",
    "relevant_gap",
]
