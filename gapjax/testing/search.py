"""Reference searches on occupancy grids: plain Python (heapq, sets) and scipy.

These follow the MovingAI move rule directly (8-connected, cardinal 1, diagonal sqrt 2, no
corner cutting unless asked), independent of the engines under test. Cells are (row, col)
tuples; grids are (H, W) bool numpy arrays, True = obstacle.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
import scipy.sparse
import scipy.sparse.csgraph

from gapjax.core.grid_ops import DIRECTIONS, SQRT2, grid_metric


def neighbors(occ, cell, connectivity=8, corner_cutting=False):
    """Valid moves out of ``cell`` as ((row, col), cost)."""
    height, width = occ.shape
    i, j = cell
    for di, dj in DIRECTIONS[:connectivity]:
        a, b = i + di, j + dj
        if not (0 <= a < height and 0 <= b < width) or occ[a, b]:
            continue
        if di and dj and not corner_cutting and (occ[i + di, j] or occ[i, j + dj]):
            continue
        yield (a, b), (SQRT2 if di and dj else 1.0)


def dijkstra(occ, start, connectivity=8, corner_cutting=False) -> np.ndarray:
    """heapq Dijkstra: (H, W) distances from ``start`` (inf where unreachable)."""
    dist = np.full(occ.shape, np.inf)
    if occ[start]:
        return dist
    dist[start] = 0.0
    heap = [(0.0, start)]
    while heap:
        d, cell = heapq.heappop(heap)
        if d > dist[cell]:
            continue
        for nxt, cost in neighbors(occ, cell, connectivity, corner_cutting):
            if d + cost < dist[nxt]:
                dist[nxt] = d + cost
                heapq.heappush(heap, (d + cost, nxt))
    return dist


def octile(a, b) -> float:
    """Octile distance between cells ``a`` and ``b``."""
    return float(grid_metric(a[0] - b[0], a[1] - b[1]))


def heapq_astar(occ, start, goal) -> tuple[float, int]:
    """Textbook heapq A* (octile heuristic, ties to the larger g): (length, cells closed,
    the goal included). Length inf and every reachable cell closed without a path."""
    start, goal = tuple(start), tuple(goal)
    g = {start: 0.0}
    heap = [(octile(start, goal), 0.0, start)]
    closed = set()
    while heap:
        _, _, cell = heapq.heappop(heap)
        if cell in closed:
            continue
        closed.add(cell)
        if cell == goal:
            return g[cell], len(closed)
        for nxt, cost in neighbors(occ, cell):
            cand = g[cell] + cost
            if cand < g.get(nxt, math.inf) - 1e-12:
                g[nxt] = cand
                heapq.heappush(heap, (cand + octile(nxt, goal), -cand, nxt))
    return math.inf, len(closed)


def best_first_astar(occ, start, goal, h_keys, connectivity=8, corner_cutting=False):
    """heapq A* in integer keys (cardinal 13860, diagonal 19601) closing the open cell with
    the lowest f, then the highest g, then the lowest raster index; a cell whose g improves
    re-opens. ``h_keys``: (H, W) int heuristic keys. Returns (goal cost key or None, closures
    with the goal, the goal's path cells start -> goal or [])."""
    start, goal = tuple(int(x) for x in start), tuple(int(x) for x in goal)
    width = occ.shape[1]
    if occ[start] or occ[goal]:
        return None, 0, []
    g, parent = {start: 0}, {start: None}
    heap = [(int(h_keys[start]), 0, start[0] * width + start[1])]
    closures = 0
    while heap:
        _, neg_g, index = heapq.heappop(heap)
        cell = divmod(index, width)
        if -neg_g != g[cell]:
            continue  # a stale entry: the cell was re-pushed with a lower g
        closures += 1
        if cell == goal:
            path = [cell]
            while parent[path[-1]] is not None:
                path.append(parent[path[-1]])
            return g[cell], closures, path[::-1]
        for nxt, cost in neighbors(occ, cell, connectivity, corner_cutting):
            cand = g[cell] + (19601 if cost > 1 else 13860)
            if cand < g.get(nxt, math.inf):
                g[nxt], parent[nxt] = cand, cell
                heapq.heappush(heap, (cand + int(h_keys[nxt]), -cand, nxt[0] * width + nxt[1]))
    return None, closures, []


def layered_astar(occ, start, goal, h, band=0.0, tol=1e-9, connectivity=8):
    """Set-based A* closing every open cell with f <= min f + band per round (the
    wavefront's rule, written with Python sets): (length, expanded, rounds)."""
    g = {start: 0.0}
    open_, expanded, rounds = {start}, 0, 0
    while open_:
        f_min = min(g[c] + h[c] for c in open_)
        if goal in g and g[goal] <= f_min + tol:
            return g[goal], expanded + (goal in open_), rounds
        batch = [c for c in open_ if g[c] + h[c] <= f_min + band + tol]
        best = {}
        for c in batch:
            for nxt, cost in neighbors(occ, c, connectivity):
                best[nxt] = min(best.get(nxt, np.inf), g[c] + cost)
        open_.difference_update(batch)
        expanded += len(batch)
        rounds += 1
        for nxt, cand in best.items():
            if cand < g.get(nxt, np.inf) - tol:
                g[nxt] = cand
                open_.add(nxt)
    return np.inf, expanded, rounds


def octile_plane(shape, goal, connectivity=8) -> np.ndarray:
    """(H, W) octile (or Manhattan) distance of every cell to ``goal``."""
    rows, cols = np.indices(shape)
    return grid_metric(rows - goal[0], cols - goal[1], connectivity)


def grid_graph(occ) -> scipy.sparse.csr_matrix:
    """8-connected, no-corner-cutting grid graph as a CSR matrix (vectorized numpy)."""
    height, width = occ.shape
    free = ~occ
    index = np.arange(height * width).reshape(height, width)
    rows, cols, vals = [], [], []

    def part(a, di, dj):  # the cells of ``a`` whose neighbour (di, dj) is inside the grid
        return a[max(0, -di) : height - max(0, di), max(0, -dj) : width - max(0, dj)]

    def moved(a, di, dj):  # those neighbours
        return a[max(0, di) : height - max(0, -di), max(0, dj) : width - max(0, -dj)]

    for di, dj in DIRECTIONS:
        ok = part(free, di, dj) & moved(free, di, dj)
        if di and dj:
            ok &= _side_cells(free, di, dj, height, width)
        rows.append(part(index, di, dj)[ok])
        cols.append(moved(index, di, dj)[ok])
        vals.append(np.full(int(ok.sum()), SQRT2 if di and dj else 1.0))
    rows, cols, vals = (np.concatenate(x) for x in (rows, cols, vals))
    return scipy.sparse.csr_matrix((vals, (rows, cols)), shape=(height * width, height * width))


def _side_cells(free, di, dj, height, width) -> np.ndarray:
    """Both side cells of the diagonal move (di, dj) free, for the cells it starts from."""
    side_a = free[max(0, di) : height - max(0, -di), max(0, -dj) : width - max(0, dj)]
    side_b = free[max(0, -di) : height - max(0, di), max(0, dj) : width - max(0, -dj)]
    return side_a & side_b


def scipy_distances(graph, shape, start) -> np.ndarray:
    """(H, W) shortest distances from ``start`` by `scipy.sparse.csgraph.dijkstra`."""
    dist = scipy.sparse.csgraph.dijkstra(graph, indices=start[0] * shape[1] + start[1])
    return dist.reshape(shape)


def astar_f_plane(graph, occ, start, goal) -> tuple[np.ndarray, float]:
    """(f* = g* + octile plane (H, W), C* = g*(goal)): with scipy's exact distances g* from
    ``start`` over ``graph`` (`grid_graph`). Every best-first A* with the octile heuristic
    closes the cells with f* < C* and none with f* > C*."""
    g_star = scipy_distances(graph, occ.shape, start)
    return g_star + octile_plane(occ.shape, goal), float(g_star[tuple(goal)])


def random_grid(rng, shape, density) -> np.ndarray:
    """(H, W) bool grid with obstacles drawn independently with probability ``density``."""
    return rng.random(shape) < density


def free_cells(occ) -> np.ndarray:
    """(n, 2) free cells (row, col)."""
    return np.argwhere(~occ)


def path_error(occ, result, start, goal, connectivity=8, corner_cutting=False) -> str | None:
    """Why a `PlanResult` path is wrong, or None: it must run start -> goal by valid moves,
    be padded with the goal, and its move costs must sum to ``result.length``."""
    n = int(result.path_len)
    path = np.asarray(result.path_ij)
    if tuple(path[0]) != tuple(start) or tuple(path[n - 1]) != tuple(goal):
        return f"path runs {tuple(path[0])} -> {tuple(path[n - 1])}, not {start} -> {goal}"
    if not np.all(path[n:] == np.asarray(goal)):
        return "path buffer is not padded with the goal"
    total = 0.0
    for a, b in zip(path[: n - 1], path[1:n], strict=True):
        moves = dict(neighbors(occ, tuple(a), connectivity, corner_cutting))
        if tuple(b) not in moves:
            return f"invalid move {tuple(a)} -> {tuple(b)}"
        total += moves[tuple(b)]
    if abs(total - float(result.length)) >= 1e-9:
        return f"moves sum to {total}, length says {float(result.length)}"
    return None
