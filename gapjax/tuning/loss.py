"""A differentiable loss of a stretch of a soft closed-loop episode, built for tuning.

For the steps k = 1..K of a window (or a whole episode) that ran (a_k = 1, from the trace;
a constant for the gradient), with s_k the arc length [m] of the robot's projection on the
reference polyline (continuous in the position: the foot point on the nearest segment within
`EpisodeConfig.progress_window_m` ahead of the last one), L the reference's length, c_k the
clearance [m] (robot radius subtracted), e_k the distance to the reference, v_k, w_k the
command and dt the control period, the terms are, each a mean over the K steps:

* ``progress``: -(s_k - s_{k-1}) / (v_max dt), the speed along the reference as a fraction of
  full speed (not the straight-line distance to the goal), negated;
* ``time``: sigmoid((L - s_k - tol) / `TIME_SCALE_M`), a smooth "not arrived yet" (tol the
  goal tolerance): its sum is a smooth time to the goal, in steps;
* ``barrier``: softplus((margin - c_k) / beta) beta / margin, a smooth barrier that rises as
  the clearance falls below ``margin`` (`BARRIER_MARGIN_M`, beta = `BARRIER_SHARPNESS_M`);
* ``tracking``: e_k^2 / (1 m^2);
* ``curvature``: w_k^2 / (v_k^2 + v0^2), the squared curvature of the commanded arc [1/m^2],
  v0 = `CURVATURE_FLOOR` v_max keeping it finite at rest.

The loss is their `LossWeights`-weighted sum. A step that did not run adds nothing; a window
with no step that ran has loss 0. Every term is finite with finite gradients at zero speed,
zero distance to the reference, at the goal and on done-masked rows.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

TIME_SCALE_M = 0.1  # the smooth arrival indicator's width [m]
BARRIER_MARGIN_M = 0.15  # clearance below which the barrier rises [m]
BARRIER_SHARPNESS_M = 0.03  # its softness [m]
CURVATURE_FLOOR = 0.1  # v0 / v_max of the curvature term


class LossWeights(NamedTuple):
    """Weights of the loss terms (module docstring); traced."""

    progress: jax.Array
    time: jax.Array
    barrier: jax.Array
    tracking: jax.Array
    curvature: jax.Array

    @classmethod
    def default(cls, dtype=jnp.float64) -> LossWeights:
        """progress 1, time 1, barrier 1, tracking 0.1, curvature 0.01."""
        values = (1.0, 1.0, 1.0, 0.1, 0.01)
        return cls(*(jnp.asarray(v, dtype) for v in values))


class LossTerms(NamedTuple):
    """The terms of one window (scalars, before weighting)."""

    progress: jax.Array
    time: jax.Array
    barrier: jax.Array
    tracking: jax.Array
    curvature: jax.Array


def arc_position(path_xy, arc_m, xy, previous_m, window_m):
    """Arc length [m] of the foot point of ``xy`` on the nearest segment of the polyline
    ``path_xy`` (R, 2) (cumulative lengths ``arc_m``) among those starting within
    ``window_m`` ahead of ``previous_m``; continuous and differentiable in ``xy`` (the
    segment's choice is piecewise constant)."""
    start, end = path_xy[:-1], path_xy[1:]
    along = end - start
    length2 = jnp.sum(along**2, axis=-1)
    safe = jnp.where(length2 > 0, length2, 1.0)
    frac = jnp.clip(jnp.sum((xy - start) * along, axis=-1) / safe, 0.0, 1.0)
    foot = start + frac[:, None] * along
    squared = jnp.sum((xy - foot) ** 2, axis=-1)
    ahead = (arc_m[1:] >= previous_m) & (arc_m[:-1] <= previous_m + window_m)
    nearest = jnp.argmin(jnp.where(ahead, squared, jnp.inf))
    position = arc_m[nearest] + frac[nearest] * (arc_m[nearest + 1] - arc_m[nearest])
    return jnp.where(jnp.any(ahead), position, previous_m), jnp.min(squared)


def window_terms(trace, start_xy, start_progress_m, reference, config) -> LossTerms:
    """The `LossTerms` of the trace rows ``trace`` (K steps, `gapjax.episode.Trace`) that
    start at ``start_xy`` [m] with the carry's progress ``start_progress_m`` [m], on the
    `Reference` ``reference`` under the `EpisodeConfig` ``config``."""
    robot = config.robot
    dtype = trace.xy.dtype
    window = config.progress_window_m

    def project(previous, xy):
        position, squared = arc_position(reference.path_xy, reference.arc_m, xy, previous, window)
        return jax.lax.stop_gradient(jnp.maximum(previous, position)), (position, squared)

    start, _ = arc_position(reference.path_xy, reference.arc_m, start_xy, start_progress_m, window)
    anchor = jax.lax.stop_gradient(start_progress_m)
    _, (positions, squared) = jax.lax.scan(project, anchor, trace.xy)
    on = trace.active.astype(dtype)
    count = jnp.maximum(jnp.sum(on), 1.0)
    previous = jnp.concatenate([start[None], positions[:-1]])
    step_progress = (positions - previous) / (robot.v_max * robot.dt)
    remaining = reference.arc_m[-1] - positions - config.goal_tolerance_m
    barrier = jax.nn.softplus((BARRIER_MARGIN_M - trace.clearance_m) / BARRIER_SHARPNESS_M)
    v0 = CURVATURE_FLOOR * robot.v_max
    curvature = trace.w**2 / (trace.v**2 + v0**2)

    def mean(values):
        return jnp.sum(on * values) / count

    return LossTerms(
        progress=-mean(step_progress),
        time=mean(jax.nn.sigmoid(remaining / TIME_SCALE_M)),
        barrier=mean(barrier) * (BARRIER_SHARPNESS_M / BARRIER_MARGIN_M),
        tracking=mean(squared),
        curvature=mean(curvature),
    )


def weighted_loss(terms: LossTerms, weights: LossWeights) -> jax.Array:
    """The `LossWeights`-weighted sum of ``terms``."""
    return sum(getattr(weights, k) * getattr(terms, k) for k in LossTerms._fields)
