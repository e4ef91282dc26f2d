"""The global search's clearance cost (gapjax.search.costs, gapjax.maps.proximity_field):
every engine's path costs the optimum of scipy's Dijkstra on the same surcharged graph, and a
zero weight leaves every engine's lengths exact."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest
import scipy.ndimage
import scipy.sparse

from gapjax.app import plan_queries
from gapjax.core import Status
from gapjax.episode import PipelineConfig
from gapjax.episode.global_half import plan_global
from gapjax.local import RobotConfig
from gapjax.maps import inflate, make_grid, proximity_field
from gapjax.search import AStarConfig, AStarWeights, default_guide, plan
from gapjax.search.defaults import LANDMARK_SLOTS
from gapjax.testing import free_cells, grid_graph, path_error, random_grid, scipy_distances

CLASSICAL_ENGINES = ("full", "tiled", "relax", "relax_tiled", "best_first")


def brute_proximity(occ, keep, decay):
    """exp(-(d - keep) / decay) clipped to 1, d by loops over every obstacle square."""
    out = np.zeros(occ.shape)
    obstacles = np.argwhere(occ)
    for i, j in np.ndindex(*occ.shape):
        gaps = np.maximum(np.abs(obstacles - (i, j)) - 0.5, 0.0)
        d = np.min(np.hypot(gaps[:, 0], gaps[:, 1]))
        out[i, j] = np.exp(-max(d - keep, 0.0) / decay)
    return out


def surcharged_graph(occ, proximity, weight):
    """`grid_graph` with each move into cell n costing its length times 1 + weight p[n]."""
    factor = 1.0 + weight * np.asarray(proximity, float).ravel()
    return grid_graph(occ) @ scipy.sparse.diags(factor)


def path_cost(result, proximity, weight) -> float:
    """The surcharged cost of a `PlanResult`'s path."""
    n = int(result.path_len)
    cells = np.asarray(result.path_ij)[:n]
    steps = np.hypot(*np.diff(cells, axis=0).T)
    into = np.asarray(proximity)[cells[1:, 0], cells[1:, 1]]
    return float(np.sum(steps * (1.0 + weight * into)))


@pytest.fixture(scope="module")
def clutter():
    rng = np.random.default_rng(3)
    occ = random_grid(rng, (28, 34), 0.22)
    proximity = np.asarray(proximity_field(jnp.asarray(occ), 0.4, 1.5))
    free = free_cells(occ)
    pairs = [(free[a], free[b]) for a, b in rng.integers(len(free), size=(5, 2))]
    return occ, proximity, pairs


def test_proximity_field_matches_brute_force():
    rng = np.random.default_rng(0)
    occ = random_grid(rng, (13, 17), 0.15)
    for keep, decay in ((0.0, 1.0), (0.6, 2.5), (1.3, 0.4)):
        got = np.asarray(proximity_field(jnp.asarray(occ), keep, decay))
        np.testing.assert_allclose(got, brute_proximity(occ, keep, decay), rtol=1e-5, atol=1e-6)


CASES = [
    ("classical", e)
    if e in ("relax", "relax_tiled")
    else pytest.param("classical", e, marks=pytest.mark.slow)
    for e in CLASSICAL_ENGINES
] + [
    ("gap", "best_first"),
    pytest.param("gap", "tiled", marks=pytest.mark.slow),  # make test-slow
]
DEFAULT_ENGINES = ("relax", "relax_tiled", "best_first")  # the planners' defaults


@pytest.mark.parametrize(("mode", "engine"), CASES)
def test_clearance_cost_matches_scipy(clutter, mode, engine):
    occ, proximity, pairs = clutter
    weight = 4.0
    graph = surcharged_graph(occ, proximity, weight)
    if mode == "gap":  # the landmark bound: admissible and consistent, so optimal costs
        config = AStarConfig(mode="gap", engine=engine, landmarks=LANDMARK_SLOTS)
        weights, guide = AStarWeights.landmarked(), default_guide(occ)
    else:
        config, weights, guide = AStarConfig(engine=engine), AStarWeights.classical(), None
    weights = weights.with_clearance(weight)
    for start, goal in pairs:
        best = scipy_distances(graph, occ.shape, start)[tuple(goal)]
        result = plan(occ, start, goal, config, weights, guide, proximity=proximity)
        if not np.isfinite(best):
            assert int(result.status) == Status.NO_PATH
            continue
        assert int(result.status) == Status.OK
        assert path_error(occ, result, tuple(start), tuple(goal)) is None
        # integer keys round each surcharge to 1 / 13860 of a cell
        assert path_cost(result, proximity, weight) == pytest.approx(best, abs=1e-3)


