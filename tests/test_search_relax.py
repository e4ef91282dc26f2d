"""The relaxation engines (gapjax.search.relax, whole grid, and gapjax.search.relax_tiled,
active tiles) against heapq / scipy references (their random-grid equality with Dijkstra is
in `test_search.test_length_equals_dijkstra`)."""

from __future__ import annotations

import dataclasses

import jax
import numpy as np
import pytest
from helpers import scen_queries, sequential_lengths
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from gapjax.core import Status
from gapjax.maps import load_map, load_scen
from gapjax.search import AStarConfig, AStarWeights, plan
from gapjax.search.keys import CARDINAL_KEY, DIAGONAL_KEY
from gapjax.testing import (
    astar_f_plane,
    dijkstra,
    grid_graph,
    heapq_astar,
    path_error,
    random_grid,
)
from gapjax.testing.traces import count_traces

RELAX = AStarConfig(engine="relax")
# Small tiles, so that the test grids span several of them.
RELAX_TILED = AStarConfig(engine="relax_tiled", tile=4, tile_capacity=3, local_steps=3, band=2.0)
ENGINES = pytest.mark.parametrize("config", [RELAX, RELAX_TILED], ids=["relax", "relax_tiled"])


def _exact_sign(x: int, y: int) -> int:
    """Sign of x + y sqrt(2) for integers, without floating point."""
    if x >= 0 and y >= 0:
        return int(x > 0 or y > 0)
    if x <= 0 and y <= 0:
        return -1
    left, right = x * x, 2 * y * y  # opposite signs: compare magnitudes
    return (1 if left > right else -1) * (1 if x > 0 else -1)


@settings(max_examples=300, deadline=None)
@given(
    a=st.integers(0, 20_000),
    b=st.integers(0, 13_859),
    c=st.integers(0, 20_000),
    d=st.integers(0, 13_859),
)
def test_keys_order_like_lengths(a, b, c, d):
    """(a cardinal, b diagonal) moves against (c, d): keys compare as exact lengths."""
    key = (a - c) * CARDINAL_KEY + (b - d) * DIAGONAL_KEY
    assert np.sign(key) == _exact_sign(a - c, b - d)


def test_keys_order_pell_near_ties():
    """The hardest pairs: x / y near sqrt 2 (Pell numbers), up to |y| = 5741."""
    for x, y in [(3, 2), (17, 12), (99, 70), (577, 408), (3363, 2378), (8119, 5741)]:
        for sx, sy in [(x, -y), (-x, y)]:
            assert np.sign(sx * CARDINAL_KEY + sy * DIAGONAL_KEY) == _exact_sign(sx, sy)


@ENGINES
def test_relax_closed_is_what_every_astar_closes(data_dir, config):
    """``closed`` = the start, the goal and every cell with g* + h < C* (scipy distances);
    a textbook heapq A* and ``expanded`` close those and some ties g* + h = C* on top."""
    occ = np.asarray(load_map(data_dir / "movingai/mapf/den312d.map").occupied)
    scen = load_scen(data_dir / "movingai/mapf/den312d-random-1.scen")
    graph = grid_graph(occ)
    for k in range(0, 1000, 200):
        start, goal = tuple(scen.start_xy[k, ::-1]), tuple(scen.goal_xy[k, ::-1])
        f, c_star = astar_f_plane(graph, occ, start, goal)
        must = f < c_star - 1e-9
        must[start] = True
        counted = dataclasses.replace(config, count_expanded=True)
        result = plan(occ, start, goal, counted, AStarWeights.classical())
        assert abs(float(result.length) - c_star) < 1e-9
        assert int(result.closed) == int(np.sum(must)) + 1
        _, heapq_closed = heapq_astar(occ, start, goal)
        assert int(result.closed) <= heapq_closed <= int(np.sum(f <= c_star + 1e-9))
        assert int(result.closed) <= int(result.expanded) <= int(np.sum(f <= c_star + 1e-9))


def test_relax_scen_subset_sequential_exact(data_dir):
    """The `jax.lax.map` path (unbatched kernel, one query after another) on a maze."""
    maze = ("movingai/mapf/maze-32-32-2.map", "movingai/mapf/maze-32-32-2-random-1.scen")
    occ, starts, goals, optimal = scen_queries(data_dir, *maze, range(0, 333, 12))
    config = AStarConfig(engine="relax", path_capacity=occ.size)
    status, length = sequential_lengths(occ, starts, goals, config)
    assert np.all(np.asarray(status) == Status.OK)
    np.testing.assert_allclose(np.asarray(length), optimal, atol=1e-6, rtol=0)


@ENGINES
def test_relax_vmap_over_maps_equals_loop(config):
    """Batched occupancies (the per-map move costs are batched too) and a shared goal."""
    rng = np.random.default_rng(11)
    occs = np.stack([random_grid(rng, (9, 10), 0.25) for _ in range(5)])
    occs[:, 0, 0] = occs[:, 8, 9] = False
    weights = AStarWeights.classical()
    batched = jax.vmap(plan, in_axes=(0, None, None, None, None))(
        occs, (0, 0), (8, 9), config, weights
    )
    for k in range(len(occs)):
        single = plan(occs[k], (0, 0), (8, 9), config, weights)
        for field in single._fields:
            np.testing.assert_array_equal(
                np.asarray(getattr(batched, field))[k], np.asarray(getattr(single, field))
            )


