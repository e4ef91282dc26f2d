"""The global search (gapjax.search): every engine against heapq / set-based references,
scipy and the MovingAI optimal lengths; gap mode against its length bound."""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import batched_lengths, scen_queries, sequential_lengths
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from gapjax.core import Status
from gapjax.gaps import GapConfig, gap_map
from gapjax.maps import PAPER_RESOLUTION_M, load_map, load_scen, paper_scenario
from gapjax.search import (
    RELAX_TILING,
    AStarConfig,
    AStarWeights,
    GapGuide,
    check_query,
    gap_rooms,
    gap_route_bound,
    plan,
)
from gapjax.testing import (
    astar_f_plane,
    dijkstra,
    free_cells,
    grid_graph,
    heapq_astar,
    layered_astar,
    octile_plane,
    path_error,
    random_grid,
)
from gapjax.testing.traces import count_traces

SQRT2 = math.sqrt(2.0)
COUNTED = AStarConfig(count_expanded=True)  # the full engine, reporting ``expanded``


def check_path(occ, result, start, goal, connectivity=8, corner_cutting=False):
    """Path starts/ends right, uses valid moves only, and its step sum equals ``length``."""
    error = path_error(occ, result, start, goal, connectivity, corner_cutting)
    assert error is None, error


# ---------------------------------------------------------------- exactness
@settings(max_examples=50, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    size=st.integers(3, 11),
    density=st.floats(0.0, 0.45),
    variant=st.sampled_from(
        [(8, False, 0.0, "full"), (8, True, 1.5, "full"), (4, False, 1.5, "full")]
        + [(4, True, 0.0, "full"), (8, False, 0.0, "relax"), (8, True, 0.0, "relax")]
        + [(4, False, 0.0, "relax"), (8, False, 0.0, "relax_tiled"), (8, True, 1.5, "relax_tiled")]
        + [(4, False, 0.0, "relax_tiled"), (4, True, 1.5, "relax_tiled")]
    ),
)
def test_length_equals_dijkstra(seed, size, density, variant):
    connectivity, corner_cutting, band, engine = variant
    rng = np.random.default_rng(seed)
    occ = np.ones((11, 12), bool)  # one padded shape: one compile per config
    occ[:size, : size + 1] = random_grid(rng, (size, size + 1), density)
    free = free_cells(occ)
    assume(len(free) > 0)
    start, goal = (tuple(free[k]) for k in rng.integers(0, len(free), 2))
    config = AStarConfig(
        connectivity=connectivity,
        corner_cutting=corner_cutting,
        band=band,
        engine=engine,
        path_capacity=132,
        tile=3,  # the tiled relaxation: starts and goals on tile edges, halos, re-visits
        tile_capacity=2,
        local_steps=2,
    )
    result = plan(occ, start, goal, config, AStarWeights.classical())
    dist = dijkstra(occ, start, connectivity, corner_cutting)[goal]
    if np.isfinite(dist):
        assert int(result.status) == Status.OK
        assert abs(float(result.length) - dist) < 1e-9
        check_path(occ, result, start, goal, connectivity, corner_cutting)
    else:
        assert int(result.status) == Status.NO_PATH
        assert np.isinf(float(result.length)) and int(result.path_len) == 0


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    density=st.floats(0.0, 0.45),
    band=st.sampled_from([0.0, 3.0]),
)
def test_tiled_engine_length_equals_dijkstra(seed, density, band):
    """Tiles of 4 on an 11 x 13 grid: starts and goals on tile edges, halo merges, re-opening."""
    rng = np.random.default_rng(seed)
    occ = random_grid(rng, (11, 13), density)
    free = free_cells(occ)
    assume(len(free) > 0)
    start, goal = (tuple(free[k]) for k in rng.integers(0, len(free), 2))
    config = AStarConfig(
        engine="tiled", tile=4, tile_capacity=3, local_steps=2, band=band, path_capacity=143
    )
    result = plan(occ, start, goal, config, AStarWeights.classical())
    dist = dijkstra(occ, start)[goal]
    if np.isfinite(dist):
        assert int(result.status) == Status.OK
        assert abs(float(result.length) - dist) < 1e-9
        check_path(occ, result, start, goal)
    else:
        assert int(result.status) == Status.NO_PATH


