"""Tests of gapjax.gaps (and the labelling of gapjax.core) against a loop oracle,
scipy.ndimage and hand-made / real maps."""

import dataclasses
import functools
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import ndimage

from gapjax.core import Status, label_components, label_disjoint
from gapjax.gaps import BORDER_LABEL, GapConfig, gap_map, obstacle_labels, regions_to_records
from gapjax.maps.grid import cell_to_world, make_grid
from gapjax.maps.loaders import load_map
from gapjax.testing import oracle_gap_map, scipy_gap_map
from gapjax.testing.data import MPD_FILES, mpd_crops

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _cfg(max_gap=6.0, min_passable=1.5, **kw):
    return GapConfig(max_gap_cells=max_gap, min_passable_cells=min_passable, **kw)


def _assert_same(result, reference):
    for name, expected in reference.items():
        actual = np.asarray(getattr(result, name))
        expected = np.asarray(expected)
        assert actual.shape == expected.shape, name
        if actual.dtype.kind == "f":
            np.testing.assert_allclose(actual, expected, atol=1e-12, err_msg=name)
        else:
            np.testing.assert_array_equal(actual, expected, err_msg=name)


def _same_partition(a, b):
    """True when two label maps (-1 = background) are equal up to relabeling."""
    if not np.array_equal(a < 0, b < 0):
        return False
    pairs = set(zip(a[a >= 0].tolist(), b[b >= 0].tolist(), strict=True))
    return len(pairs) == len({p[0] for p in pairs}) == len({p[1] for p in pairs})


# Few (shape, config) pairs, so that the jit cache is reused across hypothesis examples (one
# compile costs 1-3 s here); each example checks a vmapped batch of grids of one shape.
PAIRS = (
    ((12, 12), GapConfig(5.0, 1.5, reading="passage")),
    ((10, 13), GapConfig(6.5, 1.0, reading="literal", max_regions=3, border="obstacle")),
    ((1, 9), GapConfig(4.0, 0.0, reading="passage", max_regions=2, depth_factor=0.6)),
    ((13, 4), GapConfig(3.0, 1.0, reading="passage", max_regions=5, border="obstacle")),
)
BATCH = 6
cases = st.tuples(st.integers(0, len(PAIRS) - 1), st.integers(0, 2**31), st.floats(0.05, 0.6))


def _batch(pair_index, seed, density):
    shape = PAIRS[pair_index][0]
    return np.random.default_rng(seed).random((BATCH, *shape)) < density


@functools.cache
def _batched(config):
    return jax.jit(jax.vmap(functools.partial(gap_map, config=config)))


def _unbatch(result, b):
    return type(result)(*(x[b] for x in result))


# --------------------------------------------------------------------------- labels


@functools.cache
def _batched_labels(connectivity):
    return jax.jit(jax.vmap(lambda m: label_components(m, connectivity)))


@SETTINGS
@given(cases, st.sampled_from([4, 8]))
def test_labels_equal_scipy(case, connectivity):
    masks = _batch(case[0] % 2, *case[1:])
    structure = ndimage.generate_binary_structure(2, 1 if connectivity == 4 else 2)
    labels, counts = _batched_labels(connectivity)(jnp.asarray(masks))
    for mask, lab, n in zip(masks, np.asarray(labels), np.asarray(counts), strict=True):
        expected, count = ndimage.label(mask, structure)
        np.testing.assert_array_equal(lab, expected - 1)  # same raster numbering
        assert int(n) == count


@functools.cache
def _batched_disjoint(connectivity):
    return jax.jit(jax.vmap(lambda a, b: label_disjoint((a, b), connectivity)))


