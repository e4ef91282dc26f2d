"""Gap-middle pruning, the neighbour walk, smoothing and exact clearance (gapjax.path)
against the plain-loop references of `gapjax.testing.prune`."""

from __future__ import annotations

import itertools

import jax
import numpy as np
import pytest

from gapjax.core import Status
from gapjax.gaps import GapConfig, gap_map
from gapjax.maps import inflate
from gapjax.maps.clearance import segment_keeps
from gapjax.path import GapCrossings, PruneConfig, prune_path, shared_radius, with_clearance
from gapjax.search import AStarConfig, AStarWeights, plan
from gapjax.testing.prune import keeps_reference, prune_reference
from gapjax.testing.traces import count_traces


def _walls(rng, shape=(24, 26)):
    """Bordered grid with 2-3 walls, each pierced by one or two gaps, plus clutter."""
    occ = np.zeros(shape, bool)
    occ[[0, -1], :] = occ[:, [0, -1]] = True
    columns = np.sort(rng.choice(np.arange(5, shape[1] - 5), rng.integers(2, 4), replace=False))
    for col in columns:
        occ[:, col] = True
        for _ in range(rng.integers(1, 3)):
            top = rng.integers(2, shape[0] - 7)
            occ[top : top + rng.integers(2, 6), col] = False
    clutter = rng.random(shape) < 0.04
    return occ | clutter


def _case(rng, radius):
    """A planned query on a wall map: (obstacles, inflated grid, gap map, path cells)."""
    while True:
        occ = _walls(rng)
        inflated = np.asarray(inflate(occ, radius)) if radius else occ
        free = np.argwhere(~inflated[:, :4]), np.argwhere(~inflated[:, -4:])
        if min(len(f) for f in free) == 0:
            continue
        start = tuple(free[0][rng.integers(len(free[0]))])
        goal = free[1][rng.integers(len(free[1]))] + (0, occ.shape[1] - 4)
        result = plan(inflated, start, tuple(goal), AStarConfig(), AStarWeights.classical())
        if int(result.status) == Status.OK:
            gaps = gap_map(occ, GapConfig.from_robot(occ.shape, 1.0))
            return occ, inflated, gaps, result


CONFIGS = [
    PruneConfig(gap_points=g, walk=w, smooth=s)
    for g, w, s in itertools.product(("cells", "middle"), ("farthest", "neighbours"), (1, 0))
]
FAST = [CONFIGS[k] for k in (0, 3, 5, 6)]  # each option's values twice, the default first
SLOW = [c for c in CONFIGS if c not in FAST]


@pytest.mark.parametrize("radius", [0.0, pytest.param(0.4, marks=pytest.mark.slow)])
def test_prune_matches_loop_reference(radius):
    _check_against_reference(radius, FAST)


@pytest.mark.slow  # four more settings, one program each (make test-slow)
@pytest.mark.parametrize("radius", [0.0, 0.4])
def test_prune_matches_loop_reference_other_settings(radius):
    _check_against_reference(radius, SLOW)


def _check_against_reference(radius, configs):
    rng = np.random.default_rng(11 if radius else 12)
    for _ in range(3):
        occ, inflated, gaps, result = _case(rng, radius)
        n = int(result.path_len)
        path = np.asarray(result.path_ij)[:n]
        crossings = GapCrossings.from_gapmap(gaps)
        for config in configs:
            config = with_clearance(config, radius)
            got = prune_path(
                inflated, result.path_ij, result.path_len, gaps.gap_mask, config, crossings, occ
            )
            assert int(got.status) == Status.OK, config
            want = prune_reference(
                inflated,
                path,
                np.asarray(gaps.gap_mask),
                config,
                [np.asarray(x) for x in crossings],
                occ,
            )
            k = int(got.count)
            assert [tuple(p) for p in np.asarray(got.waypoints_ij)[:k].tolist()] == want, config
            if radius:  # every segment keeps the radius, slanted ones the slack too
                points = np.asarray(got.waypoints_ij)[:k]
                for a, b in zip(points[:-1], points[1:], strict=True):
                    delta = np.abs(b - a)
                    exempt = delta.max() <= 1 or delta.min() == 0
                    keep = radius + (0.0 if exempt else config.sight_slack)
                    assert keeps_reference(occ, a, b, keep), (config, a, b)


