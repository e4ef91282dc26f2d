"""Line of sight, gap-point pruning and turning points (gapjax.path) against references."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import scen_queries
from hypothesis import given, settings
from hypothesis import strategies as st

from gapjax.core import Status
from gapjax.maps import inflate, make_grid
from gapjax.path import (
    PruneConfig,
    gap_points,
    line_of_sight,
    prune_path,
    simplify_line_of_sight,
    turning_points,
)
from gapjax.search import AStarConfig, AStarWeights, plan
from gapjax.testing.prune import los_reference, walk_reference

BATCHED_LOS = jax.jit(jax.vmap(line_of_sight, in_axes=(None, 0, 0)))


# ---------------------------------------------------------------- references
def turning_reference(points, threshold_deg=10.0):
    count = 0
    for p, q, r in zip(points[:-2], points[1:-1], points[2:], strict=True):
        d1, d2 = np.subtract(q, p).astype(float), np.subtract(r, q).astype(float)
        cosine = np.dot(d1, d2) / (np.linalg.norm(d1) * np.linalg.norm(d2))
        if math.degrees(math.acos(np.clip(cosine, -1.0, 1.0))) > threshold_deg:
            count += 1
    return count


def check_pruned(occ, pruned, path, n):
    """Waypoints: an in-order subsequence of the path from start to goal, segments free."""
    k = int(pruned.count)
    way = [tuple(p) for p in np.asarray(pruned.waypoints_ij)[:k]]
    cells = [tuple(p) for p in np.asarray(path)[:n]]
    assert way[0] == cells[0] and way[-1] == cells[-1]
    positions = [cells.index(p) for p in way]
    assert positions == sorted(positions)
    for a, b in zip(way[:-1], way[1:], strict=True):
        assert los_reference(occ, a, b), (a, b)
    length = sum(np.hypot(*np.subtract(b, a)) for a, b in zip(way[:-1], way[1:], strict=True))
    assert abs(float(pruned.length) - length) < 1e-9
    return way


# ---------------------------------------------------------------- line of sight
@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), density=st.floats(0.0, 0.3))
def test_line_of_sight_matches_exact_supercover(seed, density):
    rng = np.random.default_rng(seed)
    occ = rng.random((9, 10)) < density
    cells = rng.integers(0, [9, 10], (16, 2))
    a_cells, b_cells = cells[:8], cells[8:]
    got = BATCHED_LOS(occ, a_cells, b_cells)
    want = [los_reference(occ, tuple(a), tuple(b)) for a, b in zip(a_cells, b_cells, strict=True)]
    np.testing.assert_array_equal(np.asarray(got), want)


def test_line_of_sight_corner_is_conservative():
    occ = np.zeros((3, 3), bool)
    occ[0, 1] = True
    assert not bool(line_of_sight(occ, (0, 0), (1, 1)))  # passes the corner of (0, 1)
    assert bool(line_of_sight(occ, (1, 0), (2, 1)))
    assert bool(line_of_sight(occ, (2, 2), (2, 2)))
    assert not bool(line_of_sight(occ, (0, 1), (0, 1)))


# ---------------------------------------------------------------- pruning
def _planned(rng, shape=(20, 22), density=0.25):
    while True:
        occ = rng.random(shape) < density
        free = np.argwhere(~occ)
        start, goal = (tuple(free[k]) for k in rng.integers(0, len(free), 2))
        result = plan(occ, start, goal, AStarConfig(path_capacity=200), AStarWeights.classical())
        if int(result.status) == Status.OK and int(result.path_len) > 3:
            return occ, result


def test_simplify_and_prune_are_collision_free_and_shorter():
    rng = np.random.default_rng(0)
    simplify = jax.jit(simplify_line_of_sight)
    prune = jax.jit(prune_path)
    for _ in range(6):
        occ, result = _planned(rng)
        n = int(result.path_len)
        gap_mask = rng.random(occ.shape) < 0.3
        for pruned in (
            simplify(occ, result.path_ij, result.path_len),
            prune(occ, result.path_ij, result.path_len, gap_mask),
        ):
            assert int(pruned.status) == Status.OK
            check_pruned(occ, pruned, result.path_ij, n)
            assert float(pruned.length) <= float(result.length) + 1e-9
            assert int(pruned.count) <= n


def test_chunked_sight_equals_one_vmapped_loop():
    """Path buffers longer than `PruneConfig.sight_chunk` check their rays in chunks and skip
    empty ones; the waypoints must be those of one loop over the whole buffer."""
    rng = np.random.default_rng(3)
    gap_mask = rng.random((20, 22)) < 0.3  # the shape of `_planned`'s grids

    def both(occ, result, config):
        return (
            simplify_line_of_sight(occ, result.path_ij, result.path_len, config),
            prune_path(occ, result.path_ij, result.path_len, gap_mask, config),
        )

    for _ in range(4):
        occ, result = _planned(rng)
        assert result.path_ij.shape[0] > 8 * 3  # several chunks of 8
        chunked = both(occ, result, PruneConfig(sight_chunk=8))
        whole = both(occ, result, PruneConfig(sight_chunk=4096))
        for a, b in zip(chunked, whole, strict=True):
            np.testing.assert_array_equal(a.waypoints_ij, b.waypoints_ij)
            assert int(a.count) == int(b.count) and int(a.status) == int(b.status)


def test_a_sight_window_keeps_valid_waypoints_and_a_wide_one_changes_nothing():
    """`PruneConfig.sight_window` (the whole-path replans' pruning): each jump looks a window
    of slots ahead; the waypoints stay an in-order subsequence with free segments, a window
    of 4 slots jumps at most 3 nodes (checked against the path), and a window as long as
    the buffer gives the unwindowed waypoints."""
    rng = np.random.default_rng(6)
    gap_mask = rng.random((20, 22)) < 0.3
    for _ in range(3):
        occ, result = _planned(rng)
        n = int(result.path_len)
        cells = [tuple(c) for c in np.asarray(result.path_ij)[:n]]
        slots = result.path_ij.shape[0]
        path = (result.path_ij, result.path_len)
        for prune in (
            lambda c, occ=occ, path=path: simplify_line_of_sight(occ, *path, c),
            lambda c, occ=occ, path=path: prune_path(occ, *path, gap_mask, c),
        ):
            narrow = prune(PruneConfig(sight_window=4, smooth=False))
            way = check_pruned(occ, narrow, result.path_ij, n)
            steps = np.diff([cells.index(w) for w in way])
            assert np.all((steps >= 1) & (steps <= 3))
            wide, plain = prune(PruneConfig(sight_window=slots)), prune(PruneConfig())
            np.testing.assert_array_equal(wide.waypoints_ij, plain.waypoints_ij)
            assert int(wide.count) == int(plain.count)


def _maze_paths(data_dir, rows):
    """MovingAI maze-32-32-2 (2-cell corridors, winding paths): the grid and the exact
    classical search's paths of ``rows`` of its scen file."""
    occ, starts, goals, _ = scen_queries(
        data_dir, "movingai/mapf/maze-32-32-2.map", "movingai/mapf/maze-32-32-2-random-1.scen", rows
    )
    config, weights = AStarConfig(path_capacity=512), AStarWeights.classical()
    return occ, [plan(occ, s, g, config, weights) for s, g in zip(starts, goals, strict=True)]


def test_the_reach_bound_holds_between_every_pair_in_sight_on_shortest_paths(data_dir):
    """`simplify_line_of_sight(shortest=True)`'s premise, by brute force: on an exact search's
    path, any two nodes in sight of each other (the exact reference) are at most their
    Manhattan distance apart along the path."""
    occ, results = _maze_paths(data_dir, [0, 40, 80])
    rng = np.random.default_rng(8)
    cases = [(occ, result) for result in results] + [_planned(rng) for _ in range(3)]
    for grid, result in cases:
        cells = np.asarray(result.path_ij)[: int(result.path_len)]
        steps = np.linalg.norm(np.diff(cells, axis=0), axis=1)
        along = np.concatenate([[0.0], np.cumsum(steps)])
        pairs = 0
        for a in range(len(cells)):
            for j in range(a + 1, len(cells)):
                if los_reference(grid, tuple(cells[a]), tuple(cells[j])):
                    pairs += 1
                    assert along[j] - along[a] <= np.abs(cells[j] - cells[a]).sum() + 1e-9
        assert pairs >= len(cells) - 1


def test_the_shortest_path_walk_keeps_every_waypoint_of_the_reference(data_dir):
    """With ``shortest=True`` fewer rays are cast, not other waypoints: the plain-loop walk's
    (every ray) on winding maze paths and random grids, and with a sight window and a
    clearance radius the waypoints of every ray."""
    occ, results = _maze_paths(data_dir, [5, 85, 125])
    cases = [(occ, result) for result in results]
    rng = np.random.default_rng(9)
    cases += [_planned(rng, density=0.3) for _ in range(2)]
    simplify = jax.jit(simplify_line_of_sight, static_argnames="config")
    windowed = PruneConfig(sight_window=16, keep_clearance=0.2)
    for occ, result in cases:
        path = (result.path_ij, result.path_len)
        skipping = simplify(occ, *path, windowed, occ, True)
        every = simplify(occ, *path, windowed, occ, False)
        np.testing.assert_array_equal(skipping.waypoints_ij, every.waypoints_ij)
        assert int(skipping.count) == int(every.count)
        pruned = simplify(occ, *path, PruneConfig(), None, True)
        cells = [tuple(int(v) for v in c) for c in np.asarray(path[0])[: int(path[1])]]
        sees = lambda a, b, occ=occ: los_reference(occ, a, b)  # noqa: E731
        got = [tuple(p) for p in np.asarray(pruned.waypoints_ij)[: int(pruned.count)]]
        assert got == walk_reference(cells, [True] * len(cells), sees, "farthest")


def test_the_shortest_path_walk_casts_no_ray_beyond_reach():
    """On a path that is not shortest (a U-shaped detour on an empty grid) ``shortest=True``
    skips the nodes the bound rules out, here the goal in plain sight of the start: the flag
    acts, and only a shortest path may set it."""
    detour = [(5, c) for c in range(0, 6)] + [(r, 5) for r in (4, 3, 2)]
    detour += [(2, c) for c in range(4, -1, -1)]
    path = np.array(detour + [detour[-1]] * 4, np.int32)
    occ = np.zeros((8, 8), bool)
    plain = simplify_line_of_sight(occ, path, len(detour))
    skipping = simplify_line_of_sight(occ, path, len(detour), shortest=True)
    assert int(plain.count) == 2  # start -> goal
    assert int(skipping.count) > 2


def test_prune_reduces_to_baseline_without_or_with_all_gap_cells():
    rng = np.random.default_rng(1)
    for _ in range(4):
        occ, result = _planned(rng)
        base = simplify_line_of_sight(occ, result.path_ij, result.path_len)
        for gap_mask in (np.zeros(occ.shape, bool), np.ones(occ.shape, bool)):
            pruned = prune_path(occ, result.path_ij, result.path_len, gap_mask)
            np.testing.assert_array_equal(pruned.waypoints_ij, base.waypoints_ij)
            assert int(pruned.count) == int(base.count)


def test_prune_passes_through_gap_points_in_sight_order():
    """A wall with a one-cell door: the door is a gap point and must stay a waypoint when the
    goal is not visible from the start."""
    occ = np.zeros((11, 11), bool)
    occ[:, 5] = True
    occ[2, 5] = False
    gap_mask = np.zeros_like(occ)
    gap_mask[2, 5] = True
    result = plan(occ, (9, 1), (9, 9), AStarConfig(), AStarWeights.classical())
    pruned = prune_path(occ, result.path_ij, result.path_len, gap_mask)
    way = check_pruned(occ, pruned, result.path_ij, int(result.path_len))
    assert (2, 5) in way
    assert np.all(np.asarray(gap_points(result.path_ij, result.path_len, gap_mask)).sum() == 3)


def test_collision_status_when_path_crosses_inflated_cells():
    occ = np.zeros((9, 9), bool)
    occ[4, 4] = True
    result = plan(occ, (3, 0), (3, 8), AStarConfig(), AStarWeights.classical())
    inflated = inflate(jnp.asarray(occ), 1.5)
    pruned = simplify_line_of_sight(inflated, result.path_ij, result.path_len)
    assert int(pruned.status) == Status.COLLISION
    ok = simplify_line_of_sight(occ, result.path_ij, result.path_len)
    assert int(ok.status) == Status.OK and int(ok.count) == 2


def test_empty_and_single_cell_paths():
    occ = np.zeros((5, 5), bool)
    none = plan(np.ones((5, 5), bool), (0, 0), (4, 4), AStarConfig(), AStarWeights.classical())
    pruned = simplify_line_of_sight(occ, none.path_ij, none.path_len)
    assert int(pruned.status) == Status.NO_PATH and int(pruned.count) == 0
    assert np.isinf(float(pruned.length))
    same = plan(occ, (2, 2), (2, 2), AStarConfig(), AStarWeights.classical())
    pruned = prune_path(occ, same.path_ij, same.path_len, np.zeros((5, 5), bool))
    assert int(pruned.status) == Status.OK and int(pruned.count) == 1
    assert float(pruned.length) == 0.0


def test_overflow_status():
    rng = np.random.default_rng(2)
    occ, result = _planned(rng, density=0.35)
    full = simplify_line_of_sight(occ, result.path_ij, result.path_len)
    if int(full.count) < 3:
        pytest.skip("path too simple")
    small = simplify_line_of_sight(occ, result.path_ij, result.path_len, PruneConfig(capacity=2))
    assert int(small.status) == Status.PATH_OVERFLOW


def test_vmap_equals_loop():
    rng = np.random.default_rng(4)
    occ, _ = _planned(rng)
    free = np.argwhere(~occ)
    pick = rng.integers(0, len(free), (4, 2))
    results = jax.vmap(plan, in_axes=(None, 0, 0, None, None))(
        occ,
        free[pick[:, 0]],
        free[pick[:, 1]],
        AStarConfig(path_capacity=200),
        AStarWeights.classical(),
    )
    batched = jax.vmap(simplify_line_of_sight, in_axes=(None, 0, 0))(
        occ, results.path_ij, results.path_len
    )
    for k in range(4):
        single = simplify_line_of_sight(occ, results.path_ij[k], results.path_len[k])
        for field in single._fields:
            np.testing.assert_array_equal(
                np.asarray(getattr(batched, field))[k], np.asarray(getattr(single, field))
            )


# ---------------------------------------------------------------- turning points
def test_turning_points_match_reference():
    rng = np.random.default_rng(6)
    for _ in range(5):
        occ, result = _planned(rng)
        n = int(result.path_len)
        path = np.asarray(result.path_ij)
        assert int(turning_points(result.path_ij, result.path_len)) == turning_reference(path[:n])
        pruned = simplify_line_of_sight(occ, result.path_ij, result.path_len)
        k = int(pruned.count)
        got = int(turning_points(pruned.waypoints_ij, pruned.count))
        assert got == turning_reference(np.asarray(pruned.waypoints_ij)[:k])
    assert int(turning_points(np.array([[0, 0], [0, 1], [0, 0]]), 3)) == 1
    kink = np.array([[0, 0], [0, 10], [1, 20]])  # a 5.7 degree heading change
    assert int(turning_points(kink, 3)) == 0 and int(turning_points(kink, 3, 5.0)) == 1
    rng = np.random.default_rng(7)
    for _ in range(50):
        points = np.cumsum(rng.integers(-6, 7, (8, 2)), axis=0)
        points = points[np.any(np.diff(points, axis=0, prepend=points[:1] - 1) != 0, axis=1)]
        threshold = float(rng.uniform(0, 60))
        got = int(turning_points(points, len(points), threshold))
        assert got == turning_reference(points, threshold)


def test_plot_global_plan(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from gapjax.plot.paths import plot_global_plan

    occ = np.zeros((10, 10), bool)
    occ[2:8, 5] = True
    result = plan(occ, (5, 1), (5, 9), AStarConfig(), AStarWeights.classical())
    pruned = simplify_line_of_sight(occ, result.path_ij, result.path_len)
    ax = plot_global_plan(
        make_grid(occ, 0.5),
        result.path_ij,
        result.path_len,
        pruned.waypoints_ij,
        pruned.count,
        gap_mask=occ.T,
        title="t",
    )
    ax.figure.savefig(tmp_path / "plan.png")
    assert (tmp_path / "plan.png").stat().st_size > 0
    assert len(ax.lines) == 2
    start = ax.lines[0].get_xydata()[0]  # metres: column 1, row 5 of ten at 0.5 m
    np.testing.assert_allclose(start, [(1 + 0.5) * 0.5, (10 - 1 - 5 + 0.5) * 0.5])
