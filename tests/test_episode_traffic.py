"""Scripted traffic (gapjax.episode.traffic): where and when the report sets' discs meet the
robot, checked on a straight reference."""

import numpy as np
import pytest

from gapjax.core.status import Status
from gapjax.episode import EpisodeConfig, make_reference
from gapjax.episode.traffic import crossing_disc, head_on_disc
from gapjax.local import disc_centers, local_world, make_discs
from gapjax.maps.grid import make_grid


def _straight_reference():
    """A reference from (1, 1) to (9, 1) [m] on an empty 10 m x 2 m map."""
    world = local_world(make_grid(np.zeros((20, 100), bool), 0.1), None)
    points = np.array([[1.0, 1.0], [9.0, 1.0]])
    return make_reference(points, 2, 0.0, Status.OK, world, EpisodeConfig())


def test_a_crossing_disc_crosses_the_middle_at_right_angles_when_the_robot_gets_there():
    reference = _straight_reference()
    row = crossing_disc(reference, fraction=0.5, speed_mps=0.5, radius_m=0.2, pace_m_s=0.5)
    start, end = row[:2], row[2:4]
    assert start[0] == pytest.approx(5.0, abs=0.05) and end[0] == pytest.approx(5.0, abs=0.05)
    assert start[1] < 1.0 < end[1]  # from the path's right to its left, across it
    discs = make_discs([row])
    arrival = 4.0 / 0.5  # the robot at 0.5 m/s reaches x = 5 m at 8 s
    centre = np.asarray(disc_centers(discs, np.array([arrival])))[0, 0]
    np.testing.assert_allclose(centre, [5.0, 1.0], atol=0.06)


def test_a_head_on_disc_meets_the_robot_in_the_gap_coming_toward_it():
    reference = _straight_reference()
    gaps = np.array([[3.0, 1.2], [6.0, 1.1], [5.0, 5.0]])  # the last lies off the path
    row = head_on_disc(reference, gaps, np.array([True, True, True]), 0.3, 0.15, 0.5, 1.5)
    start, end = row[:2], row[2:4]
    assert start[0] > 6.0 > end[0] and end[0] == pytest.approx(4.5)  # toward the robot
    centre = np.asarray(disc_centers(make_discs([row]), np.array([5.0 / 0.5])))[0, 0]
    np.testing.assert_allclose(centre, [6.0, 1.1], atol=0.06)  # at the gap at 10 s
    none = head_on_disc(reference, gaps[2:], np.array([True]))
    assert none is None  # no gap within 1 m of the path
