"""The best-first engine and the one ``expanded`` rule (gapjax.search.best_first) against the
heapq A* of gapjax.testing with the same keys and tie-breaking."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gapjax.core import Status
from gapjax.gaps import GapConfig, gap_map
from gapjax.search import RELAX_TILING, AStarConfig, AStarWeights, GapGuide, plan
from gapjax.search import best_first as bf
from gapjax.search.keys import octile_keys
from gapjax.testing import best_first_astar, dijkstra, free_cells, path_error, random_grid

SHAPE = (17, 19)
run_keys = jax.jit(bf.run_keys, static_argnames="config")


def _query(rng, density=0.3):
    occ = random_grid(rng, SHAPE, density)
    free = free_cells(occ)
    start, goal = (tuple(free[k]) for k in rng.integers(0, len(free), 2))
    return occ, start, goal


@pytest.mark.parametrize(
    "config",
    [
        AStarConfig(count_expanded=True, engine="best_first"),
        AStarConfig(count_expanded=True, engine="best_first", connectivity=4),
        AStarConfig(count_expanded=True, engine="best_first", corner_cutting=True),
    ],
    ids=["8", "4", "corner_cutting"],
)
@pytest.mark.parametrize("heuristic", ["grid_metric", "random"])
def test_closures_and_path_equal_heapq(config, heuristic):
    """Same closures, goal cost and path cells as the heapq A* (lowest f, highest g, lowest
    raster index; re-opening): with the consistent grid metric and with random keys (an
    inconsistent heuristic that re-opens cells)."""
    rng = np.random.default_rng(3)
    reopened = 0
    for _ in range(12):
        occ, start, goal = _query(rng)
        if heuristic == "random":
            h = rng.integers(0, 13860 * 30, SHAPE).astype(np.int32)
        else:
            h = np.asarray(octile_keys(SHAPE, jnp.asarray(goal), config))
        out = bf.out_keys(jnp.asarray(occ), config)
        state = run_keys(
            jnp.asarray(occ), jnp.asarray(start), jnp.asarray(goal), h, out, config=config
        )
        cost, closures, path = best_first_astar(
            occ, start, goal, h, config.connectivity, config.corner_cutting
        )
        assert int(state.closures) == closures
        assert bool(state.found) == (cost is not None)
        if cost is not None:
            assert int(state.g[goal]) == cost
            result = plan(occ, start, goal, config, AStarWeights.classical())
            if heuristic == "grid_metric":
                assert [
                    tuple(c) for c in np.asarray(result.path_ij)[: int(result.path_len)]
                ] == path
        reached = int(np.sum(np.asarray(state.g) < config.key_limit))
        reopened += closures > reached
    if heuristic == "random":
        assert reopened > 0  # the inconsistent case did exercise re-opening


COUNTED_TILING = dataclasses.replace(RELAX_TILING, count_expanded=True)
ENGINES = [
    AStarConfig(count_expanded=True, engine="best_first"),
    AStarConfig(count_expanded=True, engine="full"),
    AStarConfig(count_expanded=True, engine="full", band=2.0),
    AStarConfig(count_expanded=True, engine="relax"),
    dataclasses.replace(RELAX_TILING, band=8.0, count_expanded=True),
    AStarConfig(count_expanded=True, engine="tiled", band=3.0),
]


def test_expanded_is_one_rule_for_every_engine():
    """``expanded`` depends on the heuristic only: every classical engine reports the heapq
    best-first count, whatever its own ``closed``."""
    rng = np.random.default_rng(5)
    for _ in range(6):
        occ, start, goal = _query(rng, 0.25)
        h = np.asarray(octile_keys(SHAPE, jnp.asarray(goal), AStarConfig()))
        _, closures, _ = best_first_astar(occ, start, goal, h)
        for config in ENGINES:
            result = plan(occ, start, goal, config, AStarWeights.classical())
            assert int(result.expanded) == closures, config


def _paper_like_guide(occ):
    return GapGuide.from_gapmap(gap_map(jnp.asarray(occ), GapConfig.from_robot(occ.shape, 1.0)))


@pytest.mark.slow  # the classical one-rule test stays in make test
def test_gap_mode_expanded_same_for_every_engine_and_paths_valid():
    """Gap mode (routed weights): the full, tiled and best-first engines report the same
    ``expanded`` (a best-first run of the same heuristic keys); best-first paths are valid
    and within the weights' bound of the optimum."""
    rng = np.random.default_rng(8)
    weights = AStarWeights.routed()
    for _ in range(4):
        occ, start, goal = _query(rng, 0.2)
        guide = _paper_like_guide(occ)
        counts = []
        for engine, band in (("best_first", 0.0), ("full", 0.0), ("full", 2.0), ("tiled", 2.0)):
            config = AStarConfig(count_expanded=True, mode="gap", engine=engine, band=band)
            result = plan(occ, start, goal, config, weights, guide)
            counts.append(int(result.expanded))
            if engine == "best_first" and int(result.status) == Status.OK:
                assert path_error(occ, result, start, goal) is None
                opt = dijkstra(occ, start)[goal]
                assert float(result.length) <= weights.inflation_bound() * opt + 1e-9
        assert len(set(counts)) == 1, counts