@SETTINGS
@given(cases, st.sampled_from([4, 8]))
def test_disjoint_labels_equal_scipy_per_mask(case, connectivity):
    """Two disjoint masks labelled in one loop: each as scipy labels it alone, even where
    components of the two masks touch (a random split of a random grid)."""
    first = _batch(case[0] % 2, *case[1:])
    second = ~first & (np.random.default_rng(case[1] + 1).random(first.shape) < 0.7)
    structure = ndimage.generate_binary_structure(2, 1 if connectivity == 4 else 2)
    out = _batched_disjoint(connectivity)(jnp.asarray(first), jnp.asarray(second))
    for masks, (labels, counts) in zip((first, second), out, strict=True):
        for mask, lab, n in zip(masks, np.asarray(labels), np.asarray(counts), strict=True):
            expected, count = ndimage.label(mask, structure)
            np.testing.assert_array_equal(lab, expected - 1)
            assert int(n) == count


def test_labels_on_spiral_and_real_map(data_dir):
    occ = np.asarray(load_map(data_dir / "movingai/mapf/maze-128-128-2.map").occupied)
    expected = ndimage.label(occ, np.ones((3, 3)))[0] - 1
    assert _same_partition(np.asarray(obstacle_labels(occ)), expected)
    (occ_labels, _), (free_labels, n_free) = label_disjoint((occ, ~occ), 8)  # hooking path
    np.testing.assert_array_equal(np.asarray(occ_labels), expected)
    free_expected, free_count = ndimage.label(~occ, np.ones((3, 3)))
    np.testing.assert_array_equal(np.asarray(free_labels), free_expected - 1)
    assert int(n_free) == free_count
    spiral = np.zeros((41, 41), bool)  # one long snake: many propagation steps without jumps
    for r in range(0, 21, 2):
        spiral[r, r : 41 - r] = spiral[40 - r, r : 41 - r] = True
        spiral[r : 41 - r, r] = spiral[r + 2 : 41 - r, 40 - r] = True
    expected = ndimage.label(spiral, np.ones((3, 3)))[0] - 1
    np.testing.assert_array_equal(np.asarray(obstacle_labels(spiral)), expected)


# --------------------------------------------------------------------------- oracle parity


@pytest.mark.slow  # the scipy peer and the door tests check the gap map in make test
@SETTINGS
@given(cases)
def test_matches_loop_oracle(case):
    config = PAIRS[case[0]][1]
    grids = _batch(*case)
    result = _batched(config)(jnp.asarray(grids))
    for b, occ in enumerate(grids):
        _assert_same(_unbatch(result, b), oracle_gap_map(occ, config))


@pytest.mark.parametrize("reading", [pytest.param("literal", marks=pytest.mark.slow), "passage"])
def test_matches_scipy_peer_on_mpd_and_movingai(data_dir, reading):
    small = mpd_crops(data_dir / "mpd", 6)
    config = GapConfig.from_robot(small.shape[1:], 1.0, reading=reading, max_regions=16)
    result = _batched(config)(jnp.asarray(small))
    for b, occ in enumerate(small):
        _assert_same(_unbatch(result, b), scipy_gap_map(occ, config))
    room = np.asarray(load_map(data_dir / "movingai/mapf/room-32-32-4.map").occupied)
    config = GapConfig.from_robot(room.shape, 1.0, reading=reading, max_regions=64)
    _assert_same(gap_map(room, config), scipy_gap_map(room, config))


def test_oracle_agrees_with_scipy_peer():
    rng = np.random.default_rng(3)
    for _, config in PAIRS:
        occ = rng.random((15, 17)) < 0.3
        expected = oracle_gap_map(occ, config)
        peer = scipy_gap_map(occ, config)
        for name in expected:
            np.testing.assert_allclose(
                np.asarray(peer[name], float), np.asarray(expected[name], float)
            )


# --------------------------------------------------------------------------- hand-made maps


def _two_blocks(gap=3):
    occ = np.zeros((14, 16), bool)
    occ[3:9, 2:6] = True
    occ[3:9, 6 + gap : 10 + gap] = True
    return occ