@pytest.mark.parametrize(
    "engine",
    [
        e if e in DEFAULT_ENGINES else pytest.param(e, marks=pytest.mark.slow)
        for e in CLASSICAL_ENGINES
    ],
)
def test_zero_clearance_weight_keeps_lengths_exact(clutter, engine):
    occ, proximity, pairs = clutter
    config = AStarConfig(engine=engine, count_expanded=True)
    weights = AStarWeights.classical()
    graph = grid_graph(occ)
    for start, goal in pairs:
        exact = scipy_distances(graph, occ.shape, start)[tuple(goal)]
        with_plane = plan(occ, start, goal, config, weights, proximity=proximity)
        without = plan(occ, start, goal, config, weights)
        assert int(with_plane.status) == int(without.status)
        assert float(with_plane.length) == pytest.approx(exact, abs=1e-9) or not np.isfinite(exact)
        np.testing.assert_array_equal(with_plane.path_ij, without.path_ij)
        assert int(with_plane.expanded) == int(without.expanded)


def test_clearance_cost_trades_length_for_proximity(clutter):
    """The cost-optimal path is no shorter than the shortest and no nearer to walls in
    surcharge; on these queries it is strictly farther from them on at least one."""
    occ, proximity, pairs = clutter
    config, weights = AStarConfig(engine="relax"), AStarWeights.classical()
    farther = 0
    for start, goal in pairs:
        plain = plan(occ, start, goal, config, weights, proximity=proximity)
        kept = plan(occ, start, goal, config, weights.with_clearance(4.0), proximity=proximity)
        if int(plain.status) != Status.OK:
            continue
        assert float(kept.length) >= float(plain.length) - 1e-9
        near_plain = path_cost(plain, proximity, 1.0) - float(plain.length)
        near_kept = path_cost(kept, proximity, 1.0) - float(kept.length)
        assert near_kept <= near_plain + 1e-3
        farther += near_kept < near_plain - 1e-3
    assert farther >= 1


def test_plan_queries_clearance_weight(clutter):
    occ, _, pairs = clutter
    starts = [(int(s[1]), int(s[0])) for s, _ in pairs]
    goals = [(int(g[1]), int(g[0])) for _, g in pairs]
    weights = AStarWeights.classical()
    plain = plan_queries(occ, starts, goals, weights=weights)
    kept = plan_queries(occ, starts, goals, weights=weights.with_clearance(3.0))
    for a, b in zip(plain, kept, strict=True):
        assert a["status"] == b["status"]
        if a["length"] is not None:
            assert b["length"] >= a["length"] - 1e-9
    with pytest.raises(ValueError, match="clearance must be >= 0"):
        plan_queries(occ, starts, goals, weights=weights.with_clearance(-1.0))
    with pytest.raises(ValueError, match="clearance_decay_cells"):
        plan_queries(
            occ, starts, goals, weights=weights.with_clearance(1.0), clearance_decay_cells=0
        )


def test_pipeline_plans_with_the_proximity_of_its_keep_radius():
    """`plan_global` with a clearance weight searches the inflated grid with the proximity
    of radius plus margin and the decay, both in cells."""
    rng = np.random.default_rng(5)
    occ = random_grid(rng, (30, 30), 0.12)
    occ[[0, -1], :] = occ[:, [0, -1]] = True
    grid = make_grid(occ, resolution=0.2)
    robot = RobotConfig(radius_m=0.2)
    config = PipelineConfig("conventional", robot=robot, margin_m=0.02, clearance_weight=2.5)
    keep = config.keep_m / 0.2
    labels, _ = scipy.ndimage.label(~np.asarray(inflate(jnp.asarray(occ), keep)))
    largest = np.argmax(np.bincount(labels.ravel())[1:]) + 1
    region = np.argwhere(labels == largest)
    start, goal = region[0], region[-1]
    got = plan_global(grid, start, goal, config).path.search
    proximity = proximity_field(jnp.asarray(occ), keep, config.clearance_decay_m / 0.2)
    weights = config.search_weights(grid.shape)
    want = plan(
        inflate(jnp.asarray(occ), keep),
        start,
        goal,
        config.search_config(grid.shape),
        weights,
        proximity=proximity,
    )
    assert int(got.status) == int(want.status) == Status.OK
    np.testing.assert_array_equal(
        got.path_ij[: int(got.path_len)], want.path_ij[: int(want.path_len)]
    )
    with pytest.raises(ValueError, match="clearance_weight"):
        PipelineConfig("gap", clearance_weight=-0.5)
