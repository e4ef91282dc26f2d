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


def _square_distances(occupied, points):
    """(P,) distance from each point (P, 2) to the nearest obstacle cell's square, by brute
    force over every obstacle cell."""
    cells = np.argwhere(occupied)
    gap = np.maximum(np.abs(points[:, None, :] - cells[None]) - 0.5, 0.0)
    return np.min(np.hypot(gap[..., 0], gap[..., 1]), axis=-1)


@pytest.mark.parametrize("radius", [0.0, 0.3, 1.0, 1.5, 2.3])
@pytest.mark.parametrize("reach", ["centres", "squares"])
def test_inflate_by_centres_matches_brute_force_disc(radius, reach):
    rng = np.random.default_rng(2)
    occupied = rng.random((15, 13)) < 0.08
    rows, cols = np.nonzero(occupied)
    ii, jj = np.indices(occupied.shape)
    d2 = (ii[..., None] - rows) ** 2 + (jj[..., None] - cols) ** 2
    reach_cells = radius + (np.sqrt(0.5) if reach == "squares" else 0.0)
    expected = (d2 <= reach_cells**2 + 1e-9).any(axis=-1)
    np.testing.assert_array_equal(np.asarray(inflate(occupied, radius, reach)), expected)


@pytest.mark.parametrize("seed", range(6))
def test_exact_inflation_matches_a_brute_force_disc_test(seed):
    """Free iff the disc at the centre overlaps no obstacle square, on random maps and radii
    (radii on the lattice's half-cell distances included: a disc that touches is free)."""
    rng = np.random.default_rng(seed)
    occupied = rng.random((14, 17)) < rng.uniform(0.03, 0.2)
    occupied[rng.integers(14), rng.integers(17)] = True
    centres = np.argwhere(np.ones(occupied.shape, bool)).astype(float)
    clearance = _square_distances(occupied, centres).reshape(occupied.shape)
    for radius in [0.0, 0.5, 1.0, 1.5, float(np.sqrt(1.25)), *rng.uniform(0, 4, 4)]:
        expected = occupied | (clearance < radius)
        got = np.asarray(inflate(occupied, radius))
        np.testing.assert_array_equal(got, expected, err_msg=f"radius {radius}")


@pytest.mark.parametrize("seed", range(4))
def test_exact_inflation_keeps_every_point_between_free_centres(seed):
    """Every point of a unit square whose four corner centres are free keeps the radius (so
    do moves between free neighbours and boxes of free cells), sampled densely."""
    rng = np.random.default_rng(10 + seed)
    occupied = rng.random((12, 12)) < 0.12
    radius = float(rng.uniform(0.3, 2.0))
    free = ~np.asarray(inflate(occupied, radius))
    corners = free[:-1, :-1] & free[1:, :-1] & free[:-1, 1:] & free[1:, 1:]
    offsets = np.stack(np.meshgrid(*[np.linspace(0, 1, 9)] * 2, indexing="ij"), -1).reshape(-1, 2)
    for i, j in np.argwhere(corners):
        points = np.array([i, j], float) + offsets
        assert np.all(_square_distances(occupied, points) >= radius - 1e-9)


@pytest.mark.parametrize("width_cells", [3, 5, 7])
def test_a_robot_that_fits_a_passage_by_one_centimetre_is_free_in_it(width_cells):
    """A wall with a door of ``width_cells`` cells at 0.1 m: a robot 1 cm narrower than the
    door keeps a free lane through its middle; 1 cm wider, the door is closed (a 'squares'
    inflation closes it for the narrower robot too)."""
    resolution = 0.1
    occupied = np.zeros((21, 15), bool)
    occupied[10] = True
    occupied[10, 2 : 2 + width_cells] = False
    middle = 2 + width_cells // 2
    door_m = width_cells * resolution
    fits = inflate(occupied, (door_m / 2 - 0.005) / resolution)
    assert not np.asarray(fits)[10, middle]
    assert np.asarray(reachable(~fits, np.array([0, middle])))[20, middle]
    too_wide = np.asarray(inflate(occupied, (door_m / 2 + 0.005) / resolution))
    assert too_wide[10].all()
    squares = np.asarray(inflate(occupied, (door_m / 2 - 0.005) / resolution, "squares"))
    assert squares[10].all()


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
