"""Grid transforms, distance field and inflation against scipy/numpy references."""

import jax
import numpy as np
import pytest
import scipy.ndimage as ndi
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gapjax.maps.grid import distance_field, inflate, make_grid, reachable, square_distance_field

# a few fixed shapes (thin, square, odd) so that jit compiles once per shape
SHAPES = st.sampled_from([(1, 1), (1, 7), (6, 1), (9, 11)])
grids = SHAPES.flatmap(lambda shape: arrays(bool, shape, elements=st.booleans()))
jit_distance_field = jax.jit(distance_field)
jit_square_distance_field = jax.jit(square_distance_field)
jit_reachable = jax.jit(reachable)


@settings(max_examples=60, deadline=None)
@given(grids)
def test_distance_field_matches_scipy(occupied):
    if not occupied.any():
        occupied[0, 0] = True
    expected = ndi.distance_transform_edt(~occupied)
    np.testing.assert_allclose(np.asarray(jit_distance_field(occupied)), expected, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(grids)
def test_square_distance_field_matches_brute_force(occupied):
    """Distance from each centre to the nearest obstacle square, by brute force over every
    obstacle cell: per axis the gap max(|offset| - 1/2, 0)."""
    if not occupied.any():
        occupied[0, 0] = True
    rows, cols = np.nonzero(occupied)
    i, j = np.indices(occupied.shape)
    gap_i = np.maximum(np.abs(i[..., None] - rows) - 0.5, 0.0)
    gap_j = np.maximum(np.abs(j[..., None] - cols) - 0.5, 0.0)
    expected = np.min(np.hypot(gap_i, gap_j), axis=-1)
    got = np.asarray(jit_square_distance_field(occupied))
    np.testing.assert_allclose(got, expected, atol=1e-9)
    assert np.all(got[occupied] == 0)


def test_distance_field_jit_equals_eager_and_vmap_equals_loop():
    rng = np.random.default_rng(1)
    batch = rng.random((5, 20, 17)) < 0.1
    batch[:, 0, 0] = True
    jitted = jax.jit(distance_field)
    batched = np.asarray(jax.vmap(distance_field)(batch))
    for k in range(len(batch)):
        eager = np.asarray(distance_field(batch[k]))
        np.testing.assert_allclose(np.asarray(jitted(batch[k])), eager, atol=1e-12)
        np.testing.assert_allclose(batched[k], eager, atol=1e-12)


def test_distance_field_without_obstacles_is_finite():
    field = np.asarray(distance_field(np.zeros((6, 9), dtype=bool)))
    assert np.all(np.isfinite(field)) and np.all(field > 9)


@pytest.mark.parametrize("radius", [0.0, 0.3, 1.0, 1.5, 2.3])
@pytest.mark.parametrize("reach", ["centres", "squares"])
def test_inflate_matches_brute_force_disc(radius, reach):
    rng = np.random.default_rng(2)
    occupied = rng.random((15, 13)) < 0.08
    rows, cols = np.nonzero(occupied)
    ii, jj = np.indices(occupied.shape)
    d2 = (ii[..., None] - rows) ** 2 + (jj[..., None] - cols) ** 2
    reach_cells = radius + (np.sqrt(0.5) if reach == "squares" else 0.0)
    expected = (d2 <= reach_cells**2 + 1e-9).any(axis=-1)
    np.testing.assert_array_equal(np.asarray(inflate(occupied, radius, reach)), expected)


def test_square_inflation_keeps_every_point_of_a_free_cell_centre_disc_off_obstacles():
    # a disc of the radius at a free cell's centre never overlaps an obstacle square
    rng = np.random.default_rng(5)
    occupied = rng.random((12, 12)) < 0.1
    radius = 0.8
    free = ~np.asarray(inflate(occupied, radius))
    rows, cols = np.nonzero(occupied)
    for i, j in zip(*np.nonzero(free), strict=True):
        dr = np.maximum(np.abs(i - rows) - 0.5, 0.0)
        dc = np.maximum(np.abs(j - cols) - 0.5, 0.0)
        assert np.all(np.hypot(dr, dc) > radius)


@settings(max_examples=40, deadline=None)
@given(grids, st.data())
def test_reachable_matches_scipy_label(occupied, data):
    free = ~occupied
    assume(free.any())
    cells = np.argwhere(free)
    seed = cells[data.draw(st.integers(0, len(cells) - 1))]
    labels, _ = ndi.label(free)  # 4-connectivity by default
    expected = labels == labels[tuple(seed)]
    np.testing.assert_array_equal(np.asarray(jit_reachable(free, seed)), expected)


def test_make_grid_rejects_bad_input():
    with pytest.raises(ValueError, match="2-D"):
        make_grid(np.zeros(3))
    with pytest.raises(ValueError, match="resolution"):
        make_grid(np.zeros((2, 2)), resolution=float("nan"))
    with pytest.raises(ValueError, match="origin"):
        make_grid(np.zeros((2, 2)), origin_xy=(0.0, float("inf")))


def test_world_cell_transforms_invert_each_other():
    from gapjax.maps.grid import cell_to_world, world_to_cell, world_to_cell_float

    grid = make_grid(np.zeros((7, 5)), resolution=0.2, origin_xy=(-1.0, 3.0))
    cells = np.stack(np.indices((7, 5)), axis=-1).reshape(-1, 2)
    world = cell_to_world(grid, cells)
    np.testing.assert_allclose(np.asarray(world_to_cell_float(grid, world)), cells, atol=1e-5)
    np.testing.assert_array_equal(np.asarray(world_to_cell(grid, world)), cells)
    # the top-left cell's centre: half a cell right of the origin, 6.5 cells above it
    np.testing.assert_allclose(np.asarray(world[0]), [-0.9, 3.0 + 6.5 * 0.2], atol=1e-6)
