"""One DWA control step (gapjax.local) against the numpy reference of gapjax.testing.local,
plus the model, the window, soft selection, gradients and edge cases."""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import predict_jit, score_samples_jit

from gapjax.core import Status
from gapjax.gaps import GapConfig, gap_map
from gapjax.local import (
    DWAConfig,
    DWAWeights,
    RobotConfig,
    RobotState,
    Temperatures,
    arc_table,
    clearance_at,
    dwa_step,
    dynamic_window,
    local_world,
    predict,
    recovery_command,
    score_samples,
    soft_command,
    window_samples,
)
from gapjax.local.model import advance
from gapjax.local.world import clearance_at_grid
from gapjax.maps import make_grid
from gapjax.testing.local import clearance, loop_scores, reference_scores
from gapjax.testing.traces import count_traces

ROBOT = RobotConfig()
SMALL = DWAConfig(num_v=7, num_w=9, horizon_steps=8)  # 64 samples: a fast reference
SHAPE, RES = (24, 24), 0.25  # 6 m x 6 m maps


def _random_map(rng) -> np.ndarray:
    """Clutter plus a wall with one door: gap regions for the gap term."""
    occ = rng.random(SHAPE) < rng.uniform(0.0, 0.12)
    col, door = rng.integers(6, 18), rng.integers(2, 18)
    occ[:, col] = True
    occ[door : door + rng.integers(3, 6), col] = False
    return occ


@functools.cache
def _worlds(count: int = 8):
    """``count`` random maps as one stacked `LocalWorld` (a leading map axis)."""
    rng = np.random.default_rng(1)
    config = GapConfig.from_robot(SHAPE, 2.0, max_regions=16)
    worlds = []
    for _ in range(count):
        grid = make_grid(_random_map(rng), RES)
        worlds.append(local_world(grid, gap_map(grid.occupied, config)))
    return jax.tree.map(lambda *xs: jnp.stack(xs), *worlds)


def _random_cases(rng, count: int, n_maps: int):
    """States (mostly where the robot fits: 1 in 10 anywhere), sub-goals, map indices and
    weights, drawn at random."""
    maps = rng.integers(0, n_maps, count)
    clearance = np.asarray(_worlds().clearance_m)
    xy = rng.uniform(0.3, 5.7, (count, 2))
    for k in range(count):
        fits = np.argwhere(clearance[maps[k]] > ROBOT.radius_m + 0.05)
        if rng.random() < 0.9 and len(fits):
            row, col = fits[rng.integers(len(fits))]
            xy[k] = ((col + 0.5) * RES, (SHAPE[0] - row - 0.5) * RES)
    states = RobotState(
        jnp.asarray(xy),
        jnp.asarray(rng.uniform(-np.pi, np.pi, count)),
        jnp.asarray(rng.uniform(0.0, 0.6 * ROBOT.v_max, count) * (rng.random(count) < 0.9)),
        jnp.asarray(rng.uniform(-ROBOT.w_max, ROBOT.w_max, count) * (rng.random(count) < 0.9)),
    )
    goals = jnp.asarray(rng.uniform(0.3, 5.7, (count, 2)))
    fields = len(DWAWeights._fields)
    raw = rng.uniform(0.0, 1.5, (count, fields))
    weights = DWAWeights(*(jnp.asarray(raw[:, k]) for k in range(fields)))
    return states, goals, maps, weights


def _case(tree, k):
    return jax.tree.map(lambda x: np.asarray(x)[k], tree)


def _reference(states, goals, worlds, maps, weights, k, config):
    state = _case(states, k)
    world = _case(worlds, maps[k])
    weights_k = DWAWeights(*(float(np.asarray(x)[k]) for x in weights))
    ends = (*state.xy, state.yaw, state.v, state.w)
    return reference_scores(ends, np.asarray(goals[k]), world, weights_k, ROBOT, config)


@functools.partial(jax.jit, static_argnames="config")
def _step_and_scores(states, goals, worlds, weights, config):
    """A batch of `dwa_step` results and their `Scored` samples, in one compiled call."""

    def one(*case):
        return dwa_step(*case, ROBOT, config), score_samples(*case, ROBOT, config)

    return jax.vmap(one)(states, goals, worlds, weights)


