"""Paper scenario reconstructions, generators and batching."""

import jax
import numpy as np
import pytest
import scipy.ndimage as ndi

from gapjax import maps as sc


def _connected(occupied, start, goal):
    labels, _ = ndi.label(~occupied)  # 4-connected free components, independent of gapjax
    return labels[tuple(start)] != 0 and labels[tuple(start)] == labels[tuple(goal)]


@pytest.mark.parametrize("number", [1, 2, 3, 4])
def test_paper_scenarios_are_30x30_with_free_connected_ends(number):
    s = sc.paper_scenario(number)
    occupied = np.asarray(s.grid.occupied)
    assert occupied.shape == (30, 30)
    assert occupied[0].all() and occupied[-1].all() and occupied[:, 0].all()
    assert _connected(occupied, np.asarray(s.start_ij), np.asarray(s.goal_ij))
    assert float(s.grid.resolution) == pytest.approx(1 / 3)


def test_scenario_four_has_three_walls_with_one_narrow_gap_each():
    occupied = np.asarray(sc.paper_scenario(4).grid.occupied)
    for col in (7, 14, 21):
        free_rows = np.flatnonzero(~occupied[1:-1, col])
        assert len(free_rows) == 3 and np.ptp(free_rows) == 2  # one 3-cell opening


GENERATORS = [
    (sc.narrow_gap_walls, sc.NarrowGapConfig()),
    (sc.narrow_gap_walls, sc.NarrowGapConfig(height=40, width=50, num_walls=5, gap_multiple=1.5)),
    (sc.random_field, sc.RandomFieldConfig()),
    (sc.rooms_with_doors, sc.RoomsConfig()),
    (sc.rooms_with_doors, sc.RoomsConfig(height=41, width=33, rooms_y=3, rooms_x=2)),
    (sc.corridor_maze, sc.MazeConfig()),
    (sc.cluttered_field, sc.ClutterConfig()),
]


def _disc_blocked(occupied, radius_cells):
    """Cells whose centre lies within ``radius_cells`` of an obstacle cell's square, by a
    loop over the obstacle cells (exact inflation, independent of gapjax)."""
    cells = np.argwhere(np.ones(occupied.shape, bool))
    nearest = np.full(len(cells), np.inf)
    for obstacle in np.argwhere(occupied):
        gap = np.maximum(np.abs(cells - obstacle) - 0.5, 0.0)
        nearest = np.minimum(nearest, np.hypot(gap[:, 0], gap[:, 1]))
    return (nearest < radius_cells).reshape(occupied.shape)


@pytest.mark.parametrize("generator,config", GENERATORS)
def test_generators_are_deterministic_free_and_connected(generator, config):
    keys = jax.random.split(jax.random.key(7), 8)
    batched = jax.jit(jax.vmap(lambda k: generator(k, config)))
    batch, ok = batched(keys)
    again, _ = batched(keys)
    np.testing.assert_array_equal(np.asarray(batch.grid.occupied), np.asarray(again.grid.occupied))
    occupied = np.asarray(batch.grid.occupied)
    assert len({occupied[k].tobytes() for k in range(8)}) > 1  # different keys differ
    for k in range(8):
        start, goal = np.asarray(batch.start_ij[k]), np.asarray(batch.goal_ij[k])
        blocked = occupied[k]
        if isinstance(config, sc.NarrowGapConfig):  # ends and connection for the robot's disc
            reach = config.robot_radius_m / config.resolution_m + np.sqrt(0.5)
            blocked = ndi.distance_transform_edt(~occupied[k]) <= reach
        if isinstance(config, sc.ClutterConfig):  # the same, with exact inflation
            blocked = _disc_blocked(occupied[k], config.robot_radius_m / config.resolution_m)
            assert start[0] > goal[0]  # from the bottom band to the top one
        assert bool(ok[k]) == _connected(blocked, start, goal)
        if isinstance(config, sc.RoomsConfig | sc.MazeConfig):
            assert bool(ok[k])  # by construction
    if isinstance(config, sc.NarrowGapConfig):
        assert np.mean(np.asarray(ok)) >= 0.5  # walls close together can block the disc


def test_narrow_gap_too_narrow_for_the_robot_is_not_ok():
    # 1.2 robot widths = 2 cells: no cell of the opening keeps the radius from both sides
    config = sc.NarrowGapConfig(num_walls=1, gap_multiple=1.2)
    _, ok = jax.vmap(lambda k: sc.narrow_gap_walls(k, config))(
        jax.random.split(jax.random.key(1), 4)
    )
    assert not np.any(np.asarray(ok))