@pytest.mark.parametrize("band", [0.0, 1.0, 3.0])
@pytest.mark.parametrize("connectivity", [8, 4])
def test_closed_equals_set_reference(band, connectivity):
    rng = np.random.default_rng(7)
    config = AStarConfig(band=band, connectivity=connectivity)
    for _ in range(6):
        occ = random_grid(rng, (14, 17), 0.3)
        free = free_cells(occ)
        start, goal = (tuple(free[k]) for k in rng.integers(0, len(free), 2))
        h = octile_plane(occ.shape, goal, connectivity)
        ref_len, ref_exp, ref_rounds = layered_astar(
            occ, start, goal, h, band, connectivity=connectivity
        )
        result = plan(occ, start, goal, config, AStarWeights.classical())
        assert int(result.closed) == ref_exp
        assert int(result.iterations) == ref_rounds
        if np.isfinite(ref_len):
            assert abs(float(result.length) - ref_len) < 1e-9


def test_closed_within_astar_bounds(data_dir):
    """Band 0 closes every cell with g* + h < C* and none with g* + h > C* (consistent h);
    a textbook heapq A* and ``expanded`` (the best-first rule) lie in the same interval."""
    occ = np.asarray(load_map(data_dir / "movingai/mapf/den312d.map").occupied)
    scen = load_scen(data_dir / "movingai/mapf/den312d-random-1.scen")
    graph = grid_graph(occ)
    for k in range(0, 1000, 250):
        start, goal = tuple(scen.start_xy[k, ::-1]), tuple(scen.goal_xy[k, ::-1])
        f, c_star = astar_f_plane(graph, occ, start, goal)
        must, may = int(np.sum(f < c_star - 1e-9)), int(np.sum(f <= c_star + 1e-9))
        result = plan(occ, start, goal, COUNTED, AStarWeights.classical())
        ref_len, ref_closed = heapq_astar(occ, start, goal)
        assert abs(float(result.length) - c_star) < 1e-9 and abs(ref_len - c_star) < 1e-9
        assert must < int(result.closed) <= may
        assert must < ref_closed <= may
        assert must < int(result.expanded) <= min(ref_closed, int(result.closed))


DEFAULT_ON = {
    (e, f"movingai/mapf/{m}.map")
    for e in ("relax", "relax_tiled")
    for m in ("maze-32-32-2", "den312d")
}
FAST_SCENS = [
    ("movingai/mapf/maze-32-32-2.map", "movingai/mapf/maze-32-32-2-random-1.scen"),
    ("movingai/mapf/room-32-32-4.map", "movingai/mapf/room-32-32-4-random-1.scen"),
    ("movingai/mapf/random-32-32-20.map", "movingai/mapf/random-32-32-20-random-1.scen"),
    ("movingai/mapf/den312d.map", "movingai/mapf/den312d-random-1.scen"),
]


@pytest.mark.parametrize(
    "map_rel,scen_rel,engine",
    [  # the default engines on two maps here, every engine on all four in make test-slow
        (m, s, e) if (e, m) in DEFAULT_ON else pytest.param(m, s, e, marks=pytest.mark.slow)
        for m, s in FAST_SCENS
        for e in ("full", "relax", "relax_tiled", "tiled")
    ],
)
def test_movingai_subset_exact(data_dir, map_rel, scen_rel, engine):
    occ, starts, goals, optimal = scen_queries(data_dir, map_rel, scen_rel, range(0, 300, 20))
    status, length = batched_lengths(occ, starts, goals, AStarConfig(band=6.0, engine=engine))
    assert np.all(status == Status.OK)
    np.testing.assert_allclose(length, optimal, atol=1e-6, rtol=0)