@pytest.mark.parametrize("scorer", ["gap", pytest.param("pythonrobotics", marks=pytest.mark.slow)])
def test_hard_choice_equals_numpy_reference_on_1000_cases(scorer):
    """Random states, maps, sub-goals and weights (1,500 cases, at least 1,000 of them with
    an admissible sample): the same sample is chosen (or, on a near tie, one whose reference
    score is within 1e-9 of the best), the same samples are admissible, a chosen arc never
    touches an obstacle when an admissible one exists, and with none the step recovers."""
    config = dataclasses.replace(SMALL, scorer=scorer)
    worlds = _worlds()
    count = 1500
    states, goals, maps, weights = _random_cases(np.random.default_rng(2), count, 8)
    world_of = jax.tree.map(lambda x: x[maps], worlds)
    out, scored = _step_and_scores(states, goals, world_of, weights, config)
    recoveries = 0
    for k in range(count):
        ref = _reference(states, goals, worlds, maps, weights, k, config)
        np.testing.assert_array_equal(np.asarray(scored.admissible[k]), ref.admissible)
        chosen = int(out.index[k])
        if ref.choice < 0:
            recoveries += 1
            assert int(out.status[k]) == Status.NO_ADMISSIBLE and chosen == config.num_samples
            continue
        assert int(out.status[k]) == Status.OK and ref.admissible[chosen]
        assert chosen == ref.choice or abs(ref.score[chosen] - ref.score[ref.choice]) <= 1e-9
        assert float(out.v[k]) == pytest.approx(ref.v[chosen], abs=1e-12)
        assert float(out.w[k]) == pytest.approx(ref.w[chosen], abs=1e-12)
    assert 0 < recoveries <= count - 1000


def test_clearance_scaled_by_its_cap_equals_numpy_reference():
    """``clearance_scale="cap"``: the same choice as the numpy reference on 300 cases."""
    config = dataclasses.replace(SMALL, clearance_scale="cap")
    worlds = _worlds()
    states, goals, maps, weights = _random_cases(np.random.default_rng(5), 300, 8)
    world_of = jax.tree.map(lambda x: x[maps], worlds)
    out, scored = _step_and_scores(states, goals, world_of, weights, config)
    chosen = 0
    for k in range(300):
        ref = _reference(states, goals, worlds, maps, weights, k, config)
        np.testing.assert_allclose(
            np.asarray(scored.score[k])[ref.admissible], ref.score[ref.admissible], atol=1e-9
        )
        if ref.choice >= 0:
            pick = int(out.index[k])
            assert pick == ref.choice or abs(ref.score[pick] - ref.score[ref.choice]) <= 1e-9
            chosen += 1
    assert chosen >= 200


@pytest.mark.parametrize("arc", ["exact", "euler"])
def test_pythonrobotics_loop_and_vectorized_reference_agree(arc):
    """The per-sample Python loop (the benchmark's PythonRobotics-style peer) and the
    vectorized reference score alike, for both arc readings; and gapjax chooses the same."""
    config = DWAConfig(num_v=5, num_w=7, horizon_steps=6, scorer="pythonrobotics", arc=arc)
    worlds = _worlds()
    states, goals, maps, weights = _random_cases(np.random.default_rng(3), 20, 8)
    for k in range(20):
        state, world = _case(states, k), _case(worlds, maps[k])
        weights_k = DWAWeights(*(float(np.asarray(x)[k]) for x in weights))
        ends = (*state.xy, state.yaw, state.v, state.w)
        loop = loop_scores(ends, np.asarray(goals[k]), world, weights_k, ROBOT, config)
        ref = reference_scores(ends, np.asarray(goals[k]), world, weights_k, ROBOT, config)
        np.testing.assert_array_equal(loop.admissible, ref.admissible)
        np.testing.assert_allclose(loop.score[ref.admissible], ref.score[ref.admissible], atol=1e-9)
        case = (_case(states, k), goals[k], _case(worlds, maps[k]), _case(weights, k))
        gj = dwa_step(*case, ROBOT, config)
        if ref.choice >= 0:
            assert abs(ref.score[int(gj.index)] - ref.score[ref.choice]) <= 1e-9


