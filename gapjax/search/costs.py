"""The clearance cost of the global search: a per-cell surcharge on the move costs.

With a proximity plane ``p`` (H, W) in [0, 1] (`gapjax.maps.proximity_field`: 1 at the
robot's keep-out boundary, decaying away from obstacles) and the traced weight
``AStarWeights.clearance`` = w, a move into cell n costs its length times ``1 + w p[n]``:
nav2's inflation cost read by the global planner, as a multiplier so that w = 0 is exactly the
plain grid metric. Costs only grow, so an admissible (consistent) heuristic of the grid metric
stays admissible (consistent). The surcharge is capped at `MAX_COST` times the length so that
integer keys stay far below ``AStarConfig.key_limit``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

MAX_COST = 64.0  # the largest surcharge, in units of the move's length


def cell_cost(problem) -> jax.Array | None:
    """(H, W) float surcharge ``min(w p, MAX_COST)`` of a `SearchProblem` (w clipped to
    >= 0), or None when it has no proximity plane."""
    if problem.proximity is None:
        return None
    proximity = jnp.asarray(problem.proximity)
    weight = jnp.maximum(problem.weights.clearance, 0.0).astype(proximity.dtype)
    return jnp.clip(weight * proximity, 0.0, MAX_COST)


def surcharge_keys(base_key: int, cost: jax.Array) -> jax.Array:
    """int32 keys added to a move of ``base_key`` into cells of surcharge ``cost`` (rounded to
    the nearest key; 0 where the cost is 0)."""
    return jnp.round(cost * base_key).astype(jnp.int32)