def test_middle_moves_the_crossing_to_the_door_middle():
    occ = np.zeros((30, 36), bool)
    occ[:, 18] = True
    occ[8:13, 18] = False  # a 5-cell door, rows 8..12, middle row 10
    gaps = gap_map(occ, GapConfig.from_robot(occ.shape, 1.0))
    result = plan(occ, (4, 3), (4, 32), AStarConfig(), AStarWeights.classical())
    crossing = [tuple(c) for c in np.asarray(result.path_ij)[: int(result.path_len)]]
    assert (8, 18) in crossing  # the A* path crosses the door next to the jamb
    crossings = GapCrossings.from_gapmap(gaps)
    ends = (result.path_ij, result.path_len, gaps.gap_mask)
    middle = prune_path(occ, *ends, PruneConfig(gap_points="middle", smooth=False), crossings)
    assert [10, 18] in np.asarray(middle.waypoints_ij)[: int(middle.count)].tolist()
    cells = prune_path(occ, *ends, PruneConfig())
    assert [10, 18] not in np.asarray(cells.waypoints_ij)[: int(cells.count)].tolist()
    with pytest.raises(ValueError, match="crossings"):
        prune_path(occ, *ends, PruneConfig(gap_points="middle"))


def test_radii_of_one_window_share_one_program_and_keep_the_loop_references_waypoints():
    """`shared_radius`: two robot radii whose window is ``ceil(r + slack)`` = 1 cell run one
    traced program (the radius traced), each with the waypoints of the plain-loop reference
    of its own exact radius; a traced radius in `segment_keeps` agrees with the reference."""
    rng = np.random.default_rng(13)
    programs, counts = set(), []
    with count_traces("prune_path") as traces:
        for radius in (0.4, 0.7):
            config, keep = shared_radius(with_clearance(PruneConfig(), radius))
            programs.add(config)
            assert float(keep) == radius and config.keep_clearance >= radius
            occ, inflated, gaps, result = _case(rng, radius)
            ends = (result.path_ij, result.path_len, gaps.gap_mask)
            got = prune_path(inflated, *ends, config, None, occ, keep)
            exact = with_clearance(PruneConfig(), radius)
            path = np.asarray(result.path_ij)[: int(result.path_len)]
            want = prune_reference(inflated, path, np.asarray(gaps.gap_mask), exact, None, occ)
            k = int(got.count)
            assert [tuple(p) for p in np.asarray(got.waypoints_ij)[:k].tolist()] == want
            counts.append(traces.count)
    assert len(programs) == 1 and counts[0] == counts[1]  # the second radius: no new trace
    keeps = jax.jit(segment_keeps, static_argnames="reach_cells")
    for _ in range(20):
        occ = rng.random((12, 12)) < 0.12
        a, b = rng.integers(0, 12, (2, 2))
        radius = float(rng.choice([0.2, 0.45, 0.9, 1.6]))
        got = bool(keeps(occ, a, b, radius, reach_cells=2))
        assert got == keeps_reference(occ, a, b, radius)


def test_keep_clearance_keeps_the_radius_where_cell_sight_does_not():
    rng = np.random.default_rng(5)
    for _ in range(40):
        occ = rng.random((12, 12)) < 0.12
        a, b = rng.integers(0, 12, (2, 2))
        radius = float(rng.choice([0.2, 0.45, 0.9]))
        assert bool(segment_keeps(occ, a, b, radius)) == keeps_reference(occ, a, b, radius)
    occ = np.zeros((6, 8), bool)
    occ[2, 4] = True  # row 1 runs 0.5 cells from its square
    assert bool(segment_keeps(occ, (1, 0), (1, 7), 0.5))  # at the radius: keeps it
    assert not bool(segment_keeps(occ, (1, 0), (1, 7), 0.51))
    assert not bool(segment_keeps(occ, (0, 0), (4, 7), 0.0))  # through the square
    with pytest.raises(ValueError, match="un-inflated"):
        prune_path(occ, np.zeros((4, 2), int), 1, occ, PruneConfig(keep_clearance=0.3))
    with pytest.raises(ValueError, match="gap_points"):
        PruneConfig(gap_points="centres")