def test_samples_lie_in_the_window_and_the_limits():
    rng = np.random.default_rng(4)
    for _ in range(50):
        yaw, v, w = rng.uniform(-3, 3), rng.uniform(-0.5, 1.5), rng.uniform(-2, 2)
        state = RobotState.make(rng.uniform(0, 5, 2), yaw, v, w)
        window = dynamic_window(state, ROBOT)
        samples = window_samples(state, ROBOT, SMALL)
        v, w = np.asarray(samples.v), np.asarray(samples.w)
        assert v.shape == (SMALL.num_samples,)
        assert np.all(v >= float(window.v_lo) - 1e-12) and np.all(v <= float(window.v_hi) + 1e-12)
        assert np.all(w >= float(window.w_lo) - 1e-12) and np.all(w <= float(window.w_hi) + 1e-12)
        assert np.all((v >= ROBOT.v_min) & (v <= ROBOT.v_max) & (np.abs(w) <= ROBOT.w_max))
        v_now = np.clip(float(state.v), ROBOT.v_min, ROBOT.v_max)
        w_now = np.clip(float(state.w), -ROBOT.w_max, ROBOT.w_max)
        assert (v[-1], w[-1]) == pytest.approx((v_now, w_now))  # the current command
        assert float(window.v_hi) - float(window.v_lo) <= 2 * ROBOT.a_max * ROBOT.dt + 1e-12
        if float(window.v_lo) == 0.0:  # pure rotation is a row of the grid
            assert np.any((v == 0.0) & (w != 0.0))


def test_exact_arcs_match_fine_integration():
    """The closed form against 20,000 Euler steps (also at w = 0 and at tiny w)."""
    w = jnp.asarray([0.0, 1e-9, 0.7, -1.4])
    table = arc_table(jnp.asarray(0.3), w, 0.5, 4, "exact")
    fine = 20_000
    dt = 2.0 / fine
    yaw = 0.3 + np.outer(np.asarray(w), np.arange(fine) * dt)
    pos = np.stack([np.cos(yaw).cumsum(1), np.sin(yaw).cumsum(1)], -1) * dt
    np.testing.assert_allclose(np.asarray(table.unit[:, -1]), pos[:, -1], atol=2e-4)
    np.testing.assert_allclose(np.asarray(table.yaw[:, -1]), 0.3 + 2.0 * np.asarray(w))


def test_soft_choice_tends_to_the_hard_choice():
    worlds = _worlds()
    states, goals, maps, weights = _random_cases(np.random.default_rng(5), 40, 8)
    checked = 0
    for k in range(40):
        state, world, goal = _case(states, k), _case(worlds, maps[k]), goals[k]
        w_k = _case(weights, k)
        hard = dwa_step(state, goal, world, w_k, ROBOT, SMALL)
        scored = score_samples(state, goal, world, w_k, ROBOT, SMALL)
        top = np.sort(np.asarray(scored.score)[np.asarray(scored.admissible)])[::-1]
        if len(top) < 2 or top[0] - top[1] < 1e-3:  # skip near ties: the limit is a mean there
            continue
        cold = Temperatures(jnp.asarray(1e-5), jnp.asarray(1e-5))
        v, w = soft_command(state, goal, world, w_k, ROBOT, SMALL, cold)
        assert float(v) == pytest.approx(float(hard.v), abs=1e-6)
        assert float(w) == pytest.approx(float(hard.w), abs=1e-6)
        checked += 1
    assert checked >= 20


def _doors_world():
    """A 6 m x 6 m room split by a wall with two doors (two gap regions in sensor range)."""
    occ = np.zeros(SHAPE, bool)
    occ[:, 12] = True
    occ[4:8, 12] = False
    occ[15:18, 12] = False
    grid = make_grid(occ, RES)
    return local_world(grid, gap_map(grid.occupied, GapConfig.from_robot(SHAPE, 2.0)))


