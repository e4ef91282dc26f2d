"""The arcs' clearance read from blocks (gapjax.local.blocks) against one lookup per point:
the same values, hits, vmapped batches and gradients, and the cell floors that choose it."""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import predict_jit, window_samples_jit

from gapjax.local import DWAConfig, RobotConfig, RobotState, local_world, predict, window_samples
from gapjax.local.blocks import MAX_BLOCK, block_side
from gapjax.local.world import CellFloor, cell_floor_of
from gapjax.maps import make_grid

ROBOT = RobotConfig()
BRAKING = DWAConfig(num_v=9, num_w=11, horizon_steps=12, admissibility="braking")
POINTS = dataclasses.replace(BRAKING, lookup="points")
# span = 0.2 m/s x 2 s / floor: just under one cell (side 2), then sides 3 and 4; 1 m: side 2
RESOLUTIONS = (2 ** (-5 / 4), 1 / 3, 0.25, 0.2, 1.0)


def _states(rng, res: float, shape, count: int):
    """Random states over the map and a little beyond it, a third of them heading along an
    axis with a yaw rate near 0 (segments as long as the bound allows along one axis)."""
    states = []
    for k in range(count):
        xy = res * rng.uniform(-2.0, np.array(shape[::-1]) + 2.0)
        axis = k % 3 == 0
        yaw = rng.integers(0, 4) * np.pi / 2 if axis else rng.uniform(-np.pi, np.pi)
        w = rng.normal(0.0, 1e-3) if axis else rng.uniform(-1.5, 1.5)
        states.append(RobotState.make(xy, yaw, rng.uniform(0.05, 0.95), w))
    return states


def _world(rng, res: float, shape=(21, 17)):
    return local_world(make_grid(rng.random(shape) < 0.25, res))


@pytest.mark.parametrize("res", RESOLUTIONS)
def test_blocks_give_the_point_lookups_clearance_and_hits(res):
    rng = np.random.default_rng(int(res * 1000))
    world = _world(rng, res)
    assert block_side(ROBOT, BRAKING, world.cell_floor) is not None  # blocks are used

    @jax.jit
    def both(state):
        samples = window_samples(state, ROBOT, BRAKING)
        return (
            predict(state, samples, world, ROBOT, BRAKING),
            predict(state, samples, world, ROBOT, POINTS),
        )

    touched = 0
    for state in _states(rng, res, world.clearance_m.shape, 24):
        blocks, points = both(state)
        np.testing.assert_allclose(blocks.clearance_m, points.clearance_m, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(blocks.hit_distance_m, points.hit_distance_m)
        touched += int(np.isfinite(np.asarray(points.hit_distance_m)).any())
    assert touched > 3  # arcs that hit obstacles were compared, not only free ones


@pytest.mark.slow  # the point-lookup comparisons above and below stay in make test
def test_a_vmapped_batch_and_its_gradients_equal_the_point_lookups():
    rng = np.random.default_rng(5)
    worlds = [_world(rng, 1 / 3) for _ in range(3)]
    world = jax.tree.map(lambda *x: jnp.stack(x), *worlds)
    states = _states(rng, 1 / 3, (21, 17), 3)
    state = jax.tree.map(lambda *x: jnp.stack(x), *states)

    def smooth(config):
        def one(s, w):  # a differentiable summary of every arc's clearance
            samples = window_samples(s, ROBOT, config)
            return jnp.sum(jax.nn.softplus(predict(s, samples, w, ROBOT, config).clearance_m))

        return one

    for fn in (lambda c: jax.vmap(smooth(c)), lambda c: jax.vmap(jax.grad(smooth(c)))):
        blocks, points = jax.jit(fn(BRAKING))(state, world), jax.jit(fn(POINTS))(state, world)
        for a, b in zip(jax.tree.leaves(blocks), jax.tree.leaves(points), strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-12)
    grads = jax.vmap(jax.grad(smooth(BRAKING)))(state, world)
    assert float(jnp.max(jnp.abs(grads.xy))) > 0  # the clearance moves with the position
    # reverse mode through a vmapped program: one gradient of the whole batch
    total = jax.grad(lambda s: jnp.sum(jax.vmap(smooth(BRAKING))(s, world)))(state)
    np.testing.assert_allclose(total.xy, grads.xy, rtol=1e-10, atol=1e-12)


def test_the_block_side_follows_the_cell_floor():
    config = DWAConfig(horizon_s=2.0, horizon_steps=20)  # the robot's window spans 0.2 m/s
    assert block_side(ROBOT, config, CellFloor(1.0)) == 2
    assert block_side(ROBOT, config, cell_floor_of(1 / 3)) == 3
    assert block_side(ROBOT, config, cell_floor_of(0.2)) == 4
    assert block_side(ROBOT, config, cell_floor_of(0.05)) is None  # a gather per point pays
    assert block_side(ROBOT, config, None) is None
    slow = dataclasses.replace(ROBOT, v_max=0.05)  # the speed limit narrows the window
    assert block_side(slow, config, cell_floor_of(0.05)) == 4
    for side in range(2, MAX_BLOCK + 1):  # the floor just above a side's bound keeps it
        floor = 0.4 / (side - 1 - 0.01)
        assert block_side(ROBOT, config, CellFloor(floor)) == side


def test_cell_floors_lie_on_a_ladder_below_the_resolution():
    rng = np.random.default_rng(0)
    for res in [*rng.uniform(0.01, 3.0, 200), 0.25, 1.0, 2 ** (-5 / 4)]:
        floor = cell_floor_of(float(res)).metres
        assert res * 2 ** (-1 / 4) < floor <= res
        k = 4 * math.log2(floor)
        assert abs(k - round(k)) < 1e-6 or floor == res
    assert cell_floor_of(0.3) == cell_floor_of(0.31)  # nearby resolutions share programs
    with pytest.raises(ValueError, match="positive"):
        cell_floor_of(0.0)


def test_worlds_with_discs_look_every_point_up():
    from gapjax.local import make_discs

    grid = make_grid(np.zeros((12, 12), bool), 1 / 3)  # an empty map: only the disc is near
    discs = make_discs([(2.6, 2.0, 2.6, 3.0, 0.1, 0.3)])  # just ahead of the robot
    world = local_world(grid, discs=discs)
    state = RobotState.make((2.0, 2.0), 0.3, 0.5, 0.0)
    samples = window_samples_jit(state, ROBOT, BRAKING)
    blocks = predict_jit(state, samples, world, ROBOT, BRAKING)
    points = predict_jit(state, samples, world, ROBOT, POINTS)
    np.testing.assert_array_equal(blocks.clearance_m, points.clearance_m)
    static = predict_jit(state, samples, world._replace(discs=None, time_s=None), ROBOT, BRAKING)
    assert float(jnp.max(static.clearance_m - blocks.clearance_m)) > 0.5  # the disc is seen
