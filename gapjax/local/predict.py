"""Every sample's predicted arc, reduced to what the critics read: where it ends, its heading
there, its smallest clearance (to the map, and to the world's moving discs where they will be
when the robot gets there) and how far it runs before it first touches an obstacle.

The map's clearance at the (K, T) points comes from one of two lookups (`DWAConfig.lookup`):
blocks (`gapjax.local.blocks`: one small block of the map per yaw rate and step, where the
world's cell floor makes that pay and it has no discs), or one gather per point, one array
expression with a minimum over T, which in a process started with
`gapjax.core.xla.NO_YNN_FUSION` (as ``gapjax dwa`` and ``gapjax run`` are) XLA:CPU fuses into
the reduction instead of writing the gathers out. The minima are `gapjax.core.reductions`'
(derivatives that do not hang on float equality).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from gapjax.core.gather import take
from gapjax.core.reductions import smallest
from gapjax.local.blocks import block_side, grid_clearance
from gapjax.local.config import DWAConfig
from gapjax.local.discs import disc_clearance
from gapjax.local.model import RobotState, arc_table
from gapjax.local.robot import RobotConfig
from gapjax.local.samples import Samples
from gapjax.local.world import LocalWorld, clearance_at_grid, grid_coordinates


class Prediction(NamedTuple):
    """Per sample (K,), over the arc's points at steps 1..horizon_steps.

    Attributes:
      end_xy: (K, 2) position [m] at the end of the horizon.
      end_yaw: (K,) heading [rad] there.
      end_heading: (K, 2) its unit vector (cos, sin).
      clearance_m: (K,) smallest clearance [m] over the points, robot radius and the DWA's
        ``margin_m`` subtracted (<= 0: the arc comes within the margin of an obstacle).
      hit_distance_m: (K,) arc length [m] to the first point with clearance <= 0 (margin
        subtracted); inf if none.
    """

    end_xy: jax.Array
    end_yaw: jax.Array
    end_heading: jax.Array
    clearance_m: jax.Array
    hit_distance_m: jax.Array


def predict(
    state: RobotState, samples: Samples, world: LocalWorld, robot: RobotConfig, config: DWAConfig
) -> Prediction:
    """The `Prediction` of every sample: all (K, T) points of the arcs at once, from the
    per-yaw-rate `arc_table` (positions are linear in the speed). The first touching point
    (``hit_distance_m``) is found only for ``admissibility="braking"`` (inf otherwise: the
    other rule does not read it)."""
    table = arc_table(state.yaw, samples.w_table, config.step_s, config.horizon_steps, config.arc)
    # one per-yaw-rate table (J, T, 4), materialized once: each step's unit-speed
    # displacement in grid coordinates (row, col; x right is col up, y up is row down) and its
    # heading (cos, sin); every sample's values are a gather from it (were they computed from
    # separate arrays, XLA would recompute the sines and cosines for each sample), through
    # `take`, whose vmap rule gathers a batch of tables as one flat table
    per_m = 1.0 / world.resolution
    per_yaw_rate = jnp.stack(
        [
            -table.unit[..., 1] * per_m,
            table.unit[..., 0] * per_m,
            jnp.cos(table.yaw),
            jnp.sin(table.yaw),
        ],
        axis=-1,
    )
    start_rc = grid_coordinates(world, state.xy)
    side = None
    if config.lookup == "auto" and world.discs is None:
        side = block_side(robot, config, world.cell_floor)
    if side is None:
        lowest, first = _point_clearance(
            state, samples, world, start_rc, per_yaw_rate, robot, config
        )
    else:
        lowest, first = _block_clearance(
            samples, world, start_rc, per_yaw_rate, side, robot, config
        )
    hit = jnp.full(samples.v.shape, jnp.inf, lowest.dtype)
    if first is not None:
        reached = samples.v * (first * config.step_s)
        hit = jnp.where(first <= config.horizon_steps, reached, jnp.inf)
    speed = samples.v[:, None]
    end = _ends(per_yaw_rate, samples, config)  # (K, 4)
    end_xy = state.xy + (speed * world.resolution) * jnp.stack([end[:, 1], -end[:, 0]], axis=-1)
    end_yaw = take(table.yaw[:, -1], samples.w_index)
    return Prediction(end_xy, end_yaw, end[:, 2:], lowest, hit)


def _radius(robot: RobotConfig, config: DWAConfig) -> float:
    """The radius [m] the arcs' clearance is measured from: the robot's plus the margin."""
    return robot.radius_m + config.margin_m


def _ends(per_yaw_rate, samples: Samples, config: DWAConfig) -> jax.Array:
    """(K, 4) every sample's row of ``per_yaw_rate`` at the horizon: the grid's rows repeated
    over its speeds, then the current command's. The (J, 4) table is a gather, which XLA writes
    out; a gather per sample would recompute the table's sines and cosines for each sample."""
    ends = take(per_yaw_rate[:, -1], jnp.arange(per_yaw_rate.shape[0]))  # (J + 1, 4)
    grid = jnp.broadcast_to(ends[None, : config.num_w], (config.num_v, config.num_w, 4))
    return jnp.concatenate([grid.reshape(-1, 4), ends[config.num_w :]])


