"""The eager front door `gapjax.app.plan_queries`: rows, validation, threads, defaults."""

from __future__ import annotations

import dataclasses

import jax
import numpy as np
import pytest

from gapjax.app import plan_queries
from gapjax.search import RELAX_TILING, AStarConfig, AStarWeights, default_config
from gapjax.testing.traces import count_traces


def test_plan_queries_rows():
    occ = np.zeros((12, 12), bool)
    occ[3:9, 6] = True
    rows = plan_queries(occ, [[0, 5], [1, 1]], [[11, 5], [1, 1]], count_expanded=True)
    assert [r["status"] for r in rows] == ["OK", "OK"]
    assert rows[1]["length"] == 0.0 and rows[1]["pruned_xy"] == [[1, 1]]
    first = rows[0]
    assert first["pruned_length"] <= first["length"] + 1e-9
    assert first["pruned_xy"][0] == [0, 5] and first["pruned_xy"][-1] == [11, 5]
    assert first["time_s"] > 0 and first["expanded"] > 0
    assert plan_queries(occ, [[0, 5]], [[11, 5]])[0]["expanded"] is None  # counted if asked
    blocked = plan_queries(np.ones((4, 4), bool), [[0, 0]], [[3, 3]])
    assert blocked[0]["status"] == "NO_PATH" and blocked[0]["length"] is None
    with pytest.raises(ValueError, match="outside"):
        plan_queries(occ, [[12, 0]], [[0, 0]])
    with pytest.raises(ValueError, match="planner"):
        plan_queries(occ, [[0, 0]], [[1, 1]], planner="fast")


def test_plan_queries_traces_once_per_settings_and_shape():
    occ = np.zeros((9, 9), bool)
    occ[2:7, 4] = True
    with count_traces("plan_paths") as traces:
        first = plan_queries(occ, [[0, 4]], [[8, 4]])
        traced = traces.count
        occ[2:7, 5] = True  # other values, same shapes: no new trace
        second = plan_queries(occ, [[0, 4]], [[8, 4]])
    assert traced <= 1 and traces.count == traced
    assert second[0]["length"] != first[0]["length"]


@pytest.mark.parametrize("planner", ["classical", pytest.param("gap", marks=pytest.mark.slow)])
def test_plan_queries_threads_do_not_change_rows(planner):
    """Shares of 5 queries on 1, 2 and 3 threads (padded shares): the same rows in order."""
    rng = np.random.default_rng(5)
    occ = rng.random((14, 15)) < 0.2
    free = np.argwhere(~occ)[:, ::-1]  # x, y
    pick = rng.integers(0, len(free), (5, 2))
    starts, goals = free[pick[:, 0]], free[pick[:, 1]]
    rows = [plan_queries(occ, starts, goals, planner, threads=t) for t in (1, 2, 3)]
    for other in rows[1:]:
        for a, b in zip(rows[0], other, strict=True):
            assert {k: v for k, v in a.items() if k != "time_s"} == {
                k: v for k, v in b.items() if k != "time_s"
            }
    with pytest.raises(ValueError, match="threads"):
        plan_queries(occ, starts, goals, threads=0)


def test_plan_queries_gap_planner():
    occ = np.zeros((24, 24), bool)
    occ[:, 12] = True
    occ[10:13, 12] = False
    rows = plan_queries(occ, [[2, 2], [20, 20]], [[21, 21], [3, 3]], planner="gap")
    assert all(r["status"] == "OK" for r in rows)
    for r in rows:
        assert r["pruned_length"] <= r["length"] + 1e-9


def test_plan_queries_large_gap_planner_and_eq6():
    """Large maps: the gap planner runs the classical planner's tiled relaxation in gap mode
    (best-first up to 64 x 64); weights with Eq 6 run the full grid by default and are
    refused by an explicit tiled config."""
    occ = np.zeros((72, 72), bool)
    occ[:, 36] = True
    occ[30:34, 36] = False
    assert default_config("gap", occ.shape) == dataclasses.replace(RELAX_TILING, mode="gap")
    assert default_config("gap", (64, 64)).engine == "best_first"
    assert default_config("classical", occ.shape).engine == "relax_tiled"
    assert default_config("classical", (64, 64)).engine == "relax"
    assert default_config("classical", (512, 512)) == RELAX_TILING
    assert default_config("gap", occ.shape, eq6=True).engine == "full"
    rows = plan_queries(occ, [[5, 5]], [[66, 66]], planner="gap")
    assert rows[0]["status"] == "OK"
    exact = plan_queries(occ, [[5, 5]], [[66, 66]])[0]["length"]
    assert exact - 1e-9 <= rows[0]["length"] <= AStarWeights.routed().inflation_bound() * exact
    tiled = AStarConfig(mode="gap", engine="tiled", band=6.0)
    with pytest.raises(ValueError, match="Eq 6"):
        plan_queries(occ, [[5, 5]], [[66, 66]], "gap", config=tiled, weights=AStarWeights.paper())


