"""Recovery behaviours of the hard closed loop (gapjax.episode.recovery): the round robin's
state machine, each behaviour's command, episodes that a stall no longer ends, and replans
from where the robot stands (gapjax.episode.prepare.replan_reference)."""

import dataclasses

import jax.numpy as jnp
import numpy as np
import pytest

from gapjax.core.status import Status
from gapjax.episode import (
    EpisodeConfig,
    pipeline_weights,
    prepare_episode,
    run_episode,
    run_in_batches,
)
from gapjax.episode.prepare import replan_reference, with_discs
from gapjax.episode.recovery import (
    BACKUP,
    CRUMBS,
    NONE,
    REPLAN,
    ROTATE,
    WAIT,
    after_step,
    recovery_command,
    start_recovery,
)
from gapjax.local import DWAConfig, RobotState, make_discs
from gapjax.maps.grid import cell_to_world, make_grid, world_to_cell_float

CONFIG = EpisodeConfig(  # a 2.5 s stall window: the blocked robot below waits longer
    dwa=DWAConfig(num_v=9, num_w=15, horizon_steps=20),
    max_steps=700,
    chunk_steps=50,
    stuck_steps=25,
)
FALSE, TRUE = jnp.asarray(False), jnp.asarray(True)


def _step(recovery, xy=(0.0, 0.0), blocked=FALSE, done=FALSE, stalled=FALSE, config=CONFIG):
    return after_step(recovery, jnp.asarray(xy), blocked, done, stalled, config)


def test_stalls_start_rotate_backup_wait_in_turn_then_stuck():
    recovery = start_recovery(jnp.zeros(2))
    seen = []
    for _ in range(CONFIG.max_recoveries):
        recovery, stuck, restart = _step(recovery, stalled=TRUE)
        assert not bool(stuck) and bool(restart)
        seen.append(int(recovery.mode))
        steps = int(recovery.left)
        for _ in range(steps - 1):  # a stall while a behaviour runs is not STUCK
            recovery, stuck, restart = _step(recovery, stalled=TRUE)
            assert not bool(stuck) and not bool(restart)
        recovery, stuck, restart = _step(recovery, done=TRUE)
        assert int(recovery.mode) == NONE and bool(restart) and not bool(stuck)
    assert seen == [ROTATE, BACKUP, WAIT] and int(recovery.used) == 3
    recovery, stuck, _ = _step(recovery, stalled=TRUE)
    assert bool(stuck) and int(recovery.mode) == NONE
    off = dataclasses.replace(CONFIG, max_recoveries=0)
    assert bool(_step(start_recovery(jnp.zeros(2)), stalled=TRUE, config=off)[1])


def test_a_long_block_starts_a_behaviour_and_crumbs_follow_the_driven_path():
    recovery = start_recovery(jnp.zeros(2))
    for k in range(CONFIG.blocked_steps - 1):
        recovery, _, _ = _step(recovery, blocked=TRUE)
        assert int(recovery.mode) == NONE and int(recovery.blocked) == k + 1
    recovery, _, restart = _step(recovery, blocked=TRUE)
    assert int(recovery.mode) == ROTATE and bool(restart) and int(recovery.blocked) == 0
    crumbs = start_recovery(jnp.zeros(2))
    for x in np.arange(1, 30) * 0.1:  # 0.1 m steps: a crumb every 0.3 m (spacing 0.25 m)
        crumbs, _, _ = _step(crumbs, xy=(float(x), 0.0))
    count = int(crumbs.crumb_count)
    kept = np.asarray(crumbs.crumbs_xy)[CRUMBS - count :, 0]
    np.testing.assert_allclose(kept, np.arange(count) * 0.3, atol=1e-9)


def _state(yaw, v=0.0, w=0.0):
    return RobotState.make((1.0, 1.0), yaw, v, w)


def _command(mode, state, target=(1.0, 3.0), clear=lambda s: jnp.asarray(1.0)):
    recovery = start_recovery(jnp.zeros(2))._replace(mode=jnp.int32(mode), left=jnp.int32(5))
    recovery = recovery._replace(crumbs_xy=recovery.crumbs_xy.at[-2].set(jnp.array([0.0, 1.0])))
    recovery = recovery._replace(crumb_count=jnp.int32(4))
    return recovery_command(recovery, state, jnp.asarray(target), clear, CONFIG)