@pytest.mark.parametrize("engine", ["best_first", "relax"])
def test_edge_cases_give_statuses(engine):
    """Start == goal, no path, a blocked start, an exhausted budget (the relaxation engine's
    count resumes from its costs when settled, runs afresh when not)."""
    occ = np.zeros((6, 7), bool)
    occ[:, 3] = True  # a wall: the right half is unreachable from the left
    config = AStarConfig(count_expanded=True, engine=engine)
    weights = AStarWeights.classical()
    same = plan(occ, (2, 1), (2, 1), config, weights)
    assert int(same.status) == Status.OK and int(same.expanded) == 1 and float(same.length) == 0
    cut = plan(occ, (2, 1), (2, 5), config, weights)
    assert int(cut.status) == Status.NO_PATH and int(cut.expanded) == 6 * 3  # left half closed
    blocked = plan(occ, (2, 3), (2, 5), config, weights)
    assert int(blocked.status) == Status.NO_PATH and int(blocked.expanded) == 0
    budget = plan(occ, (0, 0), (5, 2), dataclasses.replace(config, max_iterations=3), weights)
    assert int(budget.status) == Status.BUDGET_EXHAUSTED and int(budget.expanded) == 3


@pytest.mark.slow  # the random-grid one-rule test stays
def test_relaxation_count_equals_heapq_on_a_movingai_map(data_dir):
    """den312d queries: the relaxation engines' resumed count == the heapq best-first A*."""
    from gapjax.maps import load_map, load_scen

    occ = np.asarray(load_map(data_dir / "movingai/mapf/den312d.map").occupied)
    scen = load_scen(data_dir / "movingai/mapf/den312d-random-1.scen")
    for k in range(0, 1000, 250):
        start, goal = tuple(scen.start_xy[k, ::-1]), tuple(scen.goal_xy[k, ::-1])
        h = np.asarray(octile_keys(occ.shape, jnp.asarray(goal), AStarConfig()))
        _, closures, _ = best_first_astar(occ, start, goal, h)
        for config in (AStarConfig(count_expanded=True, engine="relax"), COUNTED_TILING):
            assert (
                int(plan(occ, start, goal, config, AStarWeights.classical()).expanded) == closures
            )


def test_not_counted_reports_minus_one():
    occ = np.zeros((6, 7), bool)
    off = plan(
        occ,
        (0, 0),
        (5, 6),
        AStarConfig(engine="relax"),
        AStarWeights.classical(),
    )
    assert int(off.expanded) == -1 and int(off.status) == Status.OK
    own = plan(occ, (0, 0), (5, 6), AStarConfig(engine="best_first"), AStarWeights.classical())
    assert int(own.expanded) == -1 and int(own.closed) > 0  # not counted by default either
    guide = _paper_like_guide(occ)
    counted = AStarConfig(mode="gap", count_expanded=True)
    eq6 = plan(occ, (0, 0), (5, 6), counted, AStarWeights.paper(), guide)
    assert int(eq6.expanded) == -1 and int(eq6.closed) > 0


def test_vmap_equals_loop():
    rng = np.random.default_rng(9)
    queries = [_query(rng) for _ in range(5)]
    occ = jnp.asarray(np.stack([q[0] for q in queries]))
    starts, goals = (jnp.asarray([q[k] for q in queries]) for k in (1, 2))
    config = AStarConfig(count_expanded=True, engine="best_first")
    weights = AStarWeights.classical()
    batch = jax.vmap(plan, in_axes=(0, 0, 0, None, None))(occ, starts, goals, config, weights)
    for k in range(5):
        one = plan(occ[k], starts[k], goals[k], config, weights)
        for field in ("status", "length", "expanded", "path_ij"):
            np.testing.assert_array_equal(getattr(batch, field)[k], getattr(one, field))


def test_landmark_planes_are_exact_distances_and_the_bound_admissible():
    """`gapjax.search.landmarks`: each plane == heapq Dijkstra from its landmark (keys / 13860
    within 3e-6 relative), the bound <= the exact cost to go; with the landmark weight the
    best-first search keeps optimal lengths and closes no more than the octile search."""
    from gapjax.search import gap_rooms, landmarks

    rng = np.random.default_rng(12)
    config = AStarConfig(count_expanded=True, mode="gap", engine="best_first", landmarks=4)
    for _ in range(3):
        occ, start, goal = _query(rng, 0.25)
        guide = _paper_like_guide(occ)
        rooms = gap_rooms(occ, guide, config, jnp.float64)
        cells, valid = landmarks.landmark_cells(jnp.asarray(occ), guide, 4)
        for k in np.flatnonzero(np.asarray(valid)):
            exact = dijkstra(occ, tuple(np.asarray(cells[k])))
            keys = np.asarray(rooms.landmark_keys[k]).astype(float)
            reach = np.isfinite(exact)
            np.testing.assert_allclose(keys[reach] / 13860, exact[reach], rtol=3e-6)
            assert np.all(keys[~reach] == config.key_limit)
        bound = np.asarray(
            landmarks.alt_bound(
                rooms.landmark_keys,
                rooms.landmark_valid,
                jnp.asarray(goal),
                config.key_limit,
                jnp.float64,
            )
        )
        to_goal = dijkstra(occ, goal)
        reach = np.isfinite(to_goal)
        assert np.all(bound[reach] <= to_goal[reach] * (1 + 3e-6) + 1e-9)
        result = plan(occ, start, goal, config, AStarWeights.landmarked(), guide, rooms)
        octile_config = AStarConfig(count_expanded=True, engine="best_first")
        octile = plan(occ, start, goal, octile_config, AStarWeights.classical())
        assert int(result.status) == int(octile.status)
        if int(result.status) == Status.OK:
            assert abs(float(result.length) - float(octile.length)) < 1e-9
            assert int(result.expanded) <= int(octile.expanded)
