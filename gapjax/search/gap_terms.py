"""The gap mode's terms of the priority (Eq 4-6, Sec 2.1.2), as (H, W) planes.

`priority` builds what a wavefront engine needs to form ``f = g + w h_eff`` each iteration:
the heuristic with the gap factor ``(1 + gap_ratio r / R)`` and the route stretch folded in
(`Priority.h_eff`), the inputs of Eq 6's dynamic weight, and the per-source move masks of
direction pruning.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from gapjax.core.grid_ops import cell_coordinates, grid_metric, moves
from gapjax.search.base import SearchProblem, goal_offsets, heuristic
from gapjax.search.config import AStarConfig, GapGuide
from gapjax.search.keys import heuristic_keys, query_heuristic_keys
from gapjax.search.landmarks import alt_bound
from gapjax.search.route import gap_rooms, gap_route_bound, used_slots

# cos(112.5 deg): a move points "away from the gap" when its angle to the gap exceeds this.
_AWAY_COS = -math.cos(math.radians(67.5))


class GapField(NamedTuple):
    ratio: jax.Array  # (H, W) r / R for the relevant gap (0 without a gap)
    toward_gap: jax.Array  # (H, W, 2) vector from the cell to the relevant gap center
    between: jax.Array  # (H, W) bool: the relevant gap lies between the cell and the goal


def relevant_gap(shape, goal_ij, guide: GapGuide, dtype) -> GapField:
    """Per cell, the gap center minimizing |n - c| + |c - goal| and r / R (Eq 4-5).

    A running minimum over the K region slots (one `fori_loop`), so memory stays (H, W).
    """
    cells = cell_coordinates(shape, dtype)
    goal = goal_ij.astype(dtype)
    to_goal = jnp.linalg.norm(cells - goal, axis=-1)
    centers = guide.region_middle_ij.astype(dtype)

    def visit(k, carry):
        best, best_center = carry
        center = centers[k]
        detour = jnp.linalg.norm(cells - center, axis=-1) + jnp.linalg.norm(center - goal)
        better = guide.region_valid[k] & (detour < best)
        return jnp.where(better, detour, best), jnp.where(better[..., None], center, best_center)

    init = (jnp.full(shape, jnp.inf, dtype), jnp.zeros(shape + (2,), dtype))
    best, center = jax.lax.fori_loop(0, used_slots(guide.region_valid), visit, init)
    has_gap = jnp.isfinite(best)
    toward = jnp.where(has_gap[..., None], center - cells, 0.0)
    r = jnp.linalg.norm(toward, axis=-1)
    ratio = jnp.where(has_gap, r / jnp.maximum(to_goal, 1e-6), 0.0)
    ahead = jnp.linalg.norm(center - goal, axis=-1) < to_goal
    between = has_gap & ahead & (jnp.sum(toward * (goal - cells), axis=-1) > 0)
    return GapField(ratio, toward, between)


def allowed_moves(field: GapField, config: AStarConfig) -> jax.Array:
    """(D, H, W) bool per *source* cell: False for the moves pointing away from the gap."""
    norm = jnp.linalg.norm(field.toward_gap, axis=-1)
    masks = []
    for d_row, d_col in moves(config.connectivity):
        unit = jnp.asarray([d_row, d_col], field.toward_gap.dtype) / math.hypot(d_row, d_col)
        cos_norm = jnp.sum(field.toward_gap * unit, axis=-1)
        masks.append(~field.between | (cos_norm >= _AWAY_COS * norm))
    return jnp.stack(masks)


def dynamic_weight(expanded, n_regions, n_searched, scale):
    """Eq 6: w = exp(-(i - 1)^2 / (G - g + 1)^2) with i - 1 = ``expanded / scale``.

    Args:
      expanded: cells closed so far (traced int).
      n_regions: G, number of gap regions (traced).
      n_searched: g, gap regions with a closed cell (traced).
      scale: 1 for the literal reading, octile(start, goal) + 1 for the normalized one.
    """
    progress = expanded / scale
    return jnp.exp(-(progress**2) / (n_regions - n_searched + 1.0) ** 2)


class Priority(NamedTuple):
    """What the loop needs to form f = g + w * h_eff each iteration."""

    h_eff: jax.Array  # (H, W) heuristic with the gap factor (1 + k r/R) folded in
    labels: jax.Array  # (H, W) int32 region label, K where none
    valid: jax.Array  # (K,) bool
    scale: jax.Array  # Eq 6 normalization
    dynamic: jax.Array  # Eq 6 toggle


def _route_factor(occupied, goal_ij, config, weights, guide, rooms, dtype) -> jax.Array:
    """tau = 1 + gap_route * (route / grid metric - 1): the stretch of h by the gap route."""
    route = gap_route_bound(occupied, goal_ij, guide, config, dtype, rooms)
    d_row, d_col = goal_offsets(occupied.shape, goal_ij, dtype)
    grid = grid_metric(d_row, d_col, config.connectivity)
    stretch = jnp.where(grid > 0, route / jnp.where(grid > 0, grid, 1.0), 1.0)
    return 1.0 + weights.gap_route.astype(dtype) * (stretch - 1.0)


def _landmark_plane(problem: SearchProblem, config: AStarConfig, dtype) -> jax.Array:
    """``landmark * alt``: the weighted landmark bound (`gapjax.search.landmarks.alt_bound`),
    zeros unless the weight is nonzero (a `lax.cond`)."""
    occupied, _, goal_ij, weights, guide, rooms, _ = problem

    def plane():
        graph = gap_rooms(occupied, guide, config, dtype) if rooms is None else rooms
        alt = alt_bound(graph.landmark_keys, graph.landmark_valid, goal_ij, config.key_limit, dtype)
        return weights.landmark.astype(dtype) * alt

    zeros = jnp.zeros(occupied.shape, dtype)
    return jax.lax.cond(weights.landmark != 0, plane, lambda: zeros)


def priority(problem: SearchProblem, config: AStarConfig, dtype):
    """The `Priority` planes of one query and its per-source move masks (None unless
    direction pruning). Classical mode (or no guide): the base heuristic alone."""
    occupied, start_ij, goal_ij, weights, guide, rooms, _ = problem
    shape = occupied.shape
    h = heuristic(shape, goal_ij, config, weights, dtype)
    if config.mode == "classical" or guide is None:
        empty = Priority(h, jnp.zeros(shape, jnp.int32), jnp.zeros((1,), bool), 1.0, 0.0)
        return (empty if config.mode == "gap" else Priority(h, None, None, None, None)), None
    # Terms whose weight is 0 are skipped (a `lax.cond` on the traced weight; both branches
    # run only where the weights themselves are batched): the default `routed` weights have
    # no r / R term, `paper_static` no route, and each costs O(K H W) per query.
    field = relevant_gap(shape, goal_ij, guide, dtype) if config.direction_pruning else None

    def gap_ratio_plane():
        return (relevant_gap(shape, goal_ij, guide, dtype) if field is None else field).ratio

    ratio = jax.lax.cond(weights.gap_ratio != 0, gap_ratio_plane, lambda: jnp.zeros(shape, dtype))
    tau = jax.lax.cond(
        weights.gap_route != 0,
        lambda: _route_factor(occupied, goal_ij, config, weights, guide, rooms, dtype),
        lambda: jnp.ones(shape, dtype),
    )
    cap = weights.ratio_cap.astype(dtype)
    h_eff = (1.0 + weights.gap_ratio.astype(dtype) * jnp.minimum(ratio, cap)) * tau * h
    if config.landmarks > 0:
        h_eff = jnp.maximum(h_eff, _landmark_plane(problem, config, dtype))
    n_slots = guide.region_valid.shape[0]
    labels = jnp.where(guide.region_label >= 0, guide.region_label, n_slots).astype(jnp.int32)
    if config.eq6 == "literal":
        scale = jnp.asarray(1.0, dtype)
    else:
        span = jnp.abs(start_ij - goal_ij).astype(dtype)
        scale = grid_metric(span[0], span[1], config.connectivity) + 1.0
    prio = Priority(h_eff, labels, guide.region_valid, scale, weights.dynamic.astype(dtype))
    return prio, (allowed_moves(field, config) if config.direction_pruning else None)


def fixed_heuristic_keys(problem: SearchProblem, config: AStarConfig) -> jax.Array:
    """(H, W) int32 heuristic keys of one query for the engines whose heuristic is one plane
    for the whole search (the relaxations): classical mode, the weights' heuristic
    (`gapjax.search.keys.query_heuristic_keys`); gap mode, Eq 1-5's h with the gap route and
    the landmark bound (`priority`'s ``h_eff``), rounded down to keys. Eq 6 and direction
    pruning are not applied."""
    if config.mode == "classical":
        shape, goal_ij = problem.occupied.shape, problem.goal_ij
        return query_heuristic_keys(shape, goal_ij, config, problem.weights)
    plain = dataclasses.replace(config, direction_pruning=False)
    return heuristic_keys(priority(problem, plain, jnp.result_type(float))[0].h_eff, config)
