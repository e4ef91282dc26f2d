"""The heading critic's reach (`dwa_step(..., reach_m)`): which arcs come within the reach
of the sub-goal, against the unicycle integrated in closed form with numpy, and the choice
it changes (an arc through the goal at speed instead of one that ends at it)."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gapjax.gaps import GapConfig, gap_map
from gapjax.local import DWAConfig, DWAWeights, RobotConfig, RobotState, dwa_step, local_world
from gapjax.local.critics import Context
from gapjax.local.critics.heading import reaches
from gapjax.local.predict import predict
from gapjax.local.samples import window_samples
from gapjax.maps import make_grid

ROBOT = RobotConfig()
CONFIG = DWAConfig(num_v=7, num_w=9, horizon_steps=8)


def _open_world(shape=(24, 24), resolution=0.25):
    occupied = np.zeros(shape, bool)
    occupied[[0, -1], :] = occupied[:, [0, -1]] = True
    grid = make_grid(occupied, resolution)
    return local_world(grid, gap_map(grid.occupied, GapConfig.from_robot(shape, 2.0)))


def _unicycle_points(xy, yaw, v, w, times):
    """(T, 2) positions after holding (v, w) from (xy, yaw) for each of ``times`` [s]."""
    if abs(w) < 1e-12:
        return xy + v * times[:, None] * np.array([np.cos(yaw), np.sin(yaw)])
    turned = yaw + w * times
    radius = v / w
    dx = radius * (np.sin(turned) - np.sin(yaw))
    dy = -radius * (np.cos(turned) - np.cos(yaw))
    return xy + np.stack([dx, dy], axis=-1)


_window_samples = jax.jit(window_samples, static_argnames=("robot", "config"))


@functools.partial(jax.jit, static_argnames=("robot",))
def _reaches(state, samples, subgoal_xy, reach_m, world, robot):
    """`reaches` of one state's samples (one program per robot)."""
    prediction = predict(state, samples, world, robot, CONFIG)
    unguided = (jnp.zeros(()), jnp.asarray(False))
    weights = DWAWeights.paper()
    context = Context(state, subgoal_xy, world, samples, prediction, weights, *unguided, reach_m)
    return reaches(context, CONFIG)


@pytest.mark.parametrize(
    "seed, robot", [(0, ROBOT), (1, ROBOT), (2, RobotConfig(v_min=0.5, v_max=0.5))]
)
def test_reaches_equals_the_integrated_unicycle(seed, robot):
    """Against the closed-form unicycle in numpy, for random states, sub-goals and reaches
    (half the arcs within it); the last robot has a window of one speed."""
    rng = np.random.default_rng(seed)
    world = _open_world()
    times = CONFIG.step_s * np.arange(1, CONFIG.horizon_steps + 1)
    for _ in range(6):
        xy = rng.uniform(1.5, 4.5, size=2)
        state = RobotState(
            jnp.asarray(xy),
            jnp.float64(rng.uniform(-np.pi, np.pi)),
            jnp.float64(rng.uniform(0.0, 1.0)),
            jnp.float64(rng.uniform(-1.0, 1.0)),
        )
        subgoal = xy + rng.uniform(-1.5, 1.5, size=2)
        samples = _window_samples(state, robot, CONFIG)
        miss = np.array(
            [
                np.min(
                    np.linalg.norm(
                        _unicycle_points(xy, float(state.yaw), v, w, times) - subgoal, axis=1
                    )
                )
                for v, w in zip(np.asarray(samples.v), np.asarray(samples.w), strict=True)
            ]
        )
        reach = float(np.median(miss)) + 1e-6
        got = np.asarray(
            _reaches(state, samples, jnp.asarray(subgoal), jnp.float64(reach), world, robot)
        )
        np.testing.assert_array_equal(got, miss <= reach)
        assert 0 < got.sum() < got.size


def test_with_a_reach_an_arc_through_the_goal_scores_the_full_heading_term():
    """The goal 0.6 m ahead of a robot at 0.6 m/s: every fast arc overshoots it, so without a
    reach the heading term (at the arc's end) is below 1 for the chosen one; with it, the
    chosen arc passes within the reach, scores 1, and goes at the window's top speed."""
    world = _open_world()
    xy = np.array([2.0, 3.0])
    state = RobotState(jnp.asarray(xy), jnp.float64(0.0), jnp.float64(0.6), jnp.float64(0.0))
    goal = xy + [0.6, 0.0]
    weights = DWAWeights.paper()
    config = DWAConfig(num_v=9, num_w=15, horizon_s=2.0, horizon_steps=10)
    heading = config.critics.index("heading")
    plain = dwa_step(state, jnp.asarray(goal), world, weights, ROBOT, config)
    reached = dwa_step(state, jnp.asarray(goal), world, weights, ROBOT, config, jnp.float64(0.2))
    times = config.step_s * np.arange(1, config.horizon_steps + 1)
    points = _unicycle_points(xy, 0.0, float(reached.v), float(reached.w), times)
    assert np.min(np.linalg.norm(points - goal, axis=1)) <= 0.2
    assert float(reached.terms[heading]) == 1.0 > float(plain.terms[heading])
    assert float(reached.v) == pytest.approx(0.6 + ROBOT.a_max * ROBOT.dt)
    assert float(reached.score) > float(plain.score)
