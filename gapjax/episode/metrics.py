"""Metrics of a closed-loop episode (Sec 3.2), from its trace.

With a_k = 1 for the steps that ran, t_k = (k + 1) dt the time at the end of step k, p_k the
position after it (p_-1 the start) and e_k its distance to the reference polyline:

* steps = sum a_k; motion_time = steps * dt [s];
* path_length = sum a_k |p_k - p_k-1| [m];
* avg_curvature = (sum a_k |yaw_k - yaw_k-1|) / path_length [1/m]: the total turning over the
  driven length (turning on the spot counts, with no length);
* max_curvature = max |w_k| / v_k over the steps that ran at v_k >= `CURVATURE_MIN_SPEED` of
  v_max (the commanded arcs' curvature; slower arcs are left out, where it blows up);
* tracking_error = mean of e_k over the steps that ran [m]; max_tracking_error = max e_k;
* IAE = sum a_k e_k dt, ITAE = sum a_k t_k e_k dt, ISE = sum a_k e_k^2 dt,
  ITSE = sum a_k t_k e_k^2 dt (the standard definitions; the paper's tables report these as
  differences to its own method's values);
* disc_collision = a collision with a moving disc: the episode collided while the map's
  clearance (`Trace.wall_clearance_m`) stayed > 0 (so ``collision and not disc_collision`` is
  a collision with the map);
* min_clearance = the smallest clearance of the start and of the positions [m], robot radius
  subtracted (> 0: collision-free at the control instants);
* progress = |start - goal| - |p_last - goal| [m] (differentiable; the tuning loss);
* recoveries = recovery behaviours started (`gapjax.episode.recovery`: rotate, back up,
  wait); replans = new global plans asked for (REPLAN runs).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from gapjax.core.status import Status
from gapjax.episode.recovery import NONE, REPLAN
from gapjax.local.model import RobotState, wrap

CURVATURE_MIN_SPEED = 0.05  # fraction of v_max below which max_curvature ignores an arc


class Metrics(NamedTuple):
    """Scalars of one episode (a leading axis for a batch); lengths in metres, times in s."""

    success: jax.Array
    collision: jax.Array
    disc_collision: jax.Array
    timeout: jax.Array
    steps: jax.Array
    motion_time_s: jax.Array
    path_length_m: jax.Array
    avg_curvature: jax.Array
    max_curvature: jax.Array
    tracking_error_m: jax.Array
    max_tracking_error_m: jax.Array
    iae: jax.Array
    itae: jax.Array
    ise: jax.Array
    itse: jax.Array
    min_clearance_m: jax.Array
    progress_m: jax.Array
    recoveries: jax.Array
    replans: jax.Array


def _norm(delta):
    """Euclidean norm over the last axis with a finite gradient at zero."""
    squared = jnp.sum(delta**2, axis=-1)
    positive = squared > 0
    return jnp.where(positive, jnp.sqrt(jnp.where(positive, squared, 1.0)), 0.0)


def episode_metrics(
    start: RobotState, start_clearance_m, trace, status, reference, config
) -> Metrics:
    """The `Metrics` of an episode from its start state and clearance, `Trace`, final status,
    `Reference` and `EpisodeConfig` (module docstring for the definitions). Jit-able."""
    dt = config.robot.dt
    active = trace.active
    dtype = trace.xy.dtype
    on = active.astype(dtype)
    steps = jnp.sum(active, dtype=jnp.int32)
    previous_xy = jnp.concatenate([start.xy[None], trace.xy[:-1]])
    previous_yaw = jnp.concatenate([start.yaw[None], trace.yaw[:-1]])
    length = jnp.sum(on * _norm(trace.xy - previous_xy))
    turning = jnp.sum(on * jnp.abs(wrap(trace.yaw - previous_yaw)))
    avg_curvature = jnp.where(length > 0, turning / jnp.where(length > 0, length, 1.0), 0.0)
    moving = active & (trace.v >= CURVATURE_MIN_SPEED * config.robot.v_max)
    arc_curvature = jnp.abs(trace.w) / jnp.where(moving, trace.v, 1.0)
    max_curvature = jnp.max(jnp.where(moving, arc_curvature, 0.0))
    error = trace.tracking_error_m
    time = dt * jnp.arange(1, error.shape[0] + 1, dtype=dtype)
    mean_error = jnp.sum(on * error) / jnp.maximum(steps, 1)
    clearance = jnp.where(active, trace.clearance_m, jnp.inf)
    min_wall_clearance = jnp.min(trace.wall_clearance_m)  # done-masked rows: the last pose
    last_xy = trace.xy[-1]
    return Metrics(
        success=status == Status.OK,
        collision=status == Status.COLLISION,
        disc_collision=(status == Status.COLLISION) & (min_wall_clearance > 0),
        timeout=status == Status.TIMEOUT,
        steps=steps,
        motion_time_s=steps * jnp.asarray(dt, dtype),
        path_length_m=length,
        avg_curvature=avg_curvature,
        max_curvature=max_curvature,
        tracking_error_m=mean_error,
        max_tracking_error_m=jnp.max(on * error),
        iae=jnp.sum(on * error) * dt,
        itae=jnp.sum(on * time * error) * dt,
        ise=jnp.sum(on * error**2) * dt,
        itse=jnp.sum(on * time * error**2) * dt,
        min_clearance_m=jnp.minimum(start_clearance_m, jnp.min(clearance)),
        progress_m=_norm(start.xy - reference.goal_xy) - _norm(last_xy - reference.goal_xy),
        recoveries=_starts(trace.recovery, "behaviours"),
        replans=_starts(trace.recovery, "replans"),
    )


def _starts(modes, kind: str) -> jax.Array:
    """int32 runs started in a trace of recovery modes: of the behaviours (a step whose mode
    is one after a step driven by the DWA) or of REPLAN."""
    previous = jnp.concatenate([jnp.full((1,), NONE, modes.dtype), modes[:-1]])
    if kind == "replans":
        return jnp.sum((modes == REPLAN) & (previous != REPLAN), dtype=jnp.int32)
    return jnp.sum((modes != NONE) & (modes != REPLAN) & (previous == NONE), dtype=jnp.int32)