def _all_scens(data_dir):
    pairs = []
    for scen in sorted((data_dir / "movingai").glob("*/*.scen")):
        name = scen.name.replace("-random-1.scen", ".map").replace(".map.scen", ".map")
        pairs.append((scen.parent / name, scen))
    return pairs


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["tiled", "relax", "relax_tiled"])
def test_movingai_all_rows_exact(data_dir, engine):
    """Every row of every shared MovingAI scen file (long: minutes to hours on 512 maps);
    the tiled relaxation with the classical planner's tiling for the map's size."""
    for map_path, scen_path in _all_scens(data_dir):
        occ, starts, goals, optimal = scen_queries(data_dir, map_path, scen_path, None)
        config = AStarConfig(band=6.0, engine=engine, path_capacity=occ.size)  # mazes
        if engine == "relax_tiled":
            config = dataclasses.replace(RELAX_TILING, path_capacity=occ.size)
        for lo in range(0, len(optimal), 64):
            status, length = sequential_lengths(
                occ, starts[lo : lo + 64], goals[lo : lo + 64], config
            )
            assert np.all(status == Status.OK), map_path.name
            np.testing.assert_allclose(length, optimal[lo : lo + 64], atol=1e-6, rtol=0)


# ---------------------------------------------------------------- edge cases and statuses
@pytest.mark.parametrize("engine", ["full", "relax", "relax_tiled"])
def test_start_equals_goal(engine):
    occ = np.zeros((5, 6), bool)
    config = AStarConfig(engine=engine, count_expanded=True)
    result = plan(occ, (2, 3), (2, 3), config, AStarWeights.classical())
    assert int(result.status) == Status.OK and float(result.length) == 0.0
    assert int(result.path_len) == 1 and int(result.expanded) == 1
    assert np.all(np.asarray(result.path_ij) == [2, 3])


@pytest.mark.parametrize("engine", ["full", "relax", "relax_tiled"])
def test_unreachable_and_blocked_ends(engine):
    occ = np.zeros((6, 6), bool)
    occ[:, 3] = True
    for start, goal in [((1, 1), (1, 5)), ((1, 3), (1, 1)), ((1, 1), (4, 3))]:
        result = plan(occ, start, goal, AStarConfig(engine=engine), AStarWeights.classical())
        assert int(result.status) == Status.NO_PATH
        assert np.isinf(float(result.length)) and not np.isnan(float(result.length))
        assert int(result.path_len) == 0


@pytest.mark.parametrize("engine", ["full", "relax", "relax_tiled"])
def test_budget_exhausted_and_overflow(engine):
    occ = np.zeros((12, 12), bool)
    tight = AStarConfig(max_iterations=3, engine=engine, local_steps=1)  # tiles: 1 round/visit
    result = plan(occ, (0, 0), (11, 11), tight, AStarWeights.classical())
    assert int(result.status) == Status.BUDGET_EXHAUSTED and int(result.iterations) == 3
    small = AStarConfig(path_capacity=5, engine=engine)
    result = plan(occ, (0, 0), (0, 11), small, AStarWeights.classical())
    assert int(result.status) == Status.PATH_OVERFLOW
    assert float(result.length) == 11.0 and int(result.path_len) == 5
    assert tuple(np.asarray(result.path_ij)[-1]) == (0, 11)


def test_no_corner_cutting_blocks_diagonal():
    occ = np.array([[0, 1], [0, 0]], bool)
    diag = plan(occ, (0, 0), (1, 1), AStarConfig(), AStarWeights.classical())
    cut = plan(occ, (0, 0), (1, 1), AStarConfig(corner_cutting=True), AStarWeights.classical())
    assert float(diag.length) == 2.0 and abs(float(cut.length) - SQRT2) < 1e-12