def test_narrow_gap_width_is_a_multiple_of_the_robot_diameter():
    config = sc.NarrowGapConfig(num_walls=1, gap_multiple=2.0, robot_radius_m=0.25)
    scenario, _ = sc.narrow_gap_walls(jax.random.key(3), config)
    occupied = np.asarray(scenario.grid.occupied)
    wall_cols = [c for c in range(1, 29) if occupied[1:-1, c].sum() > 20]
    opening = np.flatnonzero(~occupied[1:-1, wall_cols[0]])
    assert len(opening) == config.gap_cells == int(np.ceil(2 * 2 * 0.25 / (1 / 3)))


def test_maze_is_a_spanning_tree():
    config = sc.MazeConfig(cells_y=5, cells_x=6, corridor_cells=1)
    scenario, _ = sc.corridor_maze(jax.random.key(0), config)
    free = ~np.asarray(scenario.grid.occupied)
    # with 1-cell corridors a perfect maze is a tree: free cells - 4-adjacent free pairs == 1
    pairs = (free[1:] & free[:-1]).sum() + (free[:, 1:] & free[:, :-1]).sum()
    assert free.sum() - pairs == 1
    assert ndi.label(free)[1] == 1


def test_stack_and_pad():
    a, b = sc.paper_scenario(1), sc.paper_scenario(2)
    batch = sc.stack([a, b])
    assert batch.grid.occupied.shape == (2, 30, 30)
    maze, _ = sc.corridor_maze(jax.random.key(0), sc.MazeConfig(cells_y=3, cells_x=9))
    padded = sc.pad_and_stack([a, maze])
    height, width = maze.grid.occupied.shape
    assert padded.grid.occupied.shape == (2, 30, max(30, width))
    np.testing.assert_array_equal(
        np.asarray(padded.grid.occupied[1, :height, :width]), np.asarray(maze.grid.occupied)
    )
    assert np.asarray(padded.grid.occupied[1, height:, :]).all()
    assert np.asarray(padded.grid.occupied[0, :, 30:]).all()
    with pytest.raises(ValueError, match="pad_and_stack"):
        sc.stack([a, maze])


def test_narrow_gap_scenarios_compile_once_per_wall_count_with_the_drawn_widths():
    """The batch draws widths as traced cells: one trace per wall count, and each scenario
    equals `narrow_gap_walls` with its static width."""
    from gapjax.maps.generators import _walls_with_gap, narrow_gap_scenarios
    from gapjax.testing.traces import count_traces

    with count_traces("_walls_with_gap") as traces:
        narrow_gap_scenarios(11, 6, walls=(2, 2))
    assert traces.count <= 1  # 0 when an earlier test compiled the same wall count
    key = jax.random.key(5)
    for multiple in (1.5, 2.6, 3.9):
        config = sc.NarrowGapConfig(gap_multiple=multiple, num_walls=2)
        static, ok = sc.narrow_gap_walls(key, config)
        traced, ok_traced = jax.jit(_walls_with_gap, static_argnums=2)(
            key, np.int32(config.gap_cells), config
        )
        np.testing.assert_array_equal(np.asarray(static.grid.occupied), traced.grid.occupied)
        np.testing.assert_array_equal(np.asarray(static.start_ij), traced.start_ij)
        assert bool(ok) == bool(ok_traced)


def test_clutter_is_dense_and_the_largest_radius_is_the_connectivity_threshold():
    worlds = sc.cluttered_scenarios(3, 3)
    assert len(worlds) == 3
    for world in worlds:
        occupied = np.asarray(world.grid.occupied)
        config = sc.ClutterConfig()
        field = occupied[config.band_rows + 1 : -config.band_rows - 1, 1:-1]
        assert 0.05 < field.mean() < 0.5
        start, goal = np.asarray(world.start_ij), np.asarray(world.goal_ij)
        radius = sc.largest_radius_m(world)
        res = float(world.grid.resolution)
        assert radius >= config.robot_radius_m  # the world was drawn connected for that disc
        assert _connected(_disc_blocked(occupied, radius / res), start, goal)
        assert not _connected(_disc_blocked(occupied, (radius + 2e-4) / res), start, goal)