@pytest.mark.parametrize("scorer", ["gap", pytest.param("pythonrobotics", marks=pytest.mark.slow)])
def test_soft_command_gradients_match_finite_differences(scorer):
    """Every weight, central differences along its axis, float64."""
    config = dataclasses.replace(SMALL, scorer=scorer)
    world = _doors_world()
    state = RobotState.make((1.5, 2.5), 0.4, 0.4, 0.2)
    goal = jnp.asarray([5.0, 4.5])
    weights = DWAWeights(*(jnp.asarray(x) for x in (1.0, 0.6, 0.4, 0.8, 0.5, 0.7, 0.9)))

    def output(w):
        warm = Temperatures(jnp.asarray(0.3), jnp.asarray(0.3))
        v, yaw_rate = soft_command(state, goal, world, w, ROBOT, config, warm)
        return v + 0.7 * yaw_rate

    grad = jax.grad(output)(weights)
    eps = 1e-6
    for field in DWAWeights._fields:
        up = weights._replace(**{field: getattr(weights, field) + eps})
        down = weights._replace(**{field: getattr(weights, field) - eps})
        fd = (float(output(up)) - float(output(down))) / (2 * eps)
        assert np.isfinite(float(getattr(grad, field)))
        assert float(getattr(grad, field)) == pytest.approx(fd, rel=1e-5, abs=1e-8), field
    if scorer == "gap":  # the gap term is live: its weights move the command
        assert abs(float(grad.gap)) > 1e-6 and abs(float(grad.gap_angle)) > 1e-9


@pytest.mark.parametrize(
    "xy, v, w, goal",
    [
        ((1.5, 2.5), 0.0, 0.0, (5.0, 4.5)),  # at rest
        ((1.5, 2.5), 0.5, 0.0, (1.5, 2.5)),  # at the goal
        ((1.5, 5.0), 0.3, 0.1, (1.0, 5.5)),  # no gap within the sensor range
        ((3.05, 3.05), 0.3, 0.0, (5.0, 4.5)),  # inside the wall: every sample inadmissible
    ],
)
def test_outputs_and_gradients_are_finite_at_the_edges(xy, v, w, goal):
    world = _doors_world()
    config = dataclasses.replace(SMALL, sensor_range_m=2.0)
    state = RobotState.make(xy, 0.0, v, w)
    weights = DWAWeights.paper(jnp.float64)
    hard = dwa_step(state, jnp.asarray(goal), world, weights, ROBOT, config)
    assert all(np.all(np.isfinite(np.asarray(x))) for x in hard)
    if xy == (3.05, 3.05):
        assert int(hard.status) == Status.NO_ADMISSIBLE and int(hard.admissible) == 0
        assert int(hard.index) == config.num_samples  # never an index into the samples

    def command_sum(ws):
        return sum(soft_command(state, jnp.asarray(goal), world, ws, ROBOT, config))

    grad = jax.grad(command_sum)(weights)
    assert all(np.isfinite(float(x)) for x in grad)


def test_gap_term_steers_toward_the_door_near_the_goal_direction():
    """Two doors; the sub-goal is behind the lower one: with a strong gap term the chosen
    arc turns toward that door, and `Scored.guidance` is its bearing."""
    world = _doors_world()
    state = RobotState.make((1.5, 3.0), 0.0, 0.3, 0.0)
    goal = jnp.asarray([5.5, 1.0])  # the door at rows 15-17 is the lower one (y about 1.5 m)
    weights = DWAWeights.paper(jnp.float64)._replace(gap=jnp.asarray(3.0))
    scored = score_samples(state, goal, world, weights, ROBOT, SMALL)
    centre = np.asarray(world.gap_center_xy)[np.asarray(world.gap_valid)]
    lower = centre[np.argmin(centre[:, 1])]
    expected = np.arctan2(lower[1] - 3.0, lower[0] - 1.5)
    assert float(scored.guidance) == pytest.approx(expected, abs=1e-9)
    hard = dwa_step(state, goal, world, weights, ROBOT, SMALL)
    assert float(hard.w) < 0  # turning clockwise, toward the lower door