def test_check_query_and_config_errors():
    occ = np.zeros((4, 5), bool)
    check_query(occ, np.array([0, 0]), np.array([3, 4]))
    with pytest.raises(ValueError, match="outside"):
        check_query(occ, np.array([4, 0]), np.array([0, 0]))
    with pytest.raises(ValueError, match="two integers"):
        check_query(occ, np.array([0.5, 0]), np.array([0, 0]))
    with pytest.raises(ValueError, match="2-D"):
        check_query(np.zeros(3), np.array([0, 0]), np.array([0, 0]))
    for bad in [
        {"connectivity": 6},
        {"mode": "fast"},
        {"eq6": "x"},
        {"band": -1.0},
        {"path_capacity": 0},
        {"mode": "gap", "engine": "tiled", "direction_pruning": True},
    ]:
        with pytest.raises(ValueError):
            AStarConfig(**bad)


# ---------------------------------------------------------------- batching and tracing
@pytest.mark.parametrize(
    "engine",  # relax_tiled: ~17 s cold; test_search_relax checks its vmap over maps too
    [*(pytest.param(e, marks=pytest.mark.slow) for e in ("full", "tiled", "relax_tiled")), "relax"],
)
def test_vmap_equals_loop_and_jit_equals_eager(engine):
    rng = np.random.default_rng(3)
    occ = random_grid(rng, (16, 16), 0.25)
    free = free_cells(occ)
    pick = rng.integers(0, len(free), (4, 2))
    starts, goals = free[pick[:, 0]], free[pick[:, 1]]
    config = AStarConfig(band=1.0, engine=engine, tile=4, tile_capacity=2)
    weights = AStarWeights.classical()
    batched = jax.vmap(plan, in_axes=(None, 0, 0, None, None))(occ, starts, goals, config, weights)
    for k in range(4):
        single = plan(occ, starts[k], goals[k], config, weights)
        for field in single._fields:
            np.testing.assert_array_equal(
                np.asarray(getattr(batched, field))[k], np.asarray(getattr(single, field))
            )
    if engine != "tiled":  # eager (disable_jit) runs of the tiled engine are slow
        small = occ[:6, :6].copy()
        small[0, 0] = small[5, 5] = False
        jitted = plan(small, (0, 0), (5, 5), config, weights)
        with jax.disable_jit():
            eager = plan.__wrapped__(small, (0, 0), (5, 5), config, weights)
        for field in jitted._fields:
            np.testing.assert_array_equal(
                np.asarray(getattr(eager, field)), np.asarray(getattr(jitted, field))
            )


def _guide_for(occ, centers):
    """A hand-built gap guide: one region of radius 1 around each center."""
    k = len(centers)
    label = -np.ones(occ.shape, np.int32)
    for r, (ci, cj) in enumerate(centers):
        label[max(ci - 1, 0) : ci + 2, max(cj - 1, 0) : cj + 2] = r
    label[occ] = -1
    return GapGuide(
        gap_mask=label >= 0,
        region_label=label,
        region_center_ij=np.asarray(centers, float).reshape(k, 2),
        region_middle_ij=np.asarray(centers, float).reshape(k, 2),
        region_valid=np.ones(k, bool),
    )


def test_no_retrace_across_weights():
    occ = np.zeros((10, 10), bool)
    guide = _guide_for(occ, [(5, 5)])
    config = AStarConfig(mode="gap")
    with count_traces("plan") as traces:
        plan(occ, (0, 0), (9, 9), config, AStarWeights.paper(), guide)
        first = traces.count
        for weights in [
            AStarWeights.make(0.5, 1.0, 0.2, 2.0, 0.5, 0.0),
            AStarWeights.make(0.5, 1.0, 0.2, 2.0, 0.5, 0.0, 0.7),
            AStarWeights.classical(),
            AStarWeights.routed(),
        ]:
            plan(occ, (1, 0), (9, 8), config, weights, guide)
    assert first <= 1 and traces.count == first