@ENGINES
def test_relax_no_retrace_across_weights_and_general_weights(config):
    """Weights are traced; non-preset weights get a rounded-down heuristic (still exact
    when admissible, e.g. a scaled octile)."""
    occ = np.zeros((10, 10), bool)
    occ[2:8, 5] = True
    exact = dijkstra(occ, (4, 0))[(4, 9)]
    with count_traces("plan") as traces:
        plan(occ, (0, 0), (9, 9), config, AStarWeights.classical())
        first = traces.count
        for weights in [AStarWeights.make(0.5, 0, 0, 0, 1, 0), AStarWeights.classical()]:
            result = plan(occ, (4, 0), (4, 9), config, weights)
            assert abs(float(result.length) - exact) < 1e-9
    assert first <= 1 and traces.count == first


@pytest.mark.parametrize("engine", ["relax", "relax_tiled"])
def test_relax_rejects_direction_pruning(engine):
    with pytest.raises(ValueError, match="direction_pruning"):
        AStarConfig(engine=engine, mode="gap", direction_pruning=True)


@pytest.mark.parametrize("engine", ["relax", "relax_tiled"])
def test_path_beyond_key_range_is_budget_exhausted(engine):
    """A path whose key would reach ``key_limit`` (2**18 here, about 18 moves) ends
    BUDGET_EXHAUSTED, not a false NO_PATH (the engines' loops and the shared final pass);
    shorter paths stay exact."""
    occ = np.zeros((1, 40), bool)
    config = AStarConfig(engine=engine, tile=4, key_limit=2**18)
    near = plan(occ, (0, 0), (0, 10), config, AStarWeights.classical())
    far = plan(occ, (0, 0), (0, 30), config, AStarWeights.classical())
    assert int(near.status) == Status.OK and float(near.length) == 10.0
    assert int(far.status) == Status.BUDGET_EXHAUSTED and np.isinf(float(far.length))


@pytest.mark.parametrize("connectivity", [4, 8])
def test_relax_tiled_start_on_a_tile_edge_wakes_the_neighbour_tiles(connectivity):
    """The start never "changes" (its cost is set before the first visit), so its tile must
    offer it to the tiles beside it: here the only way out of the start's tile is the edge
    the start lies on."""
    occ = np.ones((8, 8), bool)
    occ[3, 3:] = False  # a corridor along row 3, from the start's tile into the next one
    occ[:, 5] = False  # and a column in the next tile, down to the goal
    config = AStarConfig(engine="relax_tiled", connectivity=connectivity, tile=4)
    result = plan(occ, (3, 3), (7, 5), config, AStarWeights.classical())
    assert int(result.status) == Status.OK
    assert abs(float(result.length) - dijkstra(occ, (3, 3), connectivity)[(7, 5)]) < 1e-9


def _tiling(tile, capacity, steps, band):
    """A tiled relaxation (``expanded`` not counted: these tests compare the engine's own
    results; the count is one rule for every engine: tests/test_search_best_first.py)."""
    return AStarConfig(
        engine="relax_tiled", tile=tile, tile_capacity=capacity, local_steps=steps, band=band
    )


TILINGS = [
    _tiling(2, 1, 1, 0.0),
    _tiling(3, 2, 4, 1.0),
    _tiling(5, 8, 2, 30.0),
    _tiling(16, 16, 16, 32.0),
    _tiling(4, 4, 3, 1e12),
]


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    density=st.floats(0.0, 0.45),
    tiling=st.sampled_from(TILINGS),
)
def test_relax_tiled_equals_whole_grid_relaxation(seed, density, tiling):
    """Any tiling gives the whole-grid engine's result: status, length, ``expanded`` (the
    cells with g + h below the goal's cost are exact in both) and paths of as many moves."""
    rng = np.random.default_rng(seed)
    occ = random_grid(rng, (13, 11), density)
    free = np.argwhere(~occ)
    assume(len(free) > 0)
    start, goal = (tuple(free[k]) for k in rng.integers(0, len(free), 2))
    whole = plan(occ, start, goal, RELAX, AStarWeights.classical())
    tiled = plan(occ, start, goal, tiling, AStarWeights.classical())
    for field in ("status", "length", "closed", "path_len"):
        np.testing.assert_array_equal(np.asarray(getattr(tiled, field)), getattr(whole, field))


@pytest.mark.parametrize("engine", ["relax", "relax_tiled"])
def test_gap_mode_relaxation_keeps_the_weights_bound(engine):
    """Gap mode on the relaxation engines (the gap planner's default engine above 64 x 64):
    valid paths, the reference Dijkstra's reachability, lengths within the weights' bound of the
    optimum (routed) and exact with the consistent landmark bound."""
    from gapjax.search import GapGuide
    from gapjax.search.defaults import default_guide

    rng = np.random.default_rng(21)
    tiles = {"tile": 4, "tile_capacity": 3, "local_steps": 3, "band": 2.0}
    for _ in range(5):
        occ = random_grid(rng, (22, 19), 0.25)
        free = np.argwhere(~occ)
        start, goal = (tuple(free[k]) for k in rng.integers(0, len(free), 2))
        guide = GapGuide(*default_guide(occ))
        optimum = dijkstra(occ, start)[goal]
        for weights, landmarks in ((AStarWeights.routed(), 0), (AStarWeights.landmarked(), 4)):
            config = AStarConfig(mode="gap", engine=engine, landmarks=landmarks, **tiles)
            result = plan(occ, start, goal, config, weights, guide)
            if not np.isfinite(optimum):
                assert int(result.status) == Status.NO_PATH
                continue
            assert int(result.status) == Status.OK
            assert path_error(occ, result, start, goal) is None
            bound = 1.0 if landmarks else weights.inflation_bound()
            assert optimum - 1e-9 <= float(result.length) <= bound * optimum + 1e-9