def test_vmap_equals_loop_and_weights_do_not_retrace():
    worlds = _worlds()
    states, goals, maps, weights = _random_cases(np.random.default_rng(6), 6, 8)
    world_of = jax.tree.map(lambda x: x[maps], worlds)
    batched = jax.vmap(dwa_step, in_axes=(0, 0, 0, 0, None, None))(
        states, goals, world_of, weights, ROBOT, SMALL
    )
    with count_traces("dwa_step") as traces:
        for k in range(6):
            case = (_case(states, k), goals[k], _case(world_of, k), _case(weights, k))
            single = dwa_step(*case, ROBOT, SMALL)
            for field in single._fields:
                expected = np.asarray(getattr(single, field))
                # the batched and single programs may round differently (1e-15 apart with
                # the suite's fusion emitters, conftest.py)
                actual = np.asarray(getattr(batched, field))[k]
                np.testing.assert_allclose(actual, expected, rtol=1e-12, atol=1e-14)
    assert traces.count <= 1  # the first call may trace; new weights and states do not


def test_with_no_admissible_sample_the_robot_brakes_on_its_arc_then_turns_in_place():
    """The command with no admissible sample: while moving, the slowest speed of the window
    at the current arc's curvature, so that braking from 0.8 m/s at 0.4 rad/s keeps every
    position on the circle that arc was checked on (radius 2 m); once the slowest speed is 0,
    a turn in place toward the sub-goal (at most the heading error per period)."""
    state = RobotState.make((1.0, 1.0), 0.0, 0.8, 0.4)
    subgoal = jnp.asarray([0.0, -3.0])  # behind and to the right: the turn is clockwise
    centre = np.array([1.0, 1.0 + 0.8 / 0.4])
    speeds = []
    for _ in range(12):
        v, w = recovery_command(state, subgoal, ROBOT)
        if float(v) == 0.0:
            break
        assert float(w) == pytest.approx(0.5 * float(v), rel=1e-9, abs=1e-15)
        speeds.append(float(v))
        state = advance(state, v, w, ROBOT.dt)
        radius = np.linalg.norm(np.asarray(state.xy) - centre)
        assert radius == pytest.approx(2.0, abs=1e-12)
    expected = 0.8 - ROBOT.a_max * ROBOT.dt * np.arange(1, 9)  # the last 0 up to rounding
    np.testing.assert_allclose(speeds, expected, atol=1e-12)
    clockwise = float(state.w) - ROBOT.alpha_max * ROBOT.dt  # the window's fastest turn
    assert float(v) == 0.0 and float(w) == pytest.approx(clockwise)
    # a curvature the window cannot keep (yaw rate 1.5 at 0.2 m/s) is clipped into it
    v, w = recovery_command(RobotState.make((1.0, 1.0), 0.0, 0.2, 1.5), subgoal, ROBOT)
    assert float(v) == pytest.approx(0.1) and float(w) == pytest.approx(1.5 - 0.3)


def test_braking_admissibility_is_fox_rule():
    """Straight at a wall about half a metre ahead: every straight arc reaches it within the
    2 s horizon ("horizon": out), but the robot can stop before it ("braking": in, as Fox et
    al.'s v <= sqrt(2 a d) says); the braking choice matches the numpy reference."""
    occ = np.zeros(SHAPE, bool)
    occ[:, 14:] = True  # wall from x = 3.5 m
    world = local_world(make_grid(occ, RES))
    braking = dataclasses.replace(SMALL, admissibility="braking", num_w=3, num_v=5, horizon_s=2.0)
    horizon = dataclasses.replace(braking, admissibility="horizon")
    state = RobotState.make((2.7, 3.0), 0.0, 0.5, 0.0)
    weights = DWAWeights.classical(jnp.float64)
    fox = score_samples_jit(state, (5.0, 3.0), world, weights, ROBOT, braking)
    plain = score_samples_jit(state, (5.0, 3.0), world, weights, ROBOT, horizon)
    straight = np.asarray(fox.samples.w) == 0.0
    hit = np.asarray(predict_jit(state, fox.samples, world, ROBOT, braking).hit_distance_m)
    assert np.all(np.isfinite(hit[straight]))  # the straight arcs reach the wall
    v = np.asarray(fox.samples.v)
    assert np.all(v[straight] ** 2 <= 2 * ROBOT.a_max * hit[straight])
    assert np.all(np.asarray(fox.admissible)[straight])
    assert not np.any(np.asarray(plain.admissible)[straight])
    numpy_world, numpy_weights = jax.tree.map(np.asarray, world), DWAWeights(*map(float, weights))
    ends = (2.7, 3.0, 0.0, 0.5, 0.0)
    ref = reference_scores(ends, np.array([5.0, 3.0]), numpy_world, numpy_weights, ROBOT, braking)
    np.testing.assert_array_equal(np.asarray(fox.admissible), ref.admissible)


