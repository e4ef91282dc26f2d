"""Plain-Python references for `gapjax.path` pruning: exact line of sight, exact segment
clearance, gap-cell and gap-middle candidates and the walks, one loop at a time."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np


def segment_touches_square(a, b, i: int, j: int) -> bool:
    """Exact test: does the segment between the centres of cells a and b meet the closed
    unit square of cell (i, j)? (`_meets` with the centres at the integers.)"""
    return _meets(a, b, (i, j))


def los_reference(occ, a, b) -> bool:
    """Brute force over the bounding box: no occupied cell meets the segment."""
    for i in range(min(a[0], b[0]), max(a[0], b[0]) + 1):
        for j in range(min(a[1], b[1]), max(a[1], b[1]) + 1):
            if occ[i, j] and segment_touches_square(a, b, i, j):
                return False
    return True


def _meets(a, b, centre) -> bool:
    """Exact (Fraction) test: the segment a -> b (cell centres at integers) meets the closed
    unit square around the integer point ``centre``."""
    lo, hi = Fraction(0), Fraction(1)
    for axis in (0, 1):
        d = Fraction(int(b[axis]) - int(a[axis]))
        low, high = Fraction(2 * int(centre[axis]) - 1, 2), Fraction(2 * int(centre[axis]) + 1, 2)
        if d == 0:
            if not low <= a[axis] <= high:
                return False
            continue
        t0, t1 = (low - int(a[axis])) / d, (high - int(a[axis])) / d
        lo, hi = max(lo, min(t0, t1)), min(hi, max(t0, t1))
    return lo <= hi


def _point_square(p, centre) -> float:
    gap = np.maximum(np.abs(np.subtract(p, centre)) - 0.5, 0.0)
    return math.hypot(*gap)


def _point_segment(p, a, b) -> float:
    a, b, p = (np.asarray(v, float) for v in (a, b, p))
    ab = b - a
    t = 0.0 if not ab.any() else float(np.clip(np.dot(p - a, ab) / np.dot(ab, ab), 0, 1))
    return float(np.linalg.norm(p - (a + t * ab)))


def segment_square_distance(a, b, centre) -> float:
    """Distance between the segment a -> b and the unit square at ``centre``: 0 when they
    meet, else the nearest of the ends to the square and of its corners to the segment."""
    if _meets(a, b, centre):
        return 0.0
    ends = min(_point_square(a, centre), _point_square(b, centre))
    corners = [(centre[0] + di, centre[1] + dj) for di in (-0.5, 0.5) for dj in (-0.5, 0.5)]
    return min([ends] + [_point_segment(c, a, b) for c in corners])


def keeps_reference(obstacles, a, b, radius: float) -> bool:
    """Every point of a -> b is at least ``radius`` from every obstacle square and outside
    them all (the
    squares whose centres lie within ``radius`` + 1 of the segment's bounding box, per axis:
    the others are farther)."""
    cells = np.argwhere(np.asarray(obstacles))
    low = np.minimum(a, b) - radius - 1
    high = np.maximum(a, b) + radius + 1
    near = cells[np.all((cells >= low) & (cells <= high), axis=1)]
    distances = [segment_square_distance(a, b, o) for o in near]
    return all(d >= radius and d > 0 for d in distances)


def _sight(inflated, obstacles, radius, slack=0.0):
    def sees(a, b):
        if not los_reference(inflated, tuple(a), tuple(b)):
            return False
        if radius is None:
            return True
        d_row, d_col = abs(a[0] - b[0]), abs(a[1] - b[1])
        exempt = max(d_row, d_col) <= 1 or min(d_row, d_col) == 0  # one step, or an axis
        return keeps_reference(obstacles, a, b, radius if exempt else radius + slack)

    return sees


def crossing_reference(path, region_label, gap_width, middle_offset, inflated, sees):
    """(path with moved nodes, candidate flags) of gap-middle pruning, by loops."""
    path = [tuple(int(v) for v in p) for p in path]
    n = len(path)
    labels = [int(region_label[p]) for p in path]
    crossings, k = [], 0
    while k < n:
        if labels[k] < 0:
            k += 1
            continue
        end = k
        while end + 1 < n and labels[end + 1] == labels[k]:
            end += 1
        crossings.append((k, end))
        k = end + 1
    candidate = [i in (0, n - 1) for i in range(n)]
    moved = list(path)
    height, width = inflated.shape
    for first, last in crossings:
        nodes = range(first, last + 1)
        narrowest = min(gap_width[path[i]] for i in nodes)
        at = [i for i in nodes if gap_width[path[i]] == narrowest]
        pick = min(at, key=lambda i: (abs(2 * i - first - last), i))
        candidate[pick] = True
        if not 0 < pick < n - 1:
            continue
        offset = middle_offset[path[pick]]
        cell = tuple(int(path[pick][c] + math.floor(offset[c] + 0.5)) for c in (0, 1))
        if not (0 <= cell[0] < height and 0 <= cell[1] < width) or inflated[cell]:
            continue
        if sees(path[pick - 1], cell) and sees(cell, path[pick + 1]):
            moved[pick] = cell
    return moved, candidate


def walk_reference(path, candidate, sees, walk: str):
    """The greedy walk of `gapjax.path.prune` over a path and candidate flags (waypoints)."""
    n = len(path)
    anchor, out = 0, [path[0]]
    while anchor < n - 1:
        seen = [j > anchor and sees(path[anchor], path[j]) for j in range(n)]
        later = [j for j in range(anchor + 1, n) if candidate[j]]
        next_candidate = later[0] if later else n - 1
        visible = [j for j in range(anchor + 1, n) if seen[j] and candidate[j]]
        if walk == "farthest":
            jump = visible[-1] if visible else -1
        else:
            jump = next_candidate if seen[next_candidate] else -1
        if jump < 0:
            fills = [j for j in range(anchor + 1, next_candidate + 1) if seen[j]]
            jump = fills[-1] if fills else anchor + 1
        out.append(path[jump])
        anchor = jump
    return out


def prune_reference(inflated, path, gap_mask, config, crossings=None, obstacles=None):
    """Waypoints of `gapjax.path.prune_path` by plain loops (``path``: the valid cells)."""
    sees = _sight(np.asarray(inflated), obstacles, config.keep_clearance, config.sight_slack)
    path = [tuple(int(v) for v in p) for p in path]
    if config.gap_points == "middle":
        path, candidate = crossing_reference(path, *crossings, np.asarray(inflated), sees)
    else:
        candidate = [bool(gap_mask[p]) or i in (0, len(path) - 1) for i, p in enumerate(path)]
    waypoints = walk_reference(path, candidate, sees, config.walk)
    if config.smooth:
        waypoints = walk_reference(waypoints, [True] * len(waypoints), sees, "farthest")
    return waypoints
