"""Reference implementations (numpy loops, heapq, scipy) that tests and benchmarks compare
gapjax against, and test helpers. Nothing in the library imports this package."""

from gapjax.testing.gaps import bfs_labels, oracle_gap_map, scipy_gap_map
from gapjax.testing.search import (
    astar_f_plane,
    best_first_astar,
    dijkstra,
    free_cells,
    grid_graph,
    heapq_astar,
    layered_astar,
    neighbors,
    octile,
    octile_plane,
    path_error,
    random_grid,
    scipy_distances,
)
from gapjax.testing.traces import count_traces
from gapjax.testing.trajectory import bpoly, kkt_residual, solve_kkt

__all__ = [
    "astar_f_plane",
    "best_first_astar",
    "bfs_labels",
    "bpoly",
    "count_traces",
    "dijkstra",
    "free_cells",
    "grid_graph",
    "heapq_astar",
    "kkt_residual",
    "layered_astar",
    "neighbors",
    "octile",
    "octile_plane",
    "oracle_gap_map",
    "path_error",
    "random_grid",
    "scipy_distances",
    "scipy_gap_map",
    "solve_kkt",
]
