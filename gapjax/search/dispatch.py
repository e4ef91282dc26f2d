"""`plan`: one query through the engine its config names, then the path walk.

``expanded`` follows one rule whatever the engine (`gapjax.search.best_first`). Every engine
registers itself on import (`gapjax.search.registry`); the imports below are
what makes them available.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

import gapjax.search.best_first  # noqa: F401  (registers "best_first")
import gapjax.search.relax  # noqa: F401  (registers "relax")
import gapjax.search.relax_tiled  # noqa: F401  (registers "relax_tiled")
import gapjax.search.wavefront  # noqa: F401  (registers "full")
import gapjax.search.wavefront_tiled  # noqa: F401  (registers "tiled")
from gapjax.core.grid_ops import SQRT2
from gapjax.core.status import Status
from gapjax.search.base import PlanResult, SearchProblem, extract_path
from gapjax.search.best_first import count_expanded
from gapjax.search.config import AStarConfig, AStarWeights, GapGuide
from gapjax.search.registry import get as get_engine
from gapjax.search.route import RoomGraph


@functools.partial(jax.jit, static_argnames=("config",))
def plan(
    occupied,
    start_ij,
    goal_ij,
    config: AStarConfig,
    weights: AStarWeights,
    guide: GapGuide | None = None,
    rooms: RoomGraph | None = None,
    proximity=None,
) -> PlanResult:
    """Plans one query with the engine ``config.engine`` (classical, or the paper's gap mode).

    Args:
      occupied: (H, W) bool, True = obstacle (traced).
      start_ij: (2,) int (row, col) cell (traced). A start or goal on an obstacle gives
        NO_PATH; check bounds eagerly with `check_query`.
      goal_ij: (2,) int (row, col) cell (traced).
      config: `AStarConfig` (static).
      weights: `AStarWeights` (traced; a new value does not recompile).
      guide: `GapGuide` for ``mode="gap"`` (traced); None = no gaps (gap terms vanish).
      rooms: `gapjax.search.route.gap_rooms` of (occupied, guide) (traced): pass it to share
        that work between the queries on one map; None computes it per query.
      proximity: (H, W) float in [0, 1] (traced; `gapjax.maps.proximity_field`): a move into a
        cell then costs its length times ``1 + weights.clearance * proximity``
        (`gapjax.search.costs`); None = the grid metric. ``length`` stays the path's length.

    Engines without Eq 6 (`gapjax.search.registry.Engine.eq6`) ignore ``weights.dynamic`` (w = 1);
    `gapjax.app.plan_queries` rejects a nonzero value with them eagerly.

    Returns:
      `PlanResult`. Not differentiable (a discrete search).
    """
    occupied = jnp.asarray(occupied, bool)
    start_ij = jnp.asarray(start_ij, jnp.int32)
    goal_ij = jnp.asarray(goal_ij, jnp.int32)
    shape = occupied.shape
    dtype = jnp.result_type(float)
    tol = 16 * float(jnp.finfo(dtype).eps) * (shape[0] + shape[1])
    problem = SearchProblem(occupied, start_ij, goal_ij, weights, guide, rooms, proximity)
    outcome = get_engine(config.engine).search(problem, config, dtype, tol)
    path = extract_path(
        outcome.parent, start_ij, goal_ij, outcome.found, config.capacity_for(shape)
    )
    length = (path.steps - path.diagonals).astype(dtype) + SQRT2 * path.diagonals.astype(dtype)
    status = jnp.where(
        outcome.found,
        jnp.where(path.overflow, Status.PATH_OVERFLOW, Status.OK),
        jnp.where(outcome.done, Status.NO_PATH, Status.BUDGET_EXHAUSTED),
    ).astype(jnp.int32)
    return PlanResult(
        status,
        jnp.where(outcome.found, length, jnp.inf),
        path.cells_ij,
        path.count,
        _expanded(problem, config, outcome),
        outcome.iterations,
        outcome.closed,
    )


def _expanded(problem: SearchProblem, config: AStarConfig, outcome) -> jax.Array:
    """`PlanResult.expanded` when ``config.count_expanded``: the best-first closures (the
    engine's own when it is "best_first", else a best-first run of the same heuristic);
    -1 when not counted."""
    if not config.count_expanded:
        return jnp.int32(-1)
    if config.engine == "best_first":
        counted = outcome.closed
    else:
        counted = count_expanded(problem, config, outcome.g_keys, outcome.done)
    if config.mode == "classical":
        return counted
    return jnp.where(problem.weights.dynamic != 0, jnp.int32(-1), counted)


def check_query(occupied, start_ij, goal_ij) -> None:
    """Eager validation of one query (the jitted `plan` assumes valid input).

    Raises:
      ValueError: if ``occupied`` is not a non-empty 2-D array, or a cell is not two
        integers inside the grid.
    """
    occ = np.asarray(occupied)
    if occ.ndim != 2 or occ.size == 0:
        raise ValueError(f"occupancy must be a non-empty 2-D array, got shape {occ.shape}")
    for name, cell in (("start", start_ij), ("goal", goal_ij)):
        arr = np.asarray(cell)
        if arr.shape != (2,) or not np.issubdtype(arr.dtype, np.integer):
            raise ValueError(f"{name} must be two integers (row, col), got {cell!r}")
        if not (0 <= arr[0] < occ.shape[0] and 0 <= arr[1] < occ.shape[1]):
            raise ValueError(f"{name} (row, col) = {tuple(arr)} is outside the {occ.shape} grid")