def test_clearance_field_at_cell_centres_and_between_them():
    """At every free cell centre, `clearance_m` is the exact distance to the nearest obstacle
    square (brute force; ``field="bound"``: at most that, within sqrt(2) / 2 cells of it); off
    the map it reads -resolution; between centres it is the bilinear interpolation (numpy
    reference)."""
    rng = np.random.default_rng(7)
    occ = rng.random((12, 15)) < 0.15
    occ[0, 0] = True
    world = local_world(make_grid(occ, RES, (1.0, -2.0)))
    field = np.asarray(world.clearance_m)
    bound = np.asarray(local_world(make_grid(occ, RES, (1.0, -2.0)), field="bound").clearance_m)
    squares = np.argwhere(occ)
    for i, j in np.argwhere(~occ):
        gap = np.maximum(np.abs(squares - (i, j)) - 0.5, 0.0)
        exact = np.min(np.hypot(gap[:, 0], gap[:, 1])) * RES
        assert field[i, j] == pytest.approx(exact, abs=1e-12)
        assert exact - np.sqrt(0.5) * RES - 1e-12 <= bound[i, j] <= exact + 1e-12
    assert np.all(field[occ] == -RES) and np.all(bound[occ] == -RES)
    points = rng.uniform((0.5, -2.5), (5.5, 1.5), (200, 2))
    expected = clearance(jax.tree.map(np.asarray, world), points[:, 0], points[:, 1])
    looked_up = np.asarray(clearance_at(world, jnp.asarray(points)))
    np.testing.assert_allclose(looked_up, expected, atol=1e-12)
    far = clearance_at(world, jnp.asarray([[-5.0, 0.0], [1.5, 30.0]]))
    np.testing.assert_allclose(np.asarray(far), -RES)


def test_lookups_index_by_integers_where_the_float_type_cannot_count_the_cells():
    """Grids with more cells than the coordinates' float type counts exactly (float16 here:
    2,048) take the integer index; both ways read the field's bilinear interpolation, and a
    NaN coordinate reads the ring, not NaN."""
    rng = np.random.default_rng(8)
    occ = rng.random((60, 70)) < 0.1
    world = local_world(make_grid(occ, RES))
    row = rng.uniform(-1.0, 62.0, 300)
    col = rng.uniform(-1.0, 72.0, 300)
    half = (jnp.asarray(row, jnp.float16), jnp.asarray(col, jnp.float16))
    looked_up = np.asarray(clearance_at_grid(world, *half), float)
    exact = np.asarray(clearance_at_grid(world, *(h.astype(jnp.float64) for h in half)))
    np.testing.assert_allclose(looked_up, exact, atol=5e-3)  # float16 weights
    ring = clearance_at_grid(world, jnp.asarray([jnp.nan, 5.0]), jnp.asarray([3.0, jnp.nan]))
    np.testing.assert_array_equal(np.asarray(ring), -RES)


def test_first_argmax_is_numpys_argmax_with_ties_and_minus_inf():
    from gapjax.local.dwa import first_argmax

    rng = np.random.default_rng(9)
    values = rng.integers(0, 4, size=(50, 33)).astype(np.float32)  # many ties
    values[rng.random(values.shape) < 0.3] = -np.inf
    values[7] = -np.inf  # nothing admissible: index 0, as argmax
    got = jax.jit(jax.vmap(first_argmax))(jnp.asarray(values))
    np.testing.assert_array_equal(np.asarray(got), np.argmax(values, axis=1))
    assert got.dtype == jnp.int32


