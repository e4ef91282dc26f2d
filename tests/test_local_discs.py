"""Scripted moving discs: their motion, their clearance, and the DWA's arcs against them."""

import dataclasses

import numpy as np
import pytest
from helpers import predict_jit, window_samples_jit

from gapjax.local import (
    DWAConfig,
    RobotConfig,
    RobotState,
    disc_centers,
    disc_clearance,
    local_world,
    make_discs,
    pad_discs,
)
from gapjax.maps.grid import make_grid
from gapjax.testing.local import clearance as field_clearance

ROWS = [
    (0.0, 0.0, 2.0, 0.0, 1.0, 0.3),
    (1.0, 1.0, 1.0, -2.0, 0.7, 0.2),
    (3.0, 3.0, 3.0, 3.0, 0.5, 0.4),
]


def _simulated_centres(rows, times, dt=1e-4):
    """Each disc stepped forward in small time steps, reversing at the segment's ends."""
    out = []
    for x0, y0, x1, y1, speed, _ in rows:
        start, end = np.array([x0, y0]), np.array([x1, y1])
        length = np.linalg.norm(end - start)
        along, sign, t, here = 0.0, 1.0, 0.0, []
        for target in times:
            while t < target - 1e-12:
                along += sign * speed * dt
                if along > length:
                    along, sign = 2 * length - along, -1.0
                elif along < 0:
                    along, sign = -along, 1.0
                t += dt
            here.append(start + (end - start) * (along / length if length > 0 else 0.0))
        out.append(here)
    return np.transpose(np.array(out), (1, 0, 2))  # (times, D, 2)


def test_discs_shuttle_along_their_segments():
    times = np.array([0.0, 0.5, 1.7, 2.0, 3.3, 4.0, 6.25, 9.9])
    got = np.asarray(disc_centers(make_discs(ROWS), times))
    np.testing.assert_allclose(got, _simulated_centres(ROWS, times), atol=1e-3)


def test_disc_clearance_is_the_nearest_rim_and_padding_is_inf():
    rng = np.random.default_rng(0)
    discs = pad_discs(make_discs(ROWS), 5)
    xy, times = rng.uniform(-1, 4, (50, 2)), rng.uniform(0, 10, 50)
    centres = _simulated_centres(ROWS, np.sort(times))[np.argsort(np.argsort(times))]
    radii = np.array([r[5] for r in ROWS])
    expected = np.min(np.linalg.norm(xy[:, None] - centres, axis=-1) - radii, axis=1)
    np.testing.assert_allclose(np.asarray(disc_clearance(discs, xy, times)), expected, atol=2e-3)
    empty = make_discs([])
    assert np.all(np.isinf(np.asarray(disc_clearance(pad_discs(empty, 2), xy, times))))
    assert np.all(np.isinf(np.asarray(disc_clearance(empty, xy, times))))


@pytest.mark.parametrize(
    "row",
    [
        (0, 0, 1, 1, -1.0, 0.2),
        (0, 0, 1, 1, 1.0, 0.0),
        (0, 0, 1, np.nan, 1.0, 0.2),
        (0, 0, 1),
        (0, 0, 1, 1, 1.0, 0.2, 5, 5, 6, 6, 1.0, 0.2),  # two discs in one row
    ],
)
def test_make_discs_rejects_bad_rows(row):
    with pytest.raises(ValueError):
        make_discs([row])


