"""Continuous clearance (`gapjax.maps.clearance`) against numpy brute force."""

import numpy as np
import pytest

from gapjax.app import plan_queries
from gapjax.maps.clearance import pieces_bound, point_clearance, polyline_clearance


def _brute_point(occupied, point, cap):
    """min(distance from ``point`` to every obstacle square, cap), by numpy over all cells."""
    cells = np.argwhere(occupied).astype(float)
    if len(cells) == 0:
        return cap
    gap = np.maximum(np.abs(point[None] - cells) - 0.5, 0.0)
    return min(np.sqrt((gap**2).sum(-1)).min(), cap)


def test_point_clearance_equals_brute_force():
    rng = np.random.default_rng(0)
    for _ in range(12):
        occupied = rng.random((12, 15)) < 0.15
        points = rng.uniform(-2, 16, size=(60, 2))  # some off the map (free there)
        got = np.asarray(point_clearance(occupied, points, cap=3))
        want = [_brute_point(occupied, p, 3) for p in points]
        np.testing.assert_allclose(got, want, atol=1e-12)


def test_polyline_clearance_is_the_minimum_along_the_segments():
    """Against 4,000 samples a segment: never above the sampled minimum, and within the
    sampling's resolution of it (the distance is 1-Lipschitz)."""
    rng = np.random.default_rng(1)
    for _ in range(12):
        occupied = rng.random((12, 15)) < 0.12
        polyline = rng.uniform(0, 14, size=(6, 2))
        count = int(rng.integers(1, 7))
        got = float(polyline_clearance(occupied, polyline, count, max_pieces=64, cap=3))
        t = np.linspace(0.0, 1.0, 4000)[:, None]
        a, b = polyline[: count - 1], polyline[1:count]
        dense = [p + t * (q - p) for p, q in zip(a, b, strict=True)] or [polyline[:1]]
        want = min(_brute_point(occupied, p, 3) for p in np.concatenate(dense))
        assert want - 0.01 < got <= want + 1e-12


def test_polyline_clearance_at_a_corner_and_limits():
    occupied = np.zeros((9, 9), bool)
    occupied[4, 4] = True  # square [3.5, 4.5] x [3.5, 4.5]
    # a diagonal passing the corner (3.5, 3.5) at distance d: the line row + col = 7 - s
    s = 0.4
    line = np.array([[7.0 - s, 0.0], [0.0, 7.0 - s]])
    got = float(polyline_clearance(occupied, line, 2, max_pieces=32))
    assert got == pytest.approx(s / np.sqrt(2), abs=1e-12)
    # the vertices alone are far: only the continuous measure sees the corner
    assert float(np.min(point_clearance(occupied, line))) > 2
    through = np.array([[4.0, 0.0], [4.0, 8.0]])  # crosses the obstacle
    assert float(polyline_clearance(occupied, through, 2, max_pieces=32)) == 0.0
    assert float(polyline_clearance(occupied, through, 0, max_pieces=32)) == 3.0  # no points
    one = np.array([[4.0, 6.0], [0.0, 0.0]])
    assert float(polyline_clearance(occupied, one, 1, max_pieces=32)) == pytest.approx(1.5)
    assert pieces_bound([10.2, np.inf], [3, 0]) == 8  # ceil(10.2 / 4) + 3 -> 8


def test_plan_rows_report_the_pruned_polylines_clearance():
    """A corridor 12 cells high (walls on rows 0 and 11): the straight path on row 5 keeps
    4.5 cells from the walls' squares, 2.5 with a robot radius of 2 cells."""
    occupied = np.zeros((12, 12), bool)  # the shape of test_app_queries' grids
    occupied[[0, 11], :] = True
    (row,) = plan_queries(occupied, [[0, 5]], [[11, 5]], inflate_cells=2.0)
    assert row["pruned_xy"] == [[0, 5], [11, 5]]
    assert row["pruned_min_clearance"] == pytest.approx(2.5, abs=1e-12)
    occupied[:, 6] = True  # no way through
    (blocked,) = plan_queries(occupied, [[0, 5]], [[11, 5]])
    assert blocked["status"] == "NO_PATH" and blocked["pruned_min_clearance"] is None


def test_bucketed_clearance_equals_the_maps_own():
    """Padding with free cells (the command line's buckets) changes no clearance."""
    from gapjax.app.queries import pruned_clearances, solve_queries

    occupied = np.zeros((12, 12), bool)
    occupied[[0, 11], :] = True
    occupied[4:8, 6] = True
    paths, _ = solve_queries(occupied, [[0, 5], [11, 2]], [[11, 5], [1, 9]], inflate_cells=0.3)
    own = pruned_clearances(occupied, paths, 0.3)
    np.testing.assert_allclose(pruned_clearances(occupied, paths, 0.3, bucket=True), own)
    assert np.all(np.isfinite(own))