def test_each_behaviour_commands_within_the_acceleration_limits():
    robot = CONFIG.robot
    v, w, done = _command(ROTATE, _state(0.0))  # the target is to the left (+90 deg)
    assert float(v) == 0.0 and float(w) == pytest.approx(robot.alpha_max * robot.dt)
    assert not bool(done)
    assert bool(_command(ROTATE, _state(np.pi / 2 - 0.05))[2])  # within 0.1 rad: done
    v, w, done = _command(BACKUP, _state(0.0))  # the crumb lies behind: straight back
    assert float(v) == pytest.approx(-min(CONFIG.backup_speed_m_s, robot.a_max * robot.dt))
    assert float(w) == pytest.approx(0.0, abs=1e-9) and not bool(done)
    v, w, done = _command(BACKUP, _state(0.0), clear=lambda s: jnp.asarray(0.0))
    assert float(v) == 0.0 and float(w) == 0.0 and bool(done)  # it would touch: stop
    v, w, _ = _command(WAIT, _state(0.0, v=0.5, w=0.4))
    assert float(v) == pytest.approx(0.5 - robot.a_max * robot.dt)
    assert float(w) == pytest.approx(max(0.0, 0.4 - robot.alpha_max * robot.dt))


def _blocked_corridor(speed_mps: float):
    """An 8 m corridor whose lane a disc of 1.2 m (it fills the lane) comes down into from
    1.5 m above, at ``speed_mps``, and leaves again; at 0 it stands in the lane."""
    occupied = np.zeros((13, 40), bool)
    occupied[[0, -1], :] = occupied[:, [0, -1]] = True
    grid = make_grid(occupied, 0.2)
    x, y = (float(c) for c in cell_to_world(grid, np.array([6.0, 24.0])))
    above = 1.5 if speed_mps > 0 else 0.0
    return grid, make_discs([(x, y + above, x, y, speed_mps, 1.2)])


def _episode(speed_mps: float, recoveries: int):
    """The blocked corridor's episode; its DWA holds each arc's end against the discs for 2 s
    past the horizon (`DWAConfig.disc_dwell_s`): without that, the 0.8 s horizon lets the
    robot stop in the way of the disc coming down, which runs into it (docs/decisions.md,
    "Moving discs past the horizon")."""
    grid, discs = _blocked_corridor(speed_mps)
    dwa = dataclasses.replace(CONFIG.dwa, disc_dwell_s=2.0)
    config = dataclasses.replace(CONFIG, dwa=dwa, max_recoveries=recoveries)
    prepared = prepare_episode(grid, (6, 3), (6, 36), 0.0, "gap", config, discs=discs)
    weights = pipeline_weights("gap", jnp.float64)
    return run_episode(prepared.world, prepared.reference, prepared.config, weights)


def _starts(episode) -> list[int]:
    """The behaviours started, in order."""
    modes = np.asarray(episode.trace.recovery)
    starts = np.flatnonzero((modes[1:] != 0) & (modes[:-1] == 0)) + 1
    return [int(m) for m in modes[starts]]


@pytest.mark.slow  # two closed loops (the behaviours' own tests above stay in make test)
def test_a_lane_blocked_for_a_while_is_stuck_without_recoveries_and_arrives_with():
    """The disc blocks the lane for several stall windows: without recoveries the stall
    ends the episode; with them a rotation bridges it and the robot arrives."""
    without = _episode(0.15, 0)
    assert int(without.status) == Status.STUCK and _starts(without) == []
    episode = _episode(0.15, 3)
    assert int(episode.status) == Status.OK and not bool(episode.metrics.collision)
    used = int(episode.metrics.recoveries)
    assert 1 <= used <= 3 and _starts(episode) == [ROTATE, BACKUP, WAIT][:used]


@pytest.mark.slow  # the scripted behaviour tests and the replan test stay
def test_a_lane_blocked_for_good_is_stuck_after_every_behaviour_failed():
    episode = _episode(0.0, 3)
    assert int(episode.status) == Status.STUCK and not bool(episode.metrics.collision)
    assert _starts(episode) == [ROTATE, BACKUP, WAIT] and int(episode.metrics.recoveries) == 3
    backing = np.asarray(episode.trace.recovery) == BACKUP
    assert (np.asarray(episode.trace.v)[backing] <= 0).all()
    assert (np.asarray(episode.trace.v)[backing] < 0).any()  # it reversed
    assert (np.asarray(episode.trace.clearance_m) > 0).all()