def test_gap_mode_vmap_equals_loop():
    rng = np.random.default_rng(4)
    occ = random_grid(rng, (14, 15), 0.25)
    free = free_cells(occ)
    pick = rng.integers(0, len(free), (4, 2))
    starts, goals = free[pick[:, 0]], free[pick[:, 1]]
    guide = _guide_for(occ, [tuple(free[k]) for k in rng.integers(0, len(free), 3)])
    config = AStarConfig(mode="gap", path_capacity=120)
    weights = AStarWeights.routed()
    batched = jax.vmap(plan, in_axes=(None, 0, 0, None, None, None))(
        occ, starts, goals, config, weights, guide
    )
    for k in range(4):
        single = plan(occ, starts[k], goals[k], config, weights, guide)
        for field in single._fields:
            np.testing.assert_array_equal(
                np.asarray(getattr(batched, field))[k], np.asarray(getattr(single, field))
            )


def test_gap_terms_vmapped_over_weights_equal_single_plans():
    """Weights batched with and without the r / R term and the route (the skipped branches
    of `lax.cond` then both run under a select): each equals its own plan."""
    rng = np.random.default_rng(5)
    _, occ = _wall_map(5)
    free = free_cells(occ)
    start, goal = tuple(free[3]), tuple(free[-3])
    guide = _guide_for(occ, [tuple(free[k]) for k in rng.integers(0, len(free), 3)])
    config = AStarConfig(mode="gap", path_capacity=200)
    sets = [
        AStarWeights.routed(),
        AStarWeights.paper_static(),
        AStarWeights.make(1, 0, 0, 0.7, 2, 0),
    ]
    stacked = jax.tree.map(lambda *leaves: jnp.stack(leaves), *sets)
    batched = jax.vmap(plan, in_axes=(None, None, None, None, 0, None))(
        occ, start, goal, config, stacked, guide
    )
    for k, weights in enumerate(sets):
        single = plan(occ, start, goal, config, weights, guide)
        for field in single._fields:
            np.testing.assert_array_equal(
                np.asarray(getattr(batched, field))[k], np.asarray(getattr(single, field))
            )


def test_weights_have_explicit_dtype():
    for weights in [AStarWeights.classical(), AStarWeights.paper(jnp.float32)]:
        for leaf in weights:
            assert not leaf.weak_type


# ---------------------------------------------------------------- gap mode
def _assert_within_bound(occ, result, start, goal, weights):
    """NO_PATH iff unreachable; else a valid path with opt <= length <= bound x opt."""
    opt = dijkstra(occ, start)[goal]
    if np.isfinite(opt):
        assert int(result.status) == Status.OK
        check_path(occ, result, start, goal)
        assert opt - 1e-9 <= float(result.length) <= weights.inflation_bound() * opt + 1e-9
    else:
        assert int(result.status) == Status.NO_PATH


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    variant=st.sampled_from([("literal", 0.0), ("normalized", 2.0)]),
)
def test_gap_mode_length_bound(seed, variant):
    eq6, band = variant
    rng = np.random.default_rng(seed)
    occ = random_grid(rng, (12, 14), 0.25)
    free = free_cells(occ)
    start, goal, c1, c2 = (tuple(free[k]) for k in rng.integers(0, len(free), 4))
    guide = _guide_for(occ, [c1, c2])
    weights = AStarWeights.make(*rng.uniform(0.0, 1.5, 5), rng.integers(0, 2), rng.uniform(0, 1.5))
    result = plan(
        occ,
        start,
        goal,
        AStarConfig(mode="gap", eq6=eq6, band=band, path_capacity=200),
        weights,
        guide,
    )
    _assert_within_bound(occ, result, start, goal, weights)


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), band=st.sampled_from([0.0, 6.0]))
def test_tiled_gap_mode_length_bound(seed, band):
    """The tiled engine in gap mode (Eq 1-5 and the route, no Eq 6): within the bound."""
    rng = np.random.default_rng(seed)
    _, occ = _wall_map(seed)
    free = free_cells(occ)
    start, goal, c1, c2 = (tuple(free[k]) for k in rng.integers(0, len(free), 4))
    guide = _guide_for(occ, [c1, c2])
    weights = AStarWeights.make(*rng.uniform(0.0, 1.5, 5), 0.0, rng.uniform(0, 1.5))
    config = AStarConfig(mode="gap", engine="tiled", band=band, tile=4, path_capacity=300)
    result = plan(occ, start, goal, config, weights, guide)
    _assert_within_bound(occ, result, start, goal, weights)


