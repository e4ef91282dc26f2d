"""The clearance along the window's arcs read from one small block of the map per yaw rate
and step, instead of one gather per point.

For yaw rate w_j and step t the grid's speeds put their points on one segment from the robot
(positions are linear in the speed, `gapjax.local.model`): start + v u_j(t), v from v_lo to
v_hi. The segment is at most (v_hi - v_lo) |u_j(t)| <= dv t long, dv the window's widest
speed range (2 a_max dt, or v_max - v_min if less), so in cells of at least ``cell_floor`` m
it extends at most ``span = dv horizon_s / cell_floor`` cells along each axis, and its points'
quads (the cells of the ring-padded field that `clearance_at_grid` blends) lie in a P x P
block, P = floor(span) + 2, cornered at the quad of the segment's lower end on each axis. The
block's (P + 1)^2 field values are gathered once per (j, t); every point takes its quad's four
corners from them with selects, vectorized arithmetic where XLA:CPU runs a gather per point as
a scalar loop. The blend is `gapjax.local.world.bilinear`, so the values are
`clearance_at_grid`'s.
"""

from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp

from gapjax.core.gather import take
from gapjax.local.config import DWAConfig
from gapjax.local.robot import RobotConfig
from gapjax.local.world import CellFloor, LocalWorld, bilinear, on_ring

# The largest block side that pays (docs/decisions.md, "Clearance from blocks"): a vmapped
# batch of 16 predictions of 4,097 x 20 points took 0.14 / 0.22 / 0.28 / 0.42 ms an episode
# with blocks of side 2 / 3 / 4 / 5, against 0.38 ms with a gather per point.
MAX_BLOCK = 4


def block_side(robot: RobotConfig, config: DWAConfig, cell_floor: CellFloor | None):
    """P, the side of the quad block that holds every (yaw rate, step) segment of the window
    (module docstring), or None when blocks would not pay (P > `MAX_BLOCK`) or the cell size
    is not known statically."""
    if cell_floor is None:
        return None
    speeds = min(2 * robot.a_max * robot.dt, robot.v_max - robot.v_min)
    span = speeds * config.horizon_s / cell_floor.metres
    side = math.floor(span * (1 + 1e-3) + 1e-3) + 2  # the margin covers float rounding
    return side if side <= MAX_BLOCK else None


def _pick(offset, options):
    """``options[offset]`` elementwise, ``offset`` clamped into range (selects only)."""
    out = options[-1]
    for i in range(len(options) - 2, -1, -1):
        out = jnp.where(offset <= i, options[i], out)
    return out


def grid_clearance(
    world: LocalWorld, start_rc, speeds, unit_rc, side: int, radius_m: float, hit_steps: bool
):
    """The clearance of the window grid's arcs, from blocks of ``side`` x ``side`` quads.

    Args:
      world: the `LocalWorld` (its discs are not read).
      start_rc: (row, col) of the robot in `grid_coordinates`.
      speeds: (V,) the grid's speeds, ascending.
      unit_rc: (row, col) displacement per unit speed, each (T, J) [cells per m/s] for the
        grid's yaw rates at steps 1..T (`gapjax.local.predict`'s per-yaw-rate table).
      side: `block_side`.
      radius_m: subtracted from every point's clearance.
      hit_steps: also return each arc's first step (1..T) with clearance <= 0.

    Returns:
      (lowest, first): (V * J,) smallest clearance [m] over the steps in sample order (speed
      major), and (V * J,) the first touching step (T + 1 if none), or None.

    Under `jax.vmap` the episodes of a batch are read one after another (`jax.lax.map`):
    vmapped, XLA runs every operation over the whole batch, whose (V, T, J) arrays then
    leave the core's caches (about 2x slower per episode at batch 16, docs/decisions.md).
    Differentiable (forward and reverse) through its plain, vmappable twin.
    """
    fn = _batched_by_map(world.clearance_m.shape, side, float(radius_m), hit_steps)
    return fn(world.corners, start_rc, speeds, unit_rc)