def test_an_arc_ending_where_a_disc_will_come_is_held_against_it_for_the_dwell():
    """``disc_dwell_s``: each arc's last point also meets the discs at the ``disc_dwell_steps``
    periods after the horizon (numpy, point by point); the other points do not change."""
    grid = make_grid(np.zeros((30, 30), bool), 0.25)
    discs = make_discs([(4.0, 6.0, 4.0, 2.0, 0.8, 0.3)])  # coming down toward the robot's way
    world = local_world(grid, discs=discs)._replace(time_s=np.float64(0.5))
    robot = RobotConfig()
    plain = DWAConfig(num_v=6, num_w=7, horizon_steps=8, horizon_s=0.8)
    held = dataclasses.replace(plain, disc_dwell_s=1.25)
    assert held.disc_dwell_steps == 13  # 1.25 s in 0.1 s periods, rounded up
    state = RobotState.make([2.5, 3.0], 0.0, 0.6, 0.0)
    samples = window_samples_jit(state, robot, held)
    got = np.asarray(predict_jit(state, samples, world, robot, held).clearance_m)
    before = np.asarray(predict_jit(state, samples, world, robot, plain).clearance_m)
    v, w = np.asarray(samples.v), np.asarray(samples.w)
    t_end = plain.horizon_s
    half = w * t_end / 2
    end = np.stack(
        [
            2.5 + v * t_end * np.sinc(half / np.pi) * np.cos(half),
            3.0 + v * t_end * np.sinc(half / np.pi) * np.sin(half),
        ],
        axis=-1,
    )
    later = 0.5 + t_end + 0.1 * np.arange(1, 14)
    centres = np.asarray(disc_centers(discs, later))  # (13, 1, 2)
    rim = np.hypot(
        end[:, None, 0] - centres[None, :, 0, 0], end[:, None, 1] - centres[None, :, 0, 1]
    )
    lowest_later = (rim - 0.3).min(axis=1) - robot.radius_m - held.margin_m
    np.testing.assert_allclose(got, np.minimum(before, lowest_later), atol=1e-9)
    assert (got < before - 1e-6).any()  # the disc comes after the horizon to some arcs' ends
    with pytest.raises(ValueError, match="disc_dwell_s"):
        DWAConfig(disc_dwell_s=-1.0)


def test_predicted_arcs_meet_the_discs_where_they_will_be():
    """Each arc's smallest clearance = min over its points of the map's field and of the discs
    at the point's time (numpy, point by point), robot radius and the DWA's margin
    subtracted."""
    occupied = np.zeros((30, 30), bool)
    occupied[[0, -1], :] = occupied[:, [0, -1]] = True
    occupied[10:14, 18:20] = True
    discs = make_discs([(4.0, 4.5, 4.0, 2.0, 0.8, 0.3), (2.0, 1.0, 5.0, 1.0, 0.5, 0.25)])
    world = local_world(make_grid(occupied, 0.25), discs=discs)._replace(time_s=np.float64(1.3))
    robot, config = RobotConfig(), DWAConfig(num_v=6, num_w=7, horizon_steps=12, horizon_s=3.0)
    state = RobotState.make([2.5, 3.0], 0.3, 0.6, 0.2)
    samples = window_samples_jit(state, robot, config)
    got = np.asarray(predict_jit(state, samples, world, robot, config).clearance_m)
    v, w = np.asarray(samples.v), np.asarray(samples.w)
    numpy_world = world._replace(discs=None)
    lowest = np.full(v.shape, np.inf)
    for k in range(1, config.horizon_steps + 1):
        t = k * config.step_s
        half = w * t / 2
        scale = t * np.sinc(half / np.pi)
        x = 2.5 + v * scale * np.cos(0.3 + half)
        y = 3.0 + v * scale * np.sin(0.3 + half)
        field = field_clearance(numpy_world, x, y)
        centres = np.asarray(disc_centers(discs, 1.3 + t))
        rim = np.min(
            np.hypot(x[:, None] - centres[:, 0], y[:, None] - centres[:, 1]) - [0.3, 0.25], 1
        )
        lowest = np.minimum(lowest, np.minimum(field, rim))
    np.testing.assert_allclose(got, lowest - robot.radius_m - config.margin_m, atol=1e-9)
    assert (got <= 0).any() and (got > 0).any()  # some arcs meet a disc or the block, some not
    static = np.asarray(predict_jit(state, samples, numpy_world, robot, config).clearance_m)
    assert (got < static - 1e-6).sum() >= 5  # the discs come nearer than the map on some arcs