@pytest.mark.parametrize("reading", ["literal", "passage"])
def test_two_blocks_one_region_centered(reading):
    g = gap_map(_two_blocks(3), _cfg(reading=reading))
    assert int(g.region_count) == 1
    assert float(g.region_width[0]) == 3.0
    np.testing.assert_allclose(np.asarray(g.region_center_ij[0]), [5.5, 7.0])
    np.testing.assert_allclose(np.abs(np.asarray(g.region_orientation[0])), [1.0, 0.0])
    assert np.asarray(g.gap_mask).sum() == 3 * 6
    labels = np.asarray(g.obstacle_label)
    assert list(np.asarray(g.region_obstacles[0])) == [labels[3, 2], labels[3, 9]]
    assert int(g.status) == Status.OK and not bool(g.overflow)


def _room_with_door(door=3):
    occ = np.zeros((40, 40), bool)
    occ[[0, -1], :] = occ[:, [0, -1]] = True
    occ[10, 10:31] = occ[30, 10:31] = True
    occ[10:31, 10] = occ[10:31, 30] = True
    occ[30, 19 : 19 + door] = False
    return occ


def test_door_in_closed_wall_default_reading():
    occ = _room_with_door(3)
    g = gap_map(occ, GapConfig.from_robot(occ.shape, 1.0))
    assert int(g.region_count) == 1
    assert float(g.region_width[0]) == 3.0
    np.testing.assert_allclose(np.asarray(g.region_center_ij[0]), [30.0, 20.0])
    literal = gap_map(occ, GapConfig.from_robot(occ.shape, 1.0, reading="literal"))
    assert int(literal.region_count) == 0  # both jambs belong to one wall component


def test_middle_point_of_a_bent_corridor_lies_in_the_passage():
    occ = np.ones((30, 30), bool)
    occ[3:6, 3:27] = False  # an L: a 3-cell corridor along rows 3..5, then down cols 24..26
    occ[3:27, 24:27] = False
    g = gap_map(occ, GapConfig.from_robot(occ.shape, 1.0))
    assert int(g.region_count) == 1
    labels = np.asarray(g.region_label)
    centroid = np.round(np.asarray(g.region_center_ij[0])).astype(int)
    assert labels[tuple(centroid)] < 0  # the centroid is in the rock beside the bend
    middle = np.asarray(g.region_middle_ij[0])
    np.testing.assert_array_equal(middle, np.round(middle))  # the middle of a 3-cell run
    assert labels[tuple(middle.astype(int))] == 0
    offset = np.asarray(g.gap_middle_offset)
    np.testing.assert_array_equal(offset[3, 10], [1.0, 0.0])  # row 3 -> the run's middle row 4
    np.testing.assert_array_equal(offset[20, 26], [0.0, -1.0])
    np.testing.assert_array_equal(offset[~np.asarray(g.gap_mask)], 0.0)


def test_narrow_corridor_is_one_region_along_it():
    occ = np.zeros((30, 40), bool)
    occ[[0, -1], :] = occ[:, [0, -1]] = True
    occ[12, 5:35] = occ[16, 5:35] = True  # corridor rows 13..15, width 3
    g = gap_map(occ, GapConfig.from_robot(occ.shape, 1.0))
    corridor = g.region_label[14, 20]
    assert int(corridor) >= 0
    region = np.asarray(g.region_label) == int(corridor)
    assert region[13:16, 8:32].all()
    assert float(g.region_width[corridor]) == 3.0
    np.testing.assert_allclose(np.abs(np.asarray(g.region_orientation[corridor])), [0.0, 1.0])


def test_empty_map_and_full_map_have_no_gap():
    for occ in (np.zeros((9, 7), bool), np.ones((5, 6), bool)):
        g = gap_map(occ, _cfg())
        assert not np.asarray(g.gap_mask).any()
        assert int(g.region_count) == 0 and not np.asarray(g.region_valid).any()
        assert (np.asarray(g.region_label) == -1).all()