def test_plan_queries_rejects_nan_weights_by_name():
    weights = AStarWeights.paper_static()._replace(h_cheb=np.asarray(np.nan))
    with pytest.raises(ValueError, match=r"AStarWeights\.h_cheb"):
        plan_queries(np.zeros((6, 6), bool), [[0, 0]], [[5, 5]], "gap", weights=weights)


def test_bucket_sides():
    from gapjax.app.queries import bucket_shape

    sides = [1, 16, 17, 21, 33, 37, 41, 64, 65, 81, 129, 257, 513]
    assert [bucket_shape((s, s))[0] for s in sides] == [
        16, 16, 20, 24, 40, 40, 48, 64, 80, 96, 160, 320, 640
    ]  # fmt: skip
    for side in range(1, 700):
        padded = bucket_shape((side, 1))[0]
        assert side <= padded <= max(16, 1.25 * side)


def test_bucket_padding_pads_the_gap_guide_with_no_gaps():
    from gapjax.app.map_data import pad_search_grid
    from gapjax.search import GapGuide

    mask = np.ones((3, 5), bool)
    centres = np.zeros((4, 2))
    guide = GapGuide(mask, np.full((3, 5), 2, np.int32), centres, centres, np.ones(4, bool))
    grid, padded = pad_search_grid(np.zeros((3, 5), bool), guide, (4, 8))
    assert np.asarray(grid).shape == (4, 8) and np.asarray(grid)[3:].all()
    assert np.asarray(grid)[:, 5:].all() and not np.asarray(grid)[:3, :5].any()
    assert np.asarray(padded.gap_mask)[:3, :5].all() and np.asarray(padded.gap_mask).sum() == 15
    assert (np.asarray(padded.region_label)[3:] == -1).all()
    assert padded.region_middle_ij is guide.region_middle_ij


@pytest.mark.slow  # five full-size maps in sweeps/bench_cli.py, slow too
def test_bucket_padding_leaves_every_result_unchanged(data_dir):
    """A 37 x 41 crop of den312d searched on its 40 x 48 bucket with a robot radius: the
    same results. (Both planners on five full-size maps: sweeps/bench_cli.py, in make
    test-slow.)"""
    from gapjax.app.queries import solve_queries
    from gapjax.maps import load_map

    occ = np.asarray(load_map(data_dir / "movingai/mapf/den312d.map").occupied)[20:57, 10:51]
    free = np.argwhere(~occ)
    rng = np.random.default_rng(3)
    starts, goals = (free[rng.choice(len(free), 6)][:, ::-1] for _ in range(2))
    for planner, radius in (("classical", 0.6),):
        plain, _ = solve_queries(occ, starts, goals, planner, inflate_cells=radius)
        padded, _ = solve_queries(occ, starts, goals, planner, inflate_cells=radius, bucket=True)
        assert np.asarray(plain.search.status).tolist().count(0) >= 3  # mostly found
        for a, b in zip(jax.tree.leaves(plain), jax.tree.leaves(padded), strict=True):
            a, b = np.asarray(a), np.asarray(b)
            if a.ndim == 3:  # path buffers: the padded grid's is longer
                assert np.all(b[:, a.shape[1] :] == b[:, -1:]) or b.shape == a.shape
                b = b[:, : a.shape[1]]
            np.testing.assert_array_equal(a, b)


def test_a_whole_path_buffer_holds_the_measured_lengths_or_any_path():
    """`whole_path_config`: a power of two of at least the lengths' cells (L + 1 for a path
    of length L), the free cells without lengths, never below the default buffer."""
    from gapjax.episode.global_half import whole_path_config
    from gapjax.search import AStarConfig

    occ = np.zeros((100, 100), bool)
    occ[::2, 1:] = True  # 5,050 free cells
    config = AStarConfig()  # default buffer 4 (H + W) = 800
    assert whole_path_config(config, occ, [1023.0]).path_capacity == 1024
    assert whole_path_config(config, occ, [1024.0, 7.5]).path_capacity == 2048
    assert whole_path_config(config, occ, [10.0]).path_capacity == 800
    assert whole_path_config(config, occ).path_capacity == 8192


@pytest.mark.slow  # two compiles on a 128 x 128 grid, one with a 2,048-cell path buffer
def test_a_path_longer_than_the_default_buffer_comes_out_whole(data_dir):
    """maze-128-128-2's longest scen query (1458.1 octile, about 1,200 cells) overflows the
    default 4 (H + W) = 1,024-cell buffer; the query is planned again with a whole-path
    buffer: status OK, MovingAI's optimal length, a connected path start -> goal."""
    from gapjax.app.queries import solve_queries
    from gapjax.maps import load_map, load_scen

    grid = load_map(data_dir / "movingai/mapf/maze-128-128-2.map")
    scen = load_scen(data_dir / "movingai/mapf/maze-128-128-2-random-1.scen", grid.shape)
    longest = int(np.argmax(scen.optimal))
    starts, goals = scen.start_xy[[longest, 0]], scen.goal_xy[[longest, 0]]
    paths, _ = solve_queries(grid.occupied, starts, goals, threads=1)
    assert np.asarray(paths.search.status).tolist() == [0, 0]
    np.testing.assert_allclose(paths.search.length, scen.optimal[[longest, 0]], atol=1e-6)
    count = int(paths.search.path_len[0])
    assert count > 4 * sum(grid.shape)  # longer than the default buffer
    assert paths.search.path_ij.shape[1] == 2048  # the power of 2 that holds 1458.1 + 1 cells
    cells = np.asarray(paths.search.path_ij[0])[:count]
    assert cells[0].tolist() == starts[0][::-1].tolist()
    assert cells[-1].tolist() == goals[0][::-1].tolist()
    assert np.all(np.abs(np.diff(cells, axis=0)).max(axis=1) == 1)  # one king move a step
    assert not np.asarray(grid.occupied)[tuple(cells.T)].any()
    assert int(paths.pruned.status[0]) == 0 and int(paths.pruned.count[0]) >= 2