def test_gap_mode_with_classical_weights_is_exact():
    rng = np.random.default_rng(11)
    occ = random_grid(rng, (15, 15), 0.3)
    free = free_cells(occ)
    start, goal, c1 = (tuple(free[k]) for k in rng.integers(0, len(free), 3))
    guide = _guide_for(occ, [c1])
    result = plan(occ, start, goal, AStarConfig(mode="gap"), AStarWeights.classical(), guide)
    classical = plan(occ, start, goal, AStarConfig(), AStarWeights.classical())
    for field in ("status", "length", "expanded", "path_len"):
        np.testing.assert_array_equal(getattr(result, field), getattr(classical, field))


def _wall_map(seed):
    """Random clutter plus two walls with one 3-cell door each (rooms the route bound sees)."""
    rng = np.random.default_rng(seed)
    occ = random_grid(rng, (16, 18), 0.12)
    for col, door in ((5, rng.integers(1, 12)), (11, rng.integers(1, 12))):
        occ[:, col] = True
        occ[door : door + 3, col] = False
    return rng, occ


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), connectivity=st.sampled_from([8, 4]))
def test_gap_route_bound_is_admissible(seed, connectivity):
    """octile <= bound <= true cost to go (Dijkstra from the goal), for any guide."""
    rng, occ = _wall_map(seed)
    free = free_cells(occ)
    goal = tuple(free[rng.integers(0, len(free))])
    config = AStarConfig(mode="gap", connectivity=connectivity)
    hand = _guide_for(occ, [tuple(free[k]) for k in rng.integers(0, len(free), 3)])
    found = GapGuide.from_gapmap(
        gap_map(jnp.asarray(occ), GapConfig(max_gap_cells=4, min_passable_cells=1))
    )
    cost_to_go = dijkstra(occ, goal, connectivity)
    grid = octile_plane(occ.shape, goal, connectivity)
    reach = np.isfinite(cost_to_go)
    for guide in (hand, found):
        bound = np.asarray(gap_route_bound(occ, jnp.asarray(goal), guide, config, jnp.float64))
        assert np.all(bound >= grid - 1e-9)
        assert np.all(bound[reach] <= cost_to_go[reach] + 1e-9)
        rooms = gap_rooms(occ, guide, config, jnp.float64)  # shared per map: same bound
        shared = gap_route_bound(occ, jnp.asarray(goal), guide, config, jnp.float64, rooms)
        np.testing.assert_array_equal(np.asarray(shared), bound)


def _doors():
    """Walls with a door every 4 rows (dozens of gap regions) and their gap map."""
    occ = np.zeros((23, 30), bool)
    occ[:, 6::6] = True
    for col in range(6, 30, 6):
        occ[1::4, col] = False
    guide = GapGuide.from_gapmap(
        gap_map(jnp.asarray(occ), GapConfig(max_gap_cells=2, min_passable_cells=1))
    )
    return occ, guide


def test_the_route_bound_by_row_blocks_equals_one_region_at_a_time(monkeypatch):
    """`gap_route_bound` takes all region slots of a block of rows at once above
    `ROUTE_LOOP_MAX_REGIONS` used slots: the same plane as the loop over regions, bit for
    bit, on walls with many doors, with row blocks that leave a padded last block."""
    from gapjax.search import route

    occ, guide = _doors()
    used = int(route.used_slots(guide.region_valid))
    assert used > route.ROUTE_LOOP_MAX_REGIONS
    config = AStarConfig(mode="gap")
    rooms = gap_rooms(occ, guide, config, jnp.float64)
    cost = route._route_costs(
        rooms, jnp.asarray((20, 27)), guide.region_valid, route._grid_metric_of(config)
    )
    monkeypatch.setattr(route, "ROUTE_BLOCK_CELLS", 5 * 30 * guide.region_valid.shape[0])
    args = (rooms, cost, occ.shape, 8, jnp.float64, jnp.int32(used))
    by_rows = route._route_by_rows(*args)  # 5 rows a block, the last padded
    np.testing.assert_array_equal(np.asarray(by_rows), np.asarray(route._route_by_region(*args)))
    assert np.isfinite(np.asarray(by_rows)).sum() > occ.size // 2