@functools.cache
def _batched_by_map(shape: tuple[int, int], side: int, radius_m: float, hit_steps: bool):
    """`grid_clearance` for one map shape and static settings: a `jax.custom_jvp` (tangents
    from `_blocks` itself) over a `jax.custom_batching.custom_vmap` (a batch through
    `jax.lax.map`): a custom_vmap function alone cannot be linearized inside a vmap."""

    def plain(corners, start_rc, speeds, unit_rc):
        return _blocks(corners, shape, start_rc, speeds, unit_rc, side, radius_m, hit_steps)

    @jax.custom_batching.custom_vmap
    def one_by_one(*args):
        return plain(*args)

    @one_by_one.def_vmap
    def _rule(axis_size, in_batched, *args):
        leaves, tree = jax.tree.flatten(args)
        flags = jax.tree.leaves(in_batched)
        batched = [x for x, b in zip(leaves, flags, strict=True) if b]

        def one(sliced):
            rest = iter(sliced)
            merged = [next(rest) if b else x for x, b in zip(leaves, flags, strict=True)]
            return plain(*jax.tree.unflatten(tree, merged))

        out = jax.lax.map(one, batched)
        return out, jax.tree.map(lambda _: True, out)

    @jax.custom_jvp
    def fn(*args):
        return one_by_one(*args)

    @fn.defjvp
    def _jvp(primals, tangents):
        return fn(*primals), jax.jvp(plain, primals, tangents)[1]

    return fn


def _blocks(corners, shape, start_rc, speeds, unit_rc, side, radius_m, hit_steps):
    """`grid_clearance` of one episode, ``corners`` the world's `LocalWorld.corners`."""
    height, width = shape
    (row0, col0), (unit_r, unit_c) = start_rc, unit_rc
    ends = jnp.stack([speeds[0], speeds[-1]])[:, None, None]  # the segments' two ends
    base_r = jnp.min(on_ring(row0 + ends * unit_r, height)[1], axis=0)  # (T, J)
    base_c = jnp.min(on_ring(col0 + ends * unit_c, width)[1], axis=0)

    # the block's (side + 1)^2 values of the ring-padded field, (T, J) each, in one gather:
    # value (a, b) is at (base_r + a, base_c + b), corner k of quad (i, j) at
    # 4 (i (W + 1) + j) + k
    offsets = jnp.arange(side + 1, dtype=base_r.dtype)[:, None, None, None]
    r = (base_r + offsets)[:, None]  # (side + 1, 1, T, J)
    c = (base_c + offsets)[None, :]  # (1, side + 1, T, J)
    quad = _capped(r, height) * (width + 1) + _capped(c, width)
    corner = (r > height).astype(jnp.uint32) * 2 + (c > width).astype(jnp.uint32)
    values = take(corners.reshape(-1), quad * 4 + corner)  # (side + 1, side + 1, T, J)
    block = [[values[a, b] for b in range(side + 1)] for a in range(side + 1)]
    v = speeds[:, None, None]
    (row, r0), (col, c0) = on_ring(row0 + v * unit_r, height), on_ring(col0 + v * unit_c, width)
    dr, dc = r0 - base_r, c0 - base_c  # (V, T, J), in [0, side)
    left = [_pick(dc, line[:side]) for line in block]
    right = [_pick(dc, line[1:]) for line in block]
    corner_values = (
        _pick(dr, left[:side]),
        _pick(dr, right[:side]),
        _pick(dr, left[1:]),
        _pick(dr, right[1:]),
    )
    clear = bilinear(row - r0, col - c0, *corner_values) - radius_m  # (V, T, J)
    # the minimum over T as a chain of elementwise minima: XLA:CPU vectorizes that across
    # the (V, J) samples, and emits a reduce over the middle axis as a scalar loop
    steps = [clear[:, t] for t in range(clear.shape[1])]
    lowest = functools.reduce(jnp.minimum, steps).reshape(-1)
    if not hit_steps:
        return lowest, None
    first = jnp.full(steps[0].shape, len(steps) + 1, jnp.int32)
    for t in range(len(steps) - 1, -1, -1):
        first = jnp.where(steps[t] <= 0, t + 1, first)
    return lowest, first.reshape(-1)


def _capped(index, cells: int):
    """A float quad index capped at ``cells``, as uint32."""
    return jnp.where(index < cells, index, cells).astype(jnp.uint32)