def _point_clearance(state, samples, world, start_rc, per_yaw_rate, robot, config):
    """(lowest, first) of every sample from one lookup per point: (K,) the smallest clearance
    [m] (radius and margin subtracted) and, for ``admissibility="braking"``, (K,) the first
    step with clearance <= 0 (horizon_steps + 1 if none; None for the other rule)."""
    row0, col0 = start_rc
    speed = samples.v[:, None]
    cells = take(per_yaw_rate, samples.w_index)[..., :2]  # (K, T, 2)
    clear = clearance_at_grid(world, row0 + speed * cells[..., 0], col0 + speed * cells[..., 1])
    if world.discs is not None:  # each point against the discs where they will be then
        clear = jnp.minimum(clear, _disc_clearance(state, speed, cells, world, config))
    clear = clear - _radius(robot, config)  # (K, T)
    first = _first_touch(clear) if config.admissibility == "braking" else None
    return smallest(clear), first


def _first_touch(clear: jax.Array) -> jax.Array:
    """The first step (1..T) of each arc's (..., T) clearances that is <= 0; T + 1 if none."""
    steps = clear.shape[-1]
    return jnp.min(jnp.where(clear <= 0, jnp.arange(1, steps + 1), steps + 1), axis=-1)


def _block_clearance(samples, world, start_rc, per_yaw_rate, side, robot, config):
    """`_point_clearance`'s (lowest, first) with the grid's samples read from blocks
    (`gapjax.local.blocks`) and the current command's one arc point by point."""
    num_v, num_w = config.num_v, config.num_w
    steps = config.horizon_steps
    # the grid's (T, J) unit tables, each a gather from the (T x (J + 1)) table: sliced
    # instead, XLA would fuse the sines and cosines into every point's arithmetic
    flat = jnp.swapaxes(per_yaw_rate[..., :2], 0, 1)  # (T, J + 1, 2)
    index = samples.w_index[:num_w][None, :] + (num_w + 1) * jnp.arange(steps)[:, None]
    unit_rc = tuple(take(flat[..., k].reshape(-1), index) for k in range(2))
    braking = config.admissibility == "braking"
    speeds = samples.v[: num_v * num_w : num_w]
    lowest, first = grid_clearance(
        world, start_rc, speeds, unit_rc, side, _radius(robot, config), braking
    )
    row0, col0 = start_rc
    last = per_yaw_rate[num_w, :, :2] * samples.v[-1]  # the current command's (T, 2)
    own = clearance_at_grid(world, row0 + last[:, 0], col0 + last[:, 1])
    own = own - _radius(robot, config)
    lowest = jnp.concatenate([lowest, smallest(own)[None]])
    if braking:
        first = jnp.concatenate([first, _first_touch(own)[None].astype(first.dtype)])
    return lowest, first


def _disc_clearance(state, speed, cells, world: LocalWorld, config: DWAConfig) -> jax.Array:
    """(K, T) clearance of the arcs' points to the moving discs at the points' times; the last
    point's is also its smallest over the ``disc_dwell_steps`` periods after the horizon."""
    step = speed * world.resolution  # grid coordinates back to metres
    xy = state.xy + jnp.stack([step * cells[..., 1], -step * cells[..., 0]], axis=-1)
    times = world.time_s + config.step_s * jnp.arange(1, config.horizon_steps + 1)
    clear = disc_clearance(world.discs, xy, times)
    dwell = config.disc_dwell_steps
    if dwell == 0:
        return clear
    later = times[-1] + config.step_s * jnp.arange(1, dwell + 1)
    end = jnp.broadcast_to(xy[..., -1:, :], (*xy.shape[:-2], dwell, 2))  # (K, E, 2)
    held = smallest(disc_clearance(world.discs, end, later))  # (K,)
    return clear.at[..., -1].min(held)


def admissible(prediction: Prediction, samples: Samples, robot: RobotConfig, config: DWAConfig):
    """(K,) bool: the samples the DWA may choose (`DWAConfig.admissibility`)."""
    if config.admissibility == "horizon":
        return prediction.clearance_m > 0
    stop = jnp.sqrt(
        2.0
        * robot.a_max
        * jnp.where(jnp.isinf(prediction.hit_distance_m), 0.0, prediction.hit_distance_m)
    )
    return jnp.isinf(prediction.hit_distance_m) | (samples.v <= stop)