@pytest.mark.parametrize("lookup", ["auto", "points"])
def test_the_margin_measures_clearance_from_a_larger_robot(lookup):
    """``margin_m`` is the same as a robot ``margin_m`` larger with no margin: clearances,
    hit distances, and the horizon rule's admissibility (clearance above the margin), through
    both lookups."""
    rng = np.random.default_rng(7)
    states, goals, maps, weights = _random_cases(rng, 12, 8)
    margin = 0.07
    braking = dataclasses.replace(SMALL, lookup=lookup, admissibility="braking", margin_m=margin)
    bare = dataclasses.replace(braking, margin_m=0.0)
    larger = dataclasses.replace(ROBOT, radius_m=ROBOT.radius_m + margin)
    horizon = dataclasses.replace(braking, admissibility="horizon")

    @jax.jit
    @jax.vmap
    def predictions(state, goal, world, weights):
        samples = window_samples(state, ROBOT, braking)
        scored = score_samples(state, goal, world, weights, ROBOT, horizon)
        return (
            predict(state, samples, world, ROBOT, braking),
            predict(state, samples, world, larger, bare),
            predict(state, samples, world, ROBOT, bare),
            scored.admissible,
        )

    worlds = jax.tree.map(lambda x: x[maps], _worlds())
    with_margin, as_larger, plain, admissible = predictions(states, goals, worlds, weights)
    np.testing.assert_allclose(with_margin.clearance_m, as_larger.clearance_m, atol=1e-12)
    np.testing.assert_allclose(with_margin.clearance_m, plain.clearance_m - margin, atol=1e-12)
    np.testing.assert_array_equal(with_margin.hit_distance_m, as_larger.hit_distance_m)
    np.testing.assert_array_equal(admissible, plain.clearance_m > margin)
    assert 0 < np.mean(admissible) < 1


@pytest.mark.parametrize("critics", [("heading", "wall"), ("velocity", "gap", "clearance")])
def test_critic_lists_score_the_named_critics_only_as_the_numpy_reference(critics):
    """Any critic list (the pipelines' lists are data): the scores over the admissible
    samples equal the numpy reference summing the same critics, and the terms' columns are
    the list's, in its order."""
    config = dataclasses.replace(SMALL, critics=critics)
    worlds = _worlds()
    states, goals, maps, weights = _random_cases(np.random.default_rng(7), 200, 8)
    world_of = jax.tree.map(lambda x: x[maps], worlds)
    _, scored = _step_and_scores(states, goals, world_of, weights, config)
    assert scored.terms.shape[-1] == len(critics)
    compared = 0
    for k in range(200):
        ref = _reference(states, goals, worlds, maps, weights, k, config)
        ok = ref.admissible
        np.testing.assert_allclose(np.asarray(scored.score[k])[ok], ref.score[ok], atol=1e-9)
        compared += int(ok.any())
    assert compared >= 100


def test_wall_term_falls_steeply_near_walls_and_is_not_window_normalized():
    """The near-wall term is 1 - exp(-clearance / decay) of each arc's smallest clearance, in
    the same column whatever the window's largest clearance, and an unknown critic name
    fails when the step is traced, naming it."""
    world = _doors_world()
    state = RobotState.make((2.0, 1.0), 0.5, 0.3, 0.0)
    config = dataclasses.replace(SMALL, critics=("wall",), wall_decay_m=0.2)
    goal = jnp.asarray([5.0, 5.0])
    scored = score_samples_jit(state, goal, world, DWAWeights.paper(), ROBOT, config)
    prediction = predict_jit(state, scored.samples, world, ROBOT, config)
    clearance = np.maximum(np.asarray(prediction.clearance_m), 0.0)
    expected = 1.0 - np.exp(-clearance / 0.2)
    np.testing.assert_allclose(np.asarray(scored.terms[:, 0]), expected, rtol=1e-5, atol=1e-6)
    ok = np.asarray(scored.admissible)
    assert ok.any() and np.asarray(scored.terms[:, 0])[ok].max() < 1.0  # not rescaled to 1
    bad = dataclasses.replace(SMALL, critics=("heading", "walls"))
    with pytest.raises(ValueError, match="unknown critic 'walls'"):
        score_samples(state, jnp.asarray([5.0, 5.0]), world, DWAWeights.paper(), ROBOT, bad)
    with pytest.raises(ValueError, match="distinct"):
        dataclasses.replace(SMALL, critics=("heading", "heading"))
