"""Closed-loop episodes: determinism, batching, done-masking, statuses, metrics, gradients."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import run_python

from gapjax.core.status import Status
from gapjax.episode import (
    EpisodeConfig,
    PipelineConfig,
    Trace,
    advance_episodes,
    begin_episode,
    episode_metrics,
    make_reference,
    pad_world,
    pipeline_config,
    pipeline_weights,
    plan_global,
    prepare_episode,
    run_episode,
    run_episodes,
    run_in_batches,
    stack_episodes,
    start_state,
)
from gapjax.episode.reference import NO_BUDGET
from gapjax.local import (
    DWAConfig,
    DWAWeights,
    RobotConfig,
    Temperatures,
    clearance_at,
    disc_centers,
    local_world,
    make_discs,
)
from gapjax.maps.grid import cell_to_world, make_grid
from gapjax.maps.scenarios import paper_scenario

SMALL = EpisodeConfig(
    dwa=DWAConfig(num_v=9, num_w=15, horizon_steps=10), max_steps=200, chunk_steps=25
)


def _corridor(length=30, height=9):
    occupied = np.zeros((height, length), bool)
    occupied[[0, -1], :] = occupied[:, [0, -1]] = True
    return make_grid(occupied, 0.2)


def _prepared(scenario, pipeline="gap", config=SMALL):
    start, goal = np.asarray(scenario.start_ij), np.asarray(scenario.goal_ij)
    return prepare_episode(scenario.grid, start, goal, float(scenario.start_yaw), pipeline, config)


def _run(prepared, weights=None):
    weights = weights or pipeline_weights("gap", jnp.float64)
    return run_episode(prepared.world, prepared.reference, prepared.config, weights)


@pytest.fixture(scope="module")
def corridor_episode():
    grid = _corridor()
    prepared = prepare_episode(grid, (4, 3), (4, 26), 0.0, "gap", SMALL)
    return grid, prepared, _run(prepared)


def test_straight_corridor_arrives_without_collision(corridor_episode):
    grid, prepared, episode = corridor_episode
    m = episode.metrics
    assert int(episode.status) == Status.OK and bool(m.success) and not bool(m.collision)
    assert float(m.min_clearance_m) > 0
    straight = 23 * 0.2  # cell centres (4, 3) -> (4, 26), 0.2 m per cell
    tolerance = SMALL.goal_tolerance_m
    assert straight - tolerance - 1e-9 <= float(m.path_length_m) <= 1.05 * straight
    assert float(m.tracking_error_m) < 0.05 and float(m.max_curvature) < 1.5
    # straight until the last second: the final approach may curve (with `reach_goal` an arc
    # through the goal that turns away from the end wall, 0.6 m behind it, stays admissible
    # at speed where the straight one does not)
    v, w = np.asarray(episode.trace.v), np.asarray(episode.trace.w)
    before = slice(0, int(m.steps) - 10)
    assert np.max(np.abs(w[before]) / np.maximum(v[before], 1e-9)) < 0.5
    assert 0 < int(m.steps) < prepared.config.max_steps
    # the last position is within the tolerance of the goal, the one before it is not
    xy = np.asarray(episode.trace.xy)
    goal = np.asarray(cell_to_world(grid, np.array([4.0, 26.0])))
    steps = int(m.steps)
    assert np.linalg.norm(xy[steps - 1] - goal) <= tolerance
    assert np.linalg.norm(xy[steps - 2] - goal) > tolerance


def test_reaching_the_goal_drives_through_it_instead_of_slowing_to_it(corridor_episode):
    """`EpisodeConfig.reach_goal`: in the straight corridor the robot arrives sooner and
    faster than with the heading at the arcs' ends, which slows it to the goal (the speed
    falls toward distance / horizon), and still ends within the goal tolerance."""
    grid, prepared, reaching = corridor_episode
    config = prepared.config
    assert config.reach_goal  # the default
    plain = dataclasses.replace(config, reach_goal=False)
    episode = run_episode(
        prepared.world, prepared.reference, plain, pipeline_weights("gap", jnp.float64)
    )
    assert int(reaching.status) == Status.OK and not bool(reaching.metrics.collision)
    steps, plain_steps = int(reaching.metrics.steps), int(episode.metrics.steps)
    assert steps < plain_steps
    last_v = float(reaching.trace.v[steps - 1])
    assert last_v > float(episode.trace.v[plain_steps - 1]) + 0.1
    goal = np.asarray(cell_to_world(grid, np.array([4.0, 26.0])))
    assert (
        np.linalg.norm(np.asarray(reaching.trace.xy[steps - 1]) - goal) <= config.goal_tolerance_m
    )


def test_the_lookahead_steers_past_near_subgoals_and_not_the_conventional_waypoints(
    corridor_episode,
):
    """In the straight corridor the robot steers to sub-goals ahead of the switching index
    (every one is in sight) and arrives sooner than steering to the current one; the
    conventional pipeline's waypoint guidance is not looked past."""
    grid, prepared, episode = corridor_episode
    assert SMALL.lookahead_m > 0 and prepared.config.guidance == "clear"
    near = dataclasses.replace(prepared.config, lookahead_m=0.0)
    plain = run_episode(
        prepared.world, prepared.reference, near, pipeline_weights("gap", jnp.float64)
    )
    assert int(plain.status) == Status.OK
    assert int(episode.metrics.steps) < int(plain.metrics.steps)
    steered = np.asarray(episode.trace.subgoal)[: int(episode.metrics.steps)]
    switched = np.asarray(plain.trace.subgoal)[: int(plain.metrics.steps)]
    assert np.all(np.diff(steered) >= 0) and steered[0] > switched[0]
    assert pipeline_config("conventional", SMALL).guidance == "waypoints"
    assert pipeline_config("gap", SMALL).guidance == SMALL.guidance


