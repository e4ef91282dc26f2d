"""Scripted traffic for report sets: moving discs placed on an episode's reference.

Each function returns one disc row ``(x0, y0, x1, y1, speed, radius)`` [m, m/s] for
`gapjax.local.make_discs`, timed against a robot that drives along the reference at
``pace_m_s`` (an estimate of the pipelines' average speed, so that the disc meets the robot
where the row says; the robot may come earlier or later):

* `crossing_disc`: a disc crossing the reference at right angles at a point of it;
* `head_on_disc`: a disc coming down the reference toward the robot through a gap region's
  middle point (head-on in the gap), then turning back.

Discs move through walls (`gapjax.local.discs`); these are eager numpy helpers for building
scenarios, not kernels.
"""

from __future__ import annotations

import numpy as np

from gapjax.episode.reference import Reference


def _point_and_tangent(reference: Reference, arc_m: float):
    """(point, unit tangent) of the reference at arc length ``arc_m`` [m]."""
    path = np.asarray(reference.path_xy, float)
    arc = np.asarray(reference.arc_m, float)
    k = int(np.clip(np.searchsorted(arc, arc_m), 1, len(arc) - 1))
    tangent = path[k] - path[k - 1]
    norm = np.linalg.norm(tangent)
    tangent = tangent / norm if norm > 0 else np.array([1.0, 0.0])
    return path[k], tangent


def crossing_disc(
    reference: Reference,
    fraction: float = 0.5,
    speed_mps: float = 0.5,
    radius_m: float = 0.2,
    pace_m_s: float = 0.55,
) -> np.ndarray:
    """A disc that crosses the reference at ``fraction`` of its length, from its right to its
    left, at the time a robot at ``pace_m_s`` gets there; its segment runs as far past the
    reference as it starts before it (then it turns back)."""
    length = float(np.asarray(reference.arc_m)[-1])
    point, tangent = _point_and_tangent(reference, fraction * length)
    left = np.array([-tangent[1], tangent[0]])
    reach = max(speed_mps * fraction * length / pace_m_s, 4 * radius_m)
    start, end = point - reach * left, point + reach * left
    return np.array([*start, *end, speed_mps, radius_m])


def head_on_disc(
    reference: Reference,
    gap_center_xy,
    gap_valid,
    speed_mps: float = 0.3,
    radius_m: float = 0.15,
    pace_m_s: float = 0.55,
    past_m: float = 1.5,
) -> np.ndarray | None:
    """A disc that comes toward the robot along the reference through the valid gap middle
    point nearest the reference's midpoint, reaching it when a robot at ``pace_m_s`` does,
    and turns back ``past_m`` after it; None without a gap within 1 m of the reference."""
    centres = np.asarray(gap_center_xy, float)[np.asarray(gap_valid, bool)]
    if not len(centres):
        return None
    path = np.asarray(reference.path_xy, float)
    arc = np.asarray(reference.arc_m, float)
    distance = np.linalg.norm(path[None, :, :] - centres[:, None, :], axis=-1)  # (G, R)
    near = distance.min(axis=1) <= 1.0
    if not near.any():
        return None
    middle = arc[-1] / 2
    on_path = distance.argmin(axis=1)
    gap = int(np.argmin(np.where(near, np.abs(arc[on_path] - middle), np.inf)))
    arc_gap = float(arc[on_path[gap]])
    _, tangent = _point_and_tangent(reference, arc_gap)
    ahead = max(speed_mps * arc_gap / pace_m_s, 4 * radius_m)
    start = centres[gap] + ahead * tangent
    end = centres[gap] - past_m * tangent
    return np.array([*start, *end, speed_mps, radius_m])