def test_shallow_notch_and_room_corners_are_no_gap():
    occ = np.zeros((30, 30), bool)
    occ[[0, -1], :] = occ[:, [0, -1]] = True
    occ[10:20, 8:22] = True
    occ[10, 13:16] = False  # notch 3 wide, 1 deep in the block's top side
    occ[10:12, 18:20] = False  # notch 2 wide, 2 deep
    g = gap_map(occ, GapConfig.from_robot(occ.shape, 1.0))
    assert not np.asarray(g.gap_mask).any()


def test_gap_narrower_than_min_passable_is_no_gap():
    assert int(gap_map(_two_blocks(1), _cfg(min_passable=1.5)).region_count) == 0
    assert int(gap_map(_two_blocks(2), _cfg(min_passable=1.5)).region_count) == 1
    assert int(gap_map(_two_blocks(4), _cfg(max_gap=3.5)).region_count) == 0


def test_diagonal_gap():
    occ = np.zeros((16, 16), bool)
    occ[2:7, 2:7] = True
    occ[9:14, 9:14] = True  # corners (6, 6) and (9, 9): 2 free cells on the diagonal
    g = gap_map(occ, _cfg(max_gap=3.0, min_passable=1.0))
    assert int(g.region_count) == 1
    assert float(g.region_width[0]) == pytest.approx(2 * np.sqrt(2))
    np.testing.assert_allclose(np.asarray(g.region_orientation[0]), [np.sqrt(0.5)] * 2)
    assert bool(g.gap_mask[7, 7]) and bool(g.gap_mask[8, 8])
    assert int(g.gap_orientation[7, 7]) == 1


def test_border_obstacle_option():
    occ = np.zeros((10, 12), bool)
    occ[4:6, 0:9] = True  # a wall from the left edge, 3-cell opening at the right edge
    g_open = gap_map(occ, _cfg(max_gap=4.0))
    g_wall = gap_map(occ, _cfg(max_gap=4.0, border="obstacle"))
    assert not np.asarray(g_open.gap_mask)[4:6, 9:].any()
    assert np.asarray(g_wall.gap_mask)[4:6, 9:].all()
    k = int(g_wall.region_label[4, 10])
    assert BORDER_LABEL in np.asarray(g_wall.region_obstacles[k]).tolist()


def test_overflow_is_reported():
    occ = np.zeros((12, 30), bool)
    for c in range(2, 25, 5):
        occ[3:9, c : c + 2] = True  # 5 blocks -> 4 gaps of width 3
    g = gap_map(occ, _cfg(max_regions=2))
    assert int(g.region_count) == 4 and bool(g.overflow) and int(g.status) == Status.REGION_OVERFLOW
    assert np.asarray(g.region_valid).all()
    assert set(np.unique(np.asarray(g.region_label)).tolist()) == {-1, 0, 1}
    assert np.asarray(g.gap_mask).sum() > np.asarray(g.region_cells).sum()


# --------------------------------------------------------------------------- equivariance


@SETTINGS
@given(cases, st.integers(1, 3))
def test_transpose_and_rotation_equivariance(case, quarter_turns):
    config = PAIRS[case[0] % 2][1]  # a square and a non-square shape: few compiles
    grids = _batch(case[0] % 2, *case[1:])
    base = _batched(config)(jnp.asarray(grids))
    rot = functools.partial(np.rot90, k=quarter_turns, axes=(1, 2))
    for transform in (lambda x: np.swapaxes(x, 1, 2), rot):
        moved = _batched(config)(jnp.asarray(np.ascontiguousarray(transform(grids))))
        np.testing.assert_array_equal(
            np.asarray(moved.gap_mask), transform(np.asarray(base.gap_mask))
        )
        np.testing.assert_allclose(
            np.asarray(moved.gap_width), transform(np.asarray(base.gap_width))
        )
        np.testing.assert_array_equal(np.asarray(moved.region_count), np.asarray(base.region_count))
        for b in range(len(grids)):
            assert _same_partition(
                np.asarray(moved.obstacle_label[b]), transform(np.asarray(base.obstacle_label))[b]
            )