def test_the_room_graph_by_scatter_equals_one_region_at_a_time(monkeypatch):
    """`gap_rooms` pairs rooms and regions by scatters and a matmul above
    `ROUTE_LOOP_MAX_REGIONS` used slots: the same `touches` and `links` as the loop over
    regions, with the rooms' rows gathered first and, with more rooms than `ROOM_ROWS`,
    every row taken."""
    from gapjax.search import route

    occ, guide = _doors()
    rooms = gap_rooms(occ, guide, AStarConfig(mode="gap"), jnp.float64)  # by scatter
    graph = (rooms.room, rooms.region, guide.region_valid)
    touches, links = (np.asarray(x) for x in route._graph_by_region(*graph))
    assert links.sum() > 2 * int(route.used_slots(guide.region_valid))  # rooms join regions
    np.testing.assert_array_equal(np.asarray(rooms.touches), touches)
    np.testing.assert_array_equal(np.asarray(rooms.links), links)
    monkeypatch.setattr(route, "ROOM_ROWS", 1)  # fewer rows than rooms: every row
    np.testing.assert_array_equal(np.asarray(route._graph_by_scatter(*graph)[1]), links)


def test_gap_route_bound_sees_the_wall():
    """Behind a wall with one door the bound exceeds the octile distance (it is informative)."""
    occ = np.zeros((20, 20), bool)
    occ[:, 10] = True
    occ[2:5, 10] = False
    guide = GapGuide.from_gapmap(
        gap_map(jnp.asarray(occ), GapConfig(max_gap_cells=6, min_passable_cells=1))
    )
    bound = gap_route_bound(occ, jnp.asarray((17, 17)), guide, AStarConfig(), jnp.float64)
    cost = dijkstra(occ, (17, 17))
    assert float(bound[17, 2]) > 15.0 + 1e-6  # octile from (17, 2) to (17, 17)
    assert float(bound[17, 2]) <= cost[17, 2] + 1e-9


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_gap_route_with_unit_weights_is_exact(seed):
    """octile + the admissible route stretch (gap_route = 1, nothing else): exact lengths."""
    rng, occ = _wall_map(seed)
    free = free_cells(occ)
    start, goal, c1, c2 = (tuple(free[k]) for k in rng.integers(0, len(free), 4))
    weights = AStarWeights.make(1, 0, 0, 0, 1, 0, 1)
    guide = _guide_for(occ, [c1, c2])
    result = plan(occ, start, goal, AStarConfig(mode="gap", path_capacity=300), weights, guide)
    opt = dijkstra(occ, start)[goal]
    if np.isfinite(opt):
        assert int(result.status) == Status.OK
        assert abs(float(result.length) - opt) < 1e-9
    else:
        assert int(result.status) == Status.NO_PATH