def test_a_spent_round_robin_asks_for_replans_up_to_the_limit():
    config = dataclasses.replace(CONFIG, max_replans=2)
    spent = start_recovery(jnp.zeros(2))._replace(used=jnp.int32(config.max_recoveries))
    for replans in range(config.max_replans):
        asked, stuck, restart = after_step(
            spent._replace(replans=jnp.int32(replans)),
            jnp.zeros(2),
            FALSE,
            FALSE,
            TRUE,
            config,
            TRUE,
        )
        assert int(asked.mode) == REPLAN and not bool(stuck) and bool(restart)
        assert int(asked.replans) == replans + 1
        waiting, stuck, _ = after_step(asked, jnp.zeros(2), FALSE, FALSE, TRUE, config, TRUE)
        assert int(waiting.mode) == REPLAN and not bool(stuck)  # it waits for the host
        v, w, done = recovery_command(asked, _state(0.0, v=0.3), (1.0, 0.0), lambda s: 1.0, config)
        assert float(v) < 0.3 and not bool(done)  # comes to rest
    last = spent._replace(replans=jnp.int32(config.max_replans))
    _, stuck, _ = after_step(last, jnp.zeros(2), FALSE, FALSE, TRUE, config, TRUE)
    assert bool(stuck)
    _, stuck, _ = after_step(spent, jnp.zeros(2), FALSE, FALSE, TRUE, config, FALSE)
    assert bool(stuck)  # a loop that cannot replan (run_episode)


def _two_lanes():
    """A block between a 1.6 m upper lane (the shorter way) and a 1 m lower lane; a disc of
    0.9 m stands in the upper lane for good."""
    occupied = np.zeros((21, 40), bool)
    occupied[[0, -1], :] = occupied[:, [0, -1]] = True
    occupied[9:15, 8:32] = True
    grid = make_grid(occupied, 0.2)
    x, y = (float(c) for c in cell_to_world(grid, np.array([4.5, 20.0])))
    return grid, make_discs([(x, y, x, y, 0.0, 0.9)])


def test_a_replan_marks_the_disc_and_takes_the_other_lane():
    """The disc blocks the shorter lane for good: the behaviours fail (as on the lane above,
    where `run_episode` ends STUCK), one replan marks the disc and the robot arrives through
    the lower lane."""
    grid, discs = _two_lanes()
    config = dataclasses.replace(CONFIG, max_steps=900, max_replans=2)
    prepared = prepare_episode(grid, (10, 3), (10, 36), 0.0, "gap", config, discs=discs)
    upper = np.asarray(world_to_cell_float(grid, np.asarray(prepared.reference.path_xy)))
    assert upper[:, 0].min() < 9  # the first plan takes the upper lane
    episode = run_in_batches([prepared], pipeline_weights("gap", jnp.float64), 2)[0]
    assert int(episode.status) == Status.OK and not bool(episode.metrics.collision)
    assert int(episode.metrics.replans) == 1 and int(episode.metrics.recoveries) >= 3
    rows = np.asarray(world_to_cell_float(grid, np.asarray(episode.trace.xy)))[:, 0]
    assert rows.max() > 15  # it drove through the lower lane


def test_a_replan_from_a_pose_is_a_fresh_plan_from_there():
    grid, _ = _two_lanes()
    config = dataclasses.replace(CONFIG, max_replans=1)
    prepared = prepare_episode(grid, (10, 3), (10, 36), 0.0, "gap", config)
    cell = (17, 12)
    xy = np.asarray(cell_to_world(grid, np.asarray(cell, float)))
    again = replan_reference(prepared, xy + 0.03, 0.4, 12.0)  # the nearest free cell: (17, 12)
    fresh = prepare_episode(grid, cell, (10, 36), 0.4, "gap", config).reference
    for name, a, b in zip(fresh._fields, again, fresh, strict=True):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), err_msg=name)
    blocked = prepare_episode(grid, (10, 3), (10, 36), 0.0, "gap", config)
    assert (
        replan_reference(blocked, np.asarray(cell_to_world(grid, np.array([11.0, 20.0]))), 0, 0)
        is None
    )


def test_with_discs_marks_the_cells_a_disc_overlaps():
    grid, discs = _two_lanes()
    marked = with_discs(grid, discs, 5.0) & ~np.asarray(grid.occupied)
    centre = np.array([4.5, 20.0])
    cells = np.argwhere(np.ones(marked.shape, bool))
    gap = np.maximum(np.abs(cells - centre) - 0.5, 0.0) * 0.2
    want = (np.hypot(gap[:, 0], gap[:, 1]) < 0.9).reshape(marked.shape) & ~np.asarray(grid.occupied)
    np.testing.assert_array_equal(marked, want)
    assert not with_discs(grid, None, 0.0)[~np.asarray(grid.occupied)].any()