# --------------------------------------------------------------------------- real maps


def _wall_openings(occ):
    """Openings of an MPD map's vertical wall, found independently: (rows, cols) per opening."""
    wall_cols = np.flatnonzero(occ.mean(axis=0) > 0.5)
    open_rows = ~occ[:, wall_cols].any(axis=1)
    labels, n = ndimage.label(open_rows)
    return [(np.flatnonzero(labels == r + 1), wall_cols) for r in range(n)]


@pytest.mark.parametrize("name", MPD_FILES)
@pytest.mark.parametrize("reading", ["literal", "passage"])
def test_mpd_wall_openings_are_regions(data_dir, name, reading):
    with np.load(data_dir / "mpd" / name) as data:
        maps = data["arr_8"][::5] < 0.5  # 20 test-split maps
    found = 0
    for occ in maps:
        config = GapConfig.from_robot(occ.shape, 1.0, reading=reading)
        g = gap_map(occ, config)
        labels = np.asarray(g.region_label)
        for rows, cols in _wall_openings(occ):
            width = len(rows)
            if not config.min_passable_cells <= width <= config.max_gap_cells:
                continue
            if rows[0] == 0 or rows[-1] == occ.shape[0] - 1:
                continue  # open to the map edge: no obstacle on that side
            inside = labels[np.ix_(rows, cols)]
            assert (inside >= 0).all() and len(np.unique(inside)) == 1
            assert float(g.region_width[inside[0, 0]]) == width
            found += 1
    assert found >= 15


ROS_GAPS = {  # (row, col) a person sees as a passage: between shelves / between pillars
    "depot": [(219, 305), (197, 337), (219, 370), (240, 338)],
    "tb3_sandbox": [(161, 190), (172, 200), (183, 190), (205, 190)],
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(ROS_GAPS))
def test_ros_passages_found(data_dir, name):
    grid = load_map(data_dir / "ros" / f"{name}.yaml")
    occ = np.asarray(grid.occupied)
    config = GapConfig.from_metres(occ.shape, float(grid.resolution), 0.3, max_regions=256)
    g = gap_map(occ, config)
    for cell in ROS_GAPS[name]:
        assert bool(g.gap_mask[cell]) and int(g.region_label[cell]) >= 0, cell
        assert config.min_passable_cells <= float(g.gap_width[cell]) <= config.max_gap_cells


# --------------------------------------------------------------------------- transforms


def _vmap_batch():
    rng = np.random.default_rng(7)
    batch = rng.random((4, 5, 6)) < 0.35
    batch[0, :, 2] = True
    batch[0, 2, 2] = False
    config = _cfg(5.0, 1.0, max_regions=4)
    return batch, config, jax.vmap(functools.partial(gap_map, config=config))(jnp.asarray(batch))


@pytest.mark.slow  # op by op: ~10 s; the vmap and the single maps below stay in make test
def test_jit_equals_eager():
    batch, config, batched = _vmap_batch()
    with jax.disable_jit():
        eager = gap_map(batch[0], config)
    for name in eager._fields:
        np.testing.assert_array_equal(
            np.asarray(getattr(batched, name))[0], np.asarray(getattr(eager, name))
        )


def test_vmap_equals_loop():
    batch, config, batched = _vmap_batch()
    for b, occ in enumerate(batch):
        single = gap_map(occ, config)
        for name in single._fields:
            np.testing.assert_array_equal(
                np.asarray(getattr(batched, name))[b],
                np.asarray(getattr(single, name)),
                err_msg=name,
            )


@pytest.mark.slow
def test_nested_vmap_matches_loop():
    rng = np.random.default_rng(8)
    batch = rng.random((2, 3, 9, 10)) < 0.35
    config = _cfg(5.0, 1.0, max_regions=4)
    fn = jax.vmap(jax.vmap(functools.partial(gap_map, config=config)))
    out = fn(jnp.asarray(batch))
    np.testing.assert_array_equal(
        np.asarray(out.region_label[1, 2]), np.asarray(gap_map(batch[1, 2], config).region_label)
    )