def test_per_map_data_is_kept_between_calls_and_changes_nothing(data_dir):
    """`gapjax.app.map_data`: a second call on the same grid content reuses the inflated grid,
    gap map and room graph (0 s of per-map work) and returns the same paths; another grid,
    or another radius, is computed afresh."""
    from gapjax.app import map_data
    from gapjax.app.queries import solve_queries
    from gapjax.maps import load_map
    from gapjax.search import default_config

    occ = np.asarray(load_map(data_dir / "movingai/mapf/den312d.map").occupied)[20:57, 10:51]
    config = default_config("gap", occ.shape)
    map_data.clear_cache()
    first, seconds = map_data.map_data(occ, 0.6, None, 1.2, config, occ.shape)
    again, kept = map_data.map_data(occ.copy(), 0.6, None, 1.2, config, occ.shape)
    assert seconds > 0 and kept == 0.0 and again is first
    assert first.rooms is not None and first.guide is not None
    assert map_data.map_data(occ, 0.7, None, 1.2, config, occ.shape)[1] > 0  # one program
    assert map_data.map_data(~occ, 0.6, None, 1.2, config, occ.shape)[1] > 0
    free = np.argwhere(~np.asarray(first.occupied))
    rng = np.random.default_rng(4)
    starts, goals = (free[rng.choice(len(free), 4)][:, ::-1] for _ in range(2))
    settings = {"config": config, "weights": AStarWeights.landmarked(), "inflate_cells": 0.6}
    kept_paths, _ = solve_queries(occ, starts, goals, "gap", **settings)
    map_data.clear_cache()
    fresh_paths, _ = solve_queries(occ, starts, goals, "gap", **settings)
    for a, b in zip(jax.tree.leaves(kept_paths), jax.tree.leaves(fresh_paths), strict=True):
        np.testing.assert_array_equal(a, b)


def test_the_gap_planner_computes_landmark_planes_only_where_the_call_repays_them():
    """Up to 64 x 64 cells the default gap planner takes the landmark bound when the call has
    `LANDMARK_MIN_QUERIES` queries or the map's planes are kept, `routed()` otherwise: a few
    queries on a new map leave only the routed settings' per-map data behind, a large call
    computes the planes, and a later small call then plans with them."""
    from gapjax.app import map_data
    from gapjax.app.queries import solve_queries
    from gapjax.search.defaults import LANDMARK_MIN_QUERIES

    rng = np.random.default_rng(5)
    occ = rng.random((24, 28)) < 0.2
    free = np.argwhere(~occ)[:, ::-1]
    starts, goals = (free[rng.choice(len(free), LANDMARK_MIN_QUERIES)] for _ in range(2))
    landmarked = default_config("gap", occ.shape)
    routed = dataclasses.replace(RELAX_TILING, mode="gap")
    assert landmarked.landmarks > 0 and routed.landmarks == 0
    map_data.clear_cache()

    def kept(config):
        return map_data.kept(occ, 0.0, None, 1.0, config, occ.shape)

    few, _ = solve_queries(occ, starts[:4], goals[:4], "gap")
    assert kept(routed) and not kept(landmarked)
    solve_queries(occ, starts, goals, "gap")
    assert kept(landmarked)
    again, _ = solve_queries(occ, starts[:4], goals[:4], "gap")
    settings = {"config": landmarked, "weights": AStarWeights.landmarked()}
    with_planes, _ = solve_queries(occ, starts[:4], goals[:4], "gap", **settings)
    for a, b in zip(jax.tree.leaves(again), jax.tree.leaves(with_planes), strict=True):
        np.testing.assert_array_equal(a, b)
    found = np.asarray(few.search.status) == 0
    np.testing.assert_array_equal(found, np.asarray(again.search.status) == 0)
    map_data.clear_cache()  # landmark weights given, the settings left out: planes made
    weights = {"weights": AStarWeights.landmarked()}
    given, _ = solve_queries(occ, starts[:4], goals[:4], "gap", **weights)
    assert kept(landmarked)
    for a, b in zip(jax.tree.leaves(given), jax.tree.leaves(with_planes), strict=True):
        np.testing.assert_array_equal(a, b)