def test_done_masking_freezes_the_state(corridor_episode):
    _, _, episode = corridor_episode
    trace, steps = episode.trace, int(episode.metrics.steps)
    assert np.all(np.asarray(trace.active)[:steps]) and not np.any(trace.active[steps:])
    after = slice(steps, None)
    xy, yaw = np.asarray(trace.xy), np.asarray(trace.yaw)
    np.testing.assert_array_equal(xy[after], np.broadcast_to(xy[steps - 1], xy[after].shape))
    np.testing.assert_array_equal(yaw[after], np.full(yaw[after].shape, yaw[steps - 1]))
    assert not np.any(trace.v[after]) and not np.any(trace.w[after])
    assert np.all(np.asarray(trace.status)[after] == Status.OK)
    assert np.all(np.asarray(trace.status)[: steps - 1] == Status.RUNNING)


def test_episodes_are_deterministic_and_chunks_equal_one_scan(corridor_episode):
    """Two runs agree bit for bit, and the chunked loop's trace equals a plain `lax.scan`
    over the whole budget (`advance_episodes` steps a batch of one that way): the same
    statuses and steps, the same values up to rounding (two programs, which XLA may fuse
    differently: a multiply-add contracted in one and not the other moves the last bit)."""
    _, prepared, first = corridor_episode
    second = _run(prepared)
    for a, b in zip(jax.tree.leaves(first), jax.tree.leaves(second), strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    config = prepared.config
    carry, _ = begin_episode(prepared.world, prepared.reference, config)
    one = jax.tree.map(lambda x: jnp.asarray(x)[None], (prepared.world, prepared.reference, carry))
    weights = pipeline_weights("gap", jnp.float64)
    _, rows, _ = advance_episodes(*one, config, weights, config.max_steps)
    assert config.chunk_steps < config.max_steps and int(first.metrics.steps) < config.max_steps
    for a, b in zip(jax.tree.leaves(first.trace), jax.tree.leaves(rows), strict=True):
        a, b = np.asarray(a), np.asarray(b)[0]
        if a.dtype.kind in "biu":
            np.testing.assert_array_equal(a, b)
        else:
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


@pytest.mark.slow  # a batch over padded maps (run_in_batches' test covers batches fast)
def test_vmap_over_padded_maps_equals_loop(corridor_episode):
    grid, corridor, _ = corridor_episode
    prepared = [_prepared(paper_scenario(3)), corridor, _prepared(paper_scenario(4))]
    worlds, references = stack_episodes(prepared)
    # one cell floor for the batch, the finest map's (0.2 m against 1/3 m: blocks of side 4
    # in the batch, 3 in the paper scenarios' single runs)
    assert worlds.cell_floor == corridor.world.cell_floor != prepared[0].world.cell_floor
    with pytest.raises(ValueError, match="above the world's resolution"):
        gaps = corridor.world.gap_valid.shape[0]
        pad_world(corridor.world, (9, 30), gaps, cell_floor=prepared[0].world.cell_floor)
    weights = pipeline_weights("gap", jnp.float64)
    batch = run_episodes(worlds, references, SMALL, weights)
    for k, one in enumerate(prepared):
        single = _run(one, weights)
        for a, b in zip(jax.tree.leaves(single), jax.tree.leaves(batch), strict=True):
            np.testing.assert_allclose(np.asarray(a), np.asarray(b)[k], rtol=1e-9, atol=1e-9)
    # weights per episode, distinct ones: each episode of the batch equals its single run
    own = [
        weights._replace(velocity=jnp.float64(v), gap=jnp.float64(g))
        for v, g in ((0.3, 0.0), (0.6, 1.0), (2.0, 1.5))
    ]
    stacked = jax.tree.map(lambda *x: jnp.stack(x), *own)
    per_episode = run_episodes(worlds, references, SMALL, stacked, batched_weights=True)
    for k, one in enumerate(prepared):
        single = _run(one, own[k])
        for a, b in zip(jax.tree.leaves(single), jax.tree.leaves(per_episode), strict=True):
            np.testing.assert_allclose(np.asarray(a), np.asarray(b)[k], rtol=1e-9, atol=1e-9)
        moved = np.abs(np.asarray(per_episode.trace.xy[k]) - np.asarray(batch.trace.xy[k]))
        assert moved.max() > 0.05, k  # each episode drove differently with its own weights


@pytest.mark.slow  # the sweep tests run batches through iter_batches
def test_run_in_batches_refills_slots_keeps_the_order_and_equals_single_runs(corridor_episode):
    """Five episodes of different lengths (one without a path, ending at step 0) through two
    slots, checked every 7 steps (not a divisor of the budget): each slot takes the next
    episode when its own ends, and each result is its own episode's, in the order given."""
    grid, corridor, _ = corridor_episode
    short = prepare_episode(_corridor(), (4, 3), (4, 12), 0.0, "gap", SMALL)
    walled = np.asarray(grid.occupied).copy()
    walled[:, 15] = True  # no door: NO_PATH
    no_path = prepare_episode(make_grid(walled, 0.2), (4, 3), (4, 26), 0.0, "gap", SMALL)
    back = prepare_episode(_corridor(), (4, 20), (4, 5), np.pi, "gap", SMALL)
    prepared = [corridor, _prepared(paper_scenario(3)), short, no_path, back]
    weights = pipeline_weights("gap", jnp.float64)
    results = run_in_batches(prepared, weights, batch_size=2, chunk_steps=7)
    assert len(results) == 5
    for one, result in zip(prepared, results, strict=True):
        single = _run(one, weights)
        for a, b in zip(jax.tree.leaves(single), jax.tree.leaves(result), strict=True):
            np.testing.assert_allclose(np.asarray(a), b, rtol=1e-9, atol=1e-9)
    assert int(results[3].status) == Status.NO_PATH and int(results[3].metrics.steps) == 0
    assert int(results[2].metrics.steps) < int(results[0].metrics.steps)  # not swapped
    # one slot per episode, and a check after every step: the same results
    again = run_in_batches(prepared[:3], weights, batch_size=8, chunk_steps=1)
    for a, b in zip(jax.tree.leaves(results[:3]), jax.tree.leaves(again), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)
    with pytest.raises(ValueError, match="one EpisodeConfig"):
        other = dataclasses.replace(SMALL, max_steps=10)
        run_in_batches([corridor, corridor._replace(config=other)], weights)
    with pytest.raises(ValueError, match="batch_size"):
        run_in_batches(prepared, weights, batch_size=0)
    with pytest.raises(ValueError, match="chunk_steps"):
        run_in_batches(prepared, weights, chunk_steps=0)
    assert run_in_batches([], weights) == []


def test_a_budget_too_small_is_a_timeout(corridor_episode):
    """The episode's own budget (`Reference.max_steps`, traced: the same program) one step
    short of its arrival ends it as a time-out after the same steps; the config's
    ``max_steps`` caps it."""
    _, prepared, episode = corridor_episode
    steps = int(episode.metrics.steps) - 1
    short = prepared.reference._replace(max_steps=np.int32(steps))
    timed_out = _run(prepared._replace(reference=short))
    assert int(timed_out.status) == Status.TIMEOUT and bool(timed_out.metrics.timeout)
    assert int(timed_out.metrics.steps) == steps
    np.testing.assert_array_equal(timed_out.trace.xy[:steps], episode.trace.xy[:steps])
    capped = dataclasses.replace(prepared.config, max_steps=steps)
    timed_out = _run(prepared._replace(config=capped))  # reference.max_steps: NO_BUDGET
    assert int(timed_out.status) == Status.TIMEOUT and int(timed_out.metrics.steps) == steps
    # prepared under the short budget, run under a longer one (as `gapjax run` sets its own)
    grid = _corridor()
    short = prepare_episode(grid, (4, 3), (4, 26), 0.0, "gap", capped)
    arrived = _run(short._replace(config=prepared.config))
    assert int(arrived.status) == Status.OK and int(arrived.metrics.steps) == steps + 1


def test_auto_budget_is_the_step_budget_of_the_reference(corridor_episode):
    grid, prepared, _ = corridor_episode
    assert int(prepared.reference.max_steps) == NO_BUDGET  # without: the config's alone
    length_m = float(np.asarray(prepared.reference.arc_m)[-1])
    robot, chunk = SMALL.robot, SMALL.chunk_steps
    steps = 3 * length_m / (robot.v_max * robot.dt) + 200  # three times over, and a slack
    budget = int(np.ceil(steps / chunk)) * chunk  # whole chunks
    assert SMALL.max_steps < budget < 10_000
    config = dataclasses.replace(SMALL, auto_budget=True)
    auto = prepare_episode(grid, (4, 3), (4, 26), 0.0, "gap", config)
    assert int(auto.reference.max_steps) == budget  # the loop caps it (the test above)
    assert dataclasses.replace(SMALL, auto_budget=True) == SMALL  # one closed-loop program


def test_unreachable_goal_is_a_status_not_nan():
    grid = _corridor()  # the corridor's shape: its programs are compiled already
    occupied = np.asarray(grid.occupied).copy()
    occupied[:, 15] = True  # a wall with no door
    grid = make_grid(occupied, 0.2)
    prepared = prepare_episode(grid, (4, 3), (4, 26), 0.0, "gap", SMALL)
    episode = _run(prepared)
    assert int(prepared.reference.status) == Status.NO_PATH
    assert int(episode.status) == Status.NO_PATH and int(episode.metrics.steps) == 0
    assert not bool(episode.metrics.success)
    for leaf in jax.tree.leaves(episode.metrics):
        assert np.all(np.isfinite(np.asarray(leaf, float)))


def test_start_in_collision_is_a_collision_at_step_zero():
    grid = _corridor()
    world = local_world(grid, None)
    points = cell_to_world(grid, np.array([[0.6, 3.0], [4.0, 20.0]]))  # starts on the wall
    reference = make_reference(points, 2, 0.0, Status.OK, world, SMALL)
    episode = run_episode(world, reference, SMALL, DWAWeights.classical(jnp.float64))
    assert int(episode.status) == Status.COLLISION and int(episode.metrics.steps) == 0
    assert bool(episode.metrics.collision) and float(episode.metrics.min_clearance_m) <= 0
    assert not bool(episode.metrics.disc_collision)  # with the map
    np.testing.assert_array_equal(np.asarray(episode.trace.xy), np.tile(points[0], (200, 1)))


def test_metrics_on_a_scripted_trace():
    config = EpisodeConfig(robot=RobotConfig(dt=0.5), dwa=DWAConfig(horizon_s=2.0), max_steps=4)
    start = start_state(_line_reference())._replace(xy=jnp.array([0.0, 0.0]))
    trace = Trace(
        xy=jnp.array([[1.0, 0.0], [2.0, 0.0], [2.0, 1.0], [2.0, 1.0]]),
        yaw=jnp.array([0.0, 0.0, jnp.pi / 2, jnp.pi / 2]),
        v=jnp.array([2.0, 2.0, 0.04, 0.0]),
        w=jnp.array([0.0, 1.0, 3.0, 0.0]),
        subgoal=jnp.zeros(4, jnp.int32),
        dwa_status=jnp.zeros(4, jnp.int32),
        status=jnp.array([Status.RUNNING, Status.RUNNING, Status.OK, Status.OK]),
        active=jnp.array([True, True, True, False]),
        tracking_error_m=jnp.array([0.0, 0.5, 1.0, 1.0]),
        clearance_m=jnp.array([0.4, 0.3, 0.2, 0.2]),
        wall_clearance_m=jnp.array([0.4, 0.3, 0.2, 0.2]),
        recovery=jnp.array([0, 2, 2, 0], jnp.int32),
    )
    m = episode_metrics(start, 0.5, trace, jnp.int32(Status.OK), _line_reference(), config)
    assert bool(m.success) and int(m.steps) == 3 and float(m.motion_time_s) == 1.5
    assert float(m.path_length_m) == pytest.approx(3.0)
    assert float(m.avg_curvature) == pytest.approx((np.pi / 2) / 3.0)
    assert float(m.max_curvature) == pytest.approx(0.5)  # 1 / 2; the 0.04 m/s arc is too slow
    assert float(m.tracking_error_m) == pytest.approx(0.5)
    assert float(m.max_tracking_error_m) == pytest.approx(1.0)
    dt, t = 0.5, np.array([0.5, 1.0, 1.5])
    e = np.array([0.0, 0.5, 1.0])
    assert float(m.iae) == pytest.approx(np.sum(e) * dt)
    assert float(m.itae) == pytest.approx(np.sum(t * e) * dt)
    assert float(m.ise) == pytest.approx(np.sum(e**2) * dt)
    assert float(m.itse) == pytest.approx(np.sum(t * e**2) * dt)
    assert float(m.min_clearance_m) == pytest.approx(0.2)
    goal = np.array([4.0, 0.0])
    expected_progress = np.linalg.norm(goal) - np.linalg.norm(np.array([2.0, 1.0]) - goal)
    assert float(m.progress_m) == pytest.approx(expected_progress)
    assert int(m.recoveries) == 1  # one backup, two steps long


def _line_reference():
    grid = _corridor()
    world = local_world(grid, None)
    points = jnp.array([[0.0, 0.0], [4.0, 0.0]])
    return make_reference(points, 2, 0.0, Status.OK, world, EpisodeConfig(max_steps=4))


def soft_gradient_check():
    """Gradients of a 20-step soft episode's progress against central finite differences."""
    jax.config.update("jax_enable_x64", True)
    config = dataclasses.replace(SMALL, max_steps=20, soft=True)
    prepared = _prepared(paper_scenario(4), "gap", config)
    weights = DWAWeights.paper(jnp.float64)
    warm = Temperatures(jnp.float64(0.2), jnp.float64(0.2))

    @jax.jit
    def progress(w):
        episode = run_episode(prepared.world, prepared.reference, config, w, warm)
        return episode.metrics.progress_m

    grads = jax.grad(progress)(weights)
    assert float(progress(weights)) > 0
    for name in weights._fields:
        g = float(getattr(grads, name))
        assert np.isfinite(g), name
        # the progress is piecewise smooth (the clearance field is piecewise bilinear, the
        # horizon's minimum switches points): with h = 1e-5 a kink lies inside the gap
        # weight's step (one-sided derivatives differ by 0.2%); 1e-6 matches to 1e-8
        h = 1e-6
        up = progress(weights._replace(**{name: getattr(weights, name) + h}))
        down = progress(weights._replace(**{name: getattr(weights, name) - h}))
        fd = (float(up) - float(down)) / (2 * h)
        assert g == pytest.approx(fd, rel=1e-3, abs=1e-6), name
    assert any(abs(float(g)) > 1e-4 for g in grads)  # the weights move the robot


@pytest.mark.slow  # ~30 s from a cold cache: a child process compiling at -O2 (make test-slow)
def test_soft_episode_gradients_match_finite_differences():
    # In a child process with XLA's default optimisation: the test session compiles at level
    # 0 (conftest.py), where this program's gradient comes out NaN although it is finite
    # op by op and at the default level (docs/decisions.md, "NaN at -O0").
    run_python("import test_episode; test_episode.soft_gradient_check()", xla_flags="")


def test_gap_pipeline_arrives_on_paper_scenario_4():
    config = EpisodeConfig(dwa=DWAConfig(num_v=21, num_w=31, horizon_steps=20))
    prepared = _prepared(paper_scenario(4), "gap", config)
    episode = _run(prepared)
    assert int(episode.status) == Status.OK, int(episode.status)
    assert float(episode.metrics.min_clearance_m) > 0


def test_a_disc_on_the_start_is_a_collision_at_step_zero():
    grid = _corridor()
    start = cell_to_world(grid, np.array([4.0, 3.0]))
    discs = make_discs([(*start, *start, 0.0, 0.3)])
    prepared = prepare_episode(grid, (4, 3), (4, 26), 0.0, "gap", SMALL, discs=discs)
    episode = _run(prepared)
    assert int(episode.status) == Status.COLLISION and int(episode.metrics.steps) == 0
    assert not np.any(np.asarray(episode.trace.active))
    assert bool(episode.metrics.disc_collision)  # with the disc, not the map


@pytest.mark.slow  # discs: tests/test_episode_traffic.py, tests/test_local_discs.py
def test_a_disc_crossing_the_corridor_is_avoided_and_counted_in_the_clearance():
    """A disc shuttles across the lower half of the corridor, reaching 0.1 m into the robot's
    lane: the robot arrives without touching it, and every trace row's clearance is the
    smaller of the map's and the disc's at that step's time (numpy)."""
    grid = _corridor(length=40, height=13)  # the lane (row 6) at y = 1.3 m
    # arc points 0.04 s apart (20 over the 0.8 s horizon): the disc cannot pass between two
    dwa = dataclasses.replace(SMALL.dwa, horizon_steps=20)
    config = dataclasses.replace(SMALL, max_steps=400, dwa=dwa)
    x = float(cell_to_world(grid, np.array([6.0, 20.0]))[0])
    discs = make_discs([(x, 0.35, x, 1.0, 0.5, 0.2)])  # its rim up to y = 1.2 m
    prepared = prepare_episode(grid, (6, 3), (6, 36), 0.0, "gap", config, discs=discs)
    episode = _run(prepared)
    assert int(episode.status) == Status.OK
    steps = int(episode.metrics.steps)
    xy = np.asarray(episode.trace.xy)[:steps]
    times = np.arange(1, steps + 1) * config.robot.dt
    centres = np.asarray(disc_centers(discs, times))[:, 0]
    to_disc = np.linalg.norm(xy - centres, axis=-1) - 0.2 - config.robot.radius_m
    static = np.asarray(clearance_at(prepared.world, xy)) - config.robot.radius_m
    np.testing.assert_allclose(
        np.asarray(episode.trace.clearance_m)[:steps], np.minimum(static, to_disc), atol=1e-9
    )
    nearest = int(np.argmin(to_disc))  # passing the disc, the disc is nearer than the walls
    assert to_disc[nearest] > 0 and to_disc[nearest] < static[nearest]


@pytest.mark.slow  # a compile of its own for the disc slots (make test-slow)
def test_vmap_over_worlds_with_and_without_discs_equals_loop(corridor_episode):
    grid, corridor, _ = corridor_episode
    x = float(cell_to_world(grid, np.array([4.0, 15.0]))[0])
    discs = make_discs([(x, 0.4, x, 1.4, 0.3, 0.2), (1.0, 1.0, 1.0, 1.0, 0.0, 0.1)])
    moving = prepare_episode(grid, (4, 3), (4, 26), 0.0, "gap", SMALL, discs=discs)
    worlds, references = stack_episodes([corridor, moving])
    assert worlds.discs.radius_m.shape == (2, 2)
    weights = pipeline_weights("gap", jnp.float64)
    batch = run_episodes(worlds, references, SMALL, weights)
    for k, prepared in enumerate([corridor, moving]):
        alone = _run(prepared)
        np.testing.assert_array_equal(np.asarray(batch.trace.xy[k]), np.asarray(alone.trace.xy))
        assert int(batch.status[k]) == int(alone.status)


@pytest.mark.slow  # a closed loop per margin; the margin's DWA test stays
def test_the_global_half_keeps_the_dwa_margin_beyond_the_radius():
    """`prepare_episode` plans with the DWA's margin: the plan equals that of a robot larger
    by the margin, and a door the robot fits by less than two margins is closed to it."""
    occupied = np.zeros((15, 21), bool)
    occupied[:, 10] = True
    occupied[6:9, 10] = False  # a 0.6 m door at 0.2 m cells
    grid = make_grid(occupied, 0.2)
    robot = RobotConfig(radius_m=0.29)  # fits by 2 cm: 1 cm a side, not more
    wide = dataclasses.replace(SMALL, robot=robot)
    plain = plan_global(grid, (7, 2), (7, 18), PipelineConfig("conventional", robot=robot))
    assert int(plain.path.search.status) == Status.OK
    margin = plan_global(
        grid, (7, 2), (7, 18), PipelineConfig("conventional", robot=robot, margin_m=0.011)
    )
    assert int(margin.path.search.status) == Status.NO_PATH
    larger = RobotConfig(radius_m=0.29 + 0.011)
    bigger = plan_global(grid, (7, 2), (7, 18), PipelineConfig("conventional", robot=larger))
    assert int(bigger.path.search.status) == Status.NO_PATH
    prepared = prepare_episode(grid, (7, 2), (7, 18), 0.0, "conventional", wide)
    assert wide.dwa.margin_m == 0.01 and int(prepared.reference.status) == Status.OK
    np.testing.assert_array_equal(prepared.plan.waypoints_ij(), plain.waypoints_ij())