def test_no_retrace_on_new_grid_of_same_shape():
    traces = []
    config = _cfg(max_regions=3)

    @jax.jit
    def counted(occ):
        traces.append(1)
        return gap_map(occ, config)

    rng = np.random.default_rng(9)
    counted(jnp.asarray(rng.random((12, 12)) < 0.3))
    counted(jnp.asarray(rng.random((12, 12)) < 0.5))
    assert len(traces) == 1


def test_float32_mode_matches_float64():
    occ = _room_with_door(4)
    config = GapConfig.from_robot(occ.shape, 1.0)
    ref = gap_map(occ, config)
    with jax.enable_x64(False):
        low = gap_map(jnp.asarray(occ), config)
        assert low.gap_width.dtype == jnp.float32
    np.testing.assert_array_equal(np.asarray(low.gap_mask), np.asarray(ref.gap_mask))
    np.testing.assert_allclose(np.asarray(low.region_center_ij), np.asarray(ref.region_center_ij))


# --------------------------------------------------------------------------- API


def test_config_helpers_and_validation():
    config = GapConfig.from_robot((30, 60), 2.0)
    assert config.max_gap_cells == 10.0 and config.min_passable_cells == 3.0
    metres = GapConfig.from_metres((200, 200), 0.05, 0.5)
    assert metres.max_gap_cells == pytest.approx(200 / 6) and metres.min_passable_cells == 15.0
    assert GapConfig.from_metres((200, 200), 0.05, 0.5, max_gap_m=1.0).max_gap_cells == 20.0
    hash(config)
    with pytest.raises(ValueError, match="reading"):
        _cfg(reading="nearby")
    with pytest.raises(ValueError, match="min_passable_cells <= max_gap_cells"):
        _cfg(max_gap=1.0, min_passable=2.0)
    with pytest.raises(ValueError, match="max_regions"):
        _cfg(max_regions=0)
    with pytest.raises(ValueError, match="robot_width_cells"):
        GapConfig.from_robot((10, 10), 0.0)
    with pytest.raises(ValueError, match="one non-empty"):
        gap_map(np.zeros((2, 3, 4), bool), config)
    with pytest.raises(ValueError, match="connectivity"):
        label_components(np.zeros((3, 3), bool), 6)
    assert dataclasses.replace(config, border="obstacle").border == "obstacle"


def test_regions_to_records():
    g = gap_map(_two_blocks(3), _cfg())
    records = regions_to_records(g)
    assert len(records) == 1
    rec = json.loads(json.dumps(records[0]))
    # the middle of a narrowest cross-section (rows 5 and 6 tie: the first), not the centroid
    assert rec["center"] == [7.0, 5.0] and rec["centroid"] == [7.0, 5.5]
    assert rec["width"] == 3.0 and rec["cells"] == 18
    assert rec["orientation"] == [1.0, 0.0]
    batched = jax.vmap(functools.partial(gap_map, config=_cfg()))(jnp.stack([_two_blocks()] * 2))
    with pytest.raises(ValueError, match="one GapMap"):
        regions_to_records(batched)


def test_plot_gap_map_draws_regions():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gapjax.plot.gaps import plot_gap_map

    occ = _two_blocks(3)
    g = gap_map(occ, _cfg())
    fig, ax = plt.subplots()
    grid = make_grid(occ, 0.25)
    plot_gap_map(ax, grid, g)
    assert len(ax.images) == 1 and len(ax.texts) == 1
    middle = np.asarray(cell_to_world(grid, np.array([5.0, 7.0])))  # the middle point, metres
    np.testing.assert_allclose(ax.lines[0].get_xydata(), [middle])
    assert ax.get_xlim() == (0.0, occ.shape[1] * 0.25)
    plt.close(fig)