@pytest.mark.parametrize(
    "number", [*(pytest.param(n, marks=pytest.mark.slow) for n in (1, 2, 3)), 4]
)
def test_routed_beats_classical_on_paper_scenarios(number):
    """The reconstructed paper scenarios, best-first engine, one ``expanded`` rule: the default
    (scale 0.7; measured 0.30-0.57x the cells) closes <= 0.6x the classical cells at equal
    length; scale 1.0 meets issue 4's target (<= 0.5x; measured 0.18-0.28x)."""
    sc = paper_scenario(number)
    occ = jnp.asarray(sc.grid.occupied)
    gap_config = GapConfig.from_robot(occ.shape, 0.5 / PAPER_RESOLUTION_M)
    guide = GapGuide.from_gapmap(gap_map(occ, gap_config))
    base = plan(occ, sc.start_ij, sc.goal_ij, COUNTED, AStarWeights.classical())
    config = AStarConfig(mode="gap", engine="best_first", count_expanded=True)
    for weights, most in ((AStarWeights.routed(), 0.6), (AStarWeights.routed(1.0), 0.5)):
        gap = plan(occ, sc.start_ij, sc.goal_ij, config, weights, guide)
        assert int(gap.status) == Status.OK
        assert int(gap.expanded) <= most * int(base.expanded)
        assert float(gap.length) <= 1.02 * float(base.length) + 1e-9


def test_inflation_bound_of_presets():
    assert AStarWeights.classical().inflation_bound() == 1.0
    assert AStarWeights.paper_static().inflation_bound() == pytest.approx(4.0)
    assert AStarWeights.routed().inflation_bound() == pytest.approx(1.33)
    assert AStarWeights.make(1, 0, 0, 0, 1, 0, 2.0).inflation_bound() == pytest.approx(2.0)


def test_direction_pruning_keeps_valid_paths():
    rng = np.random.default_rng(5)
    config = AStarConfig(mode="gap", direction_pruning=True, path_capacity=300)
    for _ in range(8):
        occ = random_grid(rng, (14, 14), 0.2)
        free = free_cells(occ)
        start, goal, c1 = (tuple(free[k]) for k in rng.integers(0, len(free), 3))
        result = plan(occ, start, goal, config, AStarWeights.paper(), _guide_for(occ, [c1]))
        assert int(result.status) in (Status.OK, Status.NO_PATH)
        if int(result.status) == Status.OK:
            check_path(occ, result, start, goal)
            assert float(result.length) >= dijkstra(occ, start)[goal] - 1e-9


def test_direction_pruning_drops_moves_away_from_gap():
    """A gap straight ahead: the first expansion must not generate the three cells behind."""
    occ = np.zeros((9, 9), bool)
    guide = _guide_for(occ, [(4, 6)])
    # Pruned: 5 of 8 neighbours opened; unpruned: all 8 (seen through the next iteration).
    pruned2 = plan(
        occ,
        (4, 3),
        (4, 8),
        AStarConfig(mode="gap", direction_pruning=True, max_iterations=2, band=50.0),
        AStarWeights.paper(),
        guide,
    )
    full2 = plan(
        occ,
        (4, 3),
        (4, 8),
        AStarConfig(mode="gap", max_iterations=2, band=50.0),
        AStarWeights.paper(),
        guide,
    )
    assert int(pruned2.closed) == 1 + 5 and int(full2.closed) == 1 + 8


def test_gap_guide_from_gapmap():
    occ = np.zeros((20, 20), bool)
    occ[:, 10] = True
    occ[9:12, 10] = False
    gm = gap_map(jnp.asarray(occ), GapConfig(max_gap_cells=6, min_passable_cells=1))
    guide = GapGuide.from_gapmap(gm)
    assert guide.gap_mask.shape == occ.shape
    result = plan(occ, (2, 2), (17, 17), AStarConfig(mode="gap"), AStarWeights.paper(), guide)
    assert int(result.status) == Status.OK
    assert float(result.length) >= dijkstra(occ, (2, 2))[17, 17] - 1e-9


def test_float32_runs_and_is_close(data_dir):
    occ, starts, goals, optimal = scen_queries(
        data_dir,
        "movingai/mapf/den312d.map",
        "movingai/mapf/den312d-random-1.scen",
        range(0, 100, 25),
    )
    with jax.enable_x64(False):
        status, length = batched_lengths(occ, starts, goals, AStarConfig(band=2.0))
        assert length.dtype == np.float32
    assert np.all(status == Status.OK)
    np.testing.assert_allclose(length, optimal, rtol=1e-5)
