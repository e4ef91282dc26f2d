"""Tests of gapjax.trajectory (basis, banded solve, corridors, guidance) against independent
references: scipy BPoly (Bernstein piecewise polynomials), numpy polynomial quadrature, a dense
numpy KKT solve, scipy distance transforms, central finite differences."""

import collections
import dataclasses
import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import ndimage

from gapjax import trajectory as tj
from gapjax.core import Status
from gapjax.maps import cell_to_world, make_grid, world_to_cell_float
from gapjax.testing import bpoly, solve_kkt
from gapjax.testing.traces import count_traces
from gapjax.trajectory import assemble, corridor, guidance

CFG = tj.TrajectoryConfig()
MIN_JERK = tj.TrajectoryConfig(tracking_time_s=None)  # Eq 19 alone, as the banded solve


def random_waypoints(seed, n_seg):
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.uniform(0.3, 1.5, size=(n_seg + 1, 2)) * rng.choice([-1, 1], (1, 2)), 0)


def corridor_map():
    """30 x 30 map, 0.1 m cells, two walls making an S-shaped passage."""
    occ = np.zeros((30, 30), bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[10:30, 10] = True
    occ[0:20, 20] = True
    grid = make_grid(occ, 0.1, (1.0, -2.0))
    path_ij = np.array([[25, 5], [5, 5], [5, 15], [25, 15], [25, 25], [5, 25]])
    return grid, np.asarray(cell_to_world(grid, path_ij), dtype=float)


@functools.cache
def corridor_fit():
    """The default corridor fit on `corridor_map` (radius 0.15 m), computed once."""
    grid, wp = corridor_map()
    return tj.fit_trajectory(wp, CFG, grid, 0.15)


# ----------------------------------------------------------------------------- basis


def test_jerk_cost_matrix_matches_quadrature():
    rng = np.random.default_rng(1)
    c = rng.normal(size=6)
    s = np.polynomial.Polynomial([0, 1])
    poly = sum(c[i] * math.comb(5, i) * s**i * (1 - s) ** (5 - i) for i in range(6))
    nodes, weights = np.polynomial.legendre.leggauss(8)
    jerk = poly.deriv(3)((nodes + 1) / 2)
    assert np.isclose(c @ tj.jerk_cost_matrix() @ c, 0.5 * np.sum(weights * jerk**2), rtol=1e-12)


def test_jerk_cost_of_trajectory_matches_quadrature():
    traj = tj.min_jerk_banded(random_waypoints(2, 4), jnp.array([1.0, 0.7, 1.3, 2.0]))
    ref = bpoly(traj).derivative(3)
    nodes, weights = np.polynomial.legendre.leggauss(8)
    breaks = ref.x
    total = 0.0
    for a, b in zip(breaks[:-1], breaks[1:], strict=True):
        t = a + (b - a) * (nodes + 1) / 2
        total += 0.5 * (b - a) * np.sum(weights * np.sum(ref(t) ** 2, axis=-1))
    assert np.isclose(float(tj.jerk_cost(traj)), total, rtol=1e-10)


def test_jerk_cost_in_float32_far_from_the_origin_matches_float64():
    """Waypoints 20 m from the origin, short and long pieces: the float32 cost is >= 0 and
    equals the float64 quadratic form c' Q c / T^5 (that form, evaluated in float32, is
    0.3% off here and negative on the notebooks' corridor fits)."""
    durations = jnp.array([0.1, 0.7, 3.0, 0.2])
    traj = tj.min_jerk_banded(random_waypoints(3, 4) + 20.0, durations)
    c64, t64 = np.asarray(traj.control_points), np.asarray(traj.durations)
    reference = np.einsum("nid,ij,njd->n", c64, tj.jerk_cost_matrix(), c64) / t64**5
    single = tj.Trajectory(jnp.asarray(c64, jnp.float32), jnp.asarray(t64, jnp.float32))
    value = tj.jerk_cost(single)
    assert value.dtype == jnp.float32 and float(value) >= 0
    assert np.isclose(float(value), reference.sum(), rtol=1e-4)


def test_evaluate_matches_bpoly():
    traj = tj.min_jerk_banded(random_waypoints(3, 5), jnp.array([1.0, 0.5, 1.5, 0.8, 1.1]))
    ref = bpoly(traj)
    t = np.linspace(0.0, float(tj.duration(traj)), 97)
    pos, vel, acc = tj.evaluate(traj, jnp.asarray(t))
    np.testing.assert_allclose(pos, ref(t), atol=1e-10)
    np.testing.assert_allclose(vel, ref.derivative(1)(t), atol=1e-9)
    np.testing.assert_allclose(acc, ref.derivative(2)(t), atol=1e-8)
    seg = tj.evaluate_segments(traj, jnp.array([0.0, 0.3, 1.0]))
    np.testing.assert_allclose(seg[1, 1], ref(1.0 + 0.3 * 0.5), atol=1e-12)


# ----------------------------------------------------------------------------- time allocation


def trapezoid_time_numeric(length, v_max, a_max, s):
    """Reference: integrate a rest-to-rest trapezoid by small time steps (numpy)."""
    dt = 1e-5
    v_peak = min(v_max, math.sqrt(a_max * length))
    t_total = 2 * v_peak / a_max + (length - v_peak**2 / a_max) / v_peak
    t = np.arange(0, t_total, dt)
    speed = np.minimum(np.minimum(a_max * t, v_peak), a_max * (t_total - t))
    arc = np.concatenate([[0], np.cumsum(0.5 * (speed[1:] + speed[:-1])) * dt])
    return np.interp(s, arc, t)


@pytest.mark.parametrize("scale", [0.4, 3.0])
def test_allocate_times_path_profile(scale):
    wp = random_waypoints(4, 6) * scale
    config = tj.TrajectoryConfig(v_max=0.8, a_max=0.5, time_scale=1.5)
    durations = np.asarray(tj.allocate_times(jnp.asarray(wp), config))
    arc = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(wp, axis=0), axis=1))])
    ref = np.diff(trapezoid_time_numeric(arc[-1], 0.8, 0.5, arc)) * 1.5
    np.testing.assert_allclose(durations, ref, atol=3e-3)


def test_allocate_times_segment_profile():
    wp = random_waypoints(5, 4)
    config = tj.TrajectoryConfig(v_max=0.8, a_max=0.5, allocation="segment")
    durations = np.asarray(tj.allocate_times(jnp.asarray(wp), config))
    chords = np.linalg.norm(np.diff(wp, axis=0), axis=1)
    ref = [trapezoid_time_numeric(d, 0.8, 0.5, d) for d in chords]
    np.testing.assert_allclose(durations, ref, atol=3e-3)


def test_allocate_times_gradient_finite_at_start():
    grad = jax.grad(lambda w: jnp.sum(tj.allocate_times(w, CFG)))(
        jnp.asarray(random_waypoints(6, 3))
    )
    assert np.all(np.isfinite(grad))


# ----------------------------------------------------------------------------- banded solve


def test_banded_boundary_and_continuity():
    wp = random_waypoints(7, 8)
    traj = tj.min_jerk_banded(jnp.asarray(wp), tj.allocate_times(jnp.asarray(wp), CFG))
    ref = bpoly(traj)
    joints = ref.x
    np.testing.assert_allclose(ref(joints), wp, atol=1e-10)
    for d in (1, 2):
        np.testing.assert_allclose(ref.derivative(d)(joints[[0, -1]]), 0.0, atol=1e-8)
    # derivative continuity at interior joints: C0-C2 imposed, C3-C4 from optimality
    cp, durations = np.asarray(traj.control_points), np.asarray(traj.durations)
    for d in range(5):
        end = _bernstein_derivative_at(cp[:-1], durations[:-1], d, at_end=True)
        start = _bernstein_derivative_at(cp[1:], durations[1:], d, at_end=False)
        scale = max(1.0, np.abs(start).max())
        np.testing.assert_allclose(end, start, atol=1e-8 * scale)


def _bernstein_derivative_at(cp, durations, order, at_end):
    """d-th time derivative at a segment end, from forward differences (numpy reference)."""
    w = np.array([(-1) ** (order - i) * math.comb(order, i) for i in range(order + 1)])
    pts = cp[:, 5 - order :, :] if at_end else cp[:, : order + 1, :]
    factor = math.perm(5, order) / durations[:, None] ** order
    return factor * np.einsum("i,nid->nd", w, pts)


def test_banded_equals_dense_kkt():
    wp = random_waypoints(8, 12)
    durations = tj.allocate_times(jnp.asarray(wp), CFG)
    traj = tj.min_jerk_banded(jnp.asarray(wp), durations)
    problem = assemble.build_qp(wp, np.ones(13, bool), np.asarray(durations), MIN_JERK)
    ref = assemble.control_points_from_qp(solve_kkt(problem), 12)
    np.testing.assert_allclose(traj.control_points, ref, atol=1e-9)


def test_banded_start_velocity():
    wp = random_waypoints(9, 5)
    durations = tj.allocate_times(jnp.asarray(wp), CFG)
    v0 = np.array([0.3, -0.2])
    traj = tj.min_jerk_banded(jnp.asarray(wp), durations, jnp.asarray(v0))
    _, vel, acc = tj.evaluate(traj, jnp.array([0.0, float(tj.duration(traj))]))
    np.testing.assert_allclose(vel, [v0, [0, 0]], atol=1e-10)
    np.testing.assert_allclose(acc, 0.0, atol=1e-10)
    problem = assemble.build_qp(wp, np.ones(6, bool), np.asarray(durations), MIN_JERK, v0)
    np.testing.assert_allclose(
        traj.control_points, assemble.control_points_from_qp(solve_kkt(problem), 5), atol=1e-9
    )


def test_banded_single_segment_is_rest_to_rest_quintic():
    traj = tj.min_jerk_banded(jnp.array([[0.0, 0.0], [2.0, 1.0]]), jnp.array([2.0]))
    s = np.linspace(0, 1, 11)
    pos, _, _ = tj.evaluate(traj, jnp.asarray(2.0 * s))
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    np.testing.assert_allclose(pos, shape[:, None] * np.array([2.0, 1.0]), atol=1e-12)


def test_banded_jit_vmap_and_no_retrace():
    wps = jnp.asarray(np.stack([random_waypoints(s, 5) for s in range(4)]))
    durs = jax.vmap(lambda w: tj.allocate_times(w, CFG))(wps)
    batched = jax.vmap(tj.min_jerk_banded)(wps, durs)
    for i in range(4):
        single = tj.min_jerk_banded(wps[i], durs[i])
        np.testing.assert_allclose(batched.control_points[i], single.control_points, atol=1e-12)
    with count_traces("min_jerk_banded") as traces:
        tj.min_jerk_banded(wps[1] + 0.1, durs[1] * 1.1)  # new traced values, same shapes
    assert traces.count == 0


def test_banded_jit_equals_eager():
    wp = jnp.asarray(random_waypoints(15, 3))
    durations = jnp.array([1.0, 0.6, 1.4])
    jitted = tj.min_jerk_banded(wp, durations)
    with jax.disable_jit():
        eager = tj.min_jerk_banded(wp, durations)
    np.testing.assert_allclose(jitted.control_points, eager.control_points, atol=1e-12)


def test_banded_float32():
    wp = random_waypoints(10, 6)
    durations = tj.allocate_times(jnp.asarray(wp), CFG)
    ref = tj.min_jerk_banded(jnp.asarray(wp), durations).control_points
    traj32 = tj.min_jerk_banded(jnp.asarray(wp, jnp.float32), durations.astype(jnp.float32))
    assert traj32.control_points.dtype == jnp.float32
    np.testing.assert_allclose(traj32.control_points, ref, atol=1e-4 * np.abs(ref).max())


def test_banded_gradients_match_finite_differences():
    """Gradients in waypoints (through the allocation too) and in durations, vs central FD."""
    wp = jnp.asarray(random_waypoints(11, 5))
    durations = tj.allocate_times(wp, CFG)
    t_probe = jnp.linspace(0.1, 4.0, 7)

    @jax.jit
    def loss(w, d):
        traj = tj.min_jerk_banded(w, d * tj.allocate_times(w, CFG) / durations)
        pos, _, _ = tj.evaluate(traj, t_probe)
        return tj.jerk_cost(traj) + jnp.sum(jnp.sin(pos))

    rng = np.random.default_rng(0)
    dir_w = jnp.asarray(rng.normal(size=wp.shape))
    dir_d = jnp.asarray(rng.normal(size=durations.shape))
    grad_w, grad_d = jax.grad(loss, argnums=(0, 1))(wp, durations)
    assert np.all(np.isfinite(grad_w)) and np.all(np.isfinite(grad_d))
    eps = 1e-6
    fd_w = (loss(wp + eps * dir_w, durations) - loss(wp - eps * dir_w, durations)) / (2 * eps)
    fd_d = (loss(wp, durations + eps * dir_d) - loss(wp, durations - eps * dir_d)) / (2 * eps)
    assert np.isclose(jnp.vdot(grad_w, dir_w), fd_w, rtol=1e-6)
    assert np.isclose(jnp.vdot(grad_d, dir_d), fd_d, rtol=1e-6)


# ----------------------------------------------------------------------------- curvature


def test_curvature_line_and_parabola():
    # p(s) = (s, s^2) in Bernstein form (degree-elevated), duration 1: kappa = 2/(1+4s^2)^1.5
    i = np.arange(6)
    cp = np.stack([i / 5, i * (i - 1) / 20], axis=-1)[None]
    traj = tj.Trajectory(jnp.asarray(cp), jnp.array([1.0]))
    s = np.linspace(0, 1, 21)
    np.testing.assert_allclose(tj.curvature(traj, jnp.asarray(s)), 2 / (1 + 4 * s**2) ** 1.5)
    assert np.all(tj.curvature(traj, jnp.asarray(s), signed=True) > 0)
    line = tj.Trajectory(jnp.asarray(np.stack([i / 5, 2 * i / 5], -1)[None]), jnp.array([3.0]))
    np.testing.assert_allclose(tj.curvature(line, jnp.asarray(s)), 0.0, atol=1e-12)
    np.testing.assert_allclose(tj.heading(line, jnp.asarray(s)), math.atan2(2, 1), atol=1e-12)


def test_curvature_of_circle_arc_fit():
    radius = 2.0
    s = np.linspace(0, 1, 200)
    arc = radius * np.stack([np.cos(s * np.pi / 3), np.sin(s * np.pi / 3)], -1)
    basis = np.stack([math.comb(5, i) * s**i * (1 - s) ** (5 - i) for i in range(6)], -1)
    cp = np.linalg.lstsq(basis, arc, rcond=None)[0]
    traj = tj.Trajectory(jnp.asarray(cp[None]), jnp.array([1.0]))
    kappa = tj.curvature(traj, jnp.linspace(0.05, 0.95, 19))
    np.testing.assert_allclose(kappa, 1 / radius, rtol=1e-3)


def test_heading_and_curvature_finite_at_rest():
    traj = tj.min_jerk_banded(jnp.asarray(random_waypoints(13, 3)), jnp.array([1.0, 1.0, 1.0]))
    t = jnp.array([0.0, 3.0])
    assert np.all(np.isfinite(tj.heading(traj, t)))
    assert np.all(np.isfinite(tj.curvature(traj, t)))
    head = tj.heading(traj, jnp.array([0.0, 1e-3]))
    assert abs(float(head[0] - head[1])) < 1e-2


# ----------------------------------------------------------------------------- corridors


def brute_force_free_box(blocked, box):
    r0, r1, c0, c1 = box
    return not blocked[r0 : r1 + 1, c0 : c1 + 1].any()


def test_grow_boxes_free_and_maximal():
    rng = np.random.default_rng(3)
    blocked = rng.random((25, 30)) < 0.12
    free_cells = np.argwhere(~blocked)[:20]
    seeds = np.stack([free_cells[:, 0], free_cells[:, 0], free_cells[:, 1], free_cells[:, 1]], 1)
    grown = np.asarray(corridor.grow_boxes(blocked, seeds, 50))
    for box in grown:
        assert brute_force_free_box(blocked, box)
        for side, step in enumerate([-1, 1, -1, 1]):
            bigger = box.copy()
            bigger[side] += step
            in_map = 0 <= bigger[side] < (blocked.shape[0] if side < 2 else blocked.shape[1])
            assert not (in_map and brute_force_free_box(blocked, bigger))


def region_to_squares(occupied, lo, hi) -> float:
    """Brute force: smallest distance from the region [lo, hi] (uv) to an obstacle square."""
    cells = np.argwhere(occupied).astype(float)
    gaps = np.maximum(0.0, np.maximum((cells - 0.5) - hi, lo - (cells + 0.5)))
    return float(np.sqrt(np.min(np.sum(gaps**2, axis=1))))


@pytest.mark.parametrize("radius", [0.4, 0.75, 1.6])
def test_keep_radius_regions_keep_the_radius_and_hold_their_pieces(radius):
    from gapjax.maps import inflate

    rng = np.random.default_rng(int(10 * radius))
    occupied = rng.random((30, 34)) < 0.08
    blocked = np.asarray(inflate(occupied, radius))
    free = np.argwhere(~blocked)
    starts = free[rng.choice(len(free), 40)].astype(float)
    seeds = np.stack([starts[:, 0], starts[:, 0], starts[:, 1], starts[:, 1]], 1).astype(np.int32)
    boxes = np.asarray(corridor.grow_boxes(blocked, seeds, 4))
    # one piece per box, from its seed cell to a point inside the box
    ends = np.stack(
        [rng.uniform(boxes[:, 0], boxes[:, 1]), rng.uniform(boxes[:, 2], boxes[:, 3])], 1
    )
    lo, hi, kept = [], [], []
    for start, end, box in zip(starts, ends, boxes, strict=True):
        (box_lo,), (box_hi,), (box_kept,) = corridor.keep_radius(
            occupied, box[None], np.stack([start, end]), radius
        )
        lo.append(box_lo)
        hi.append(box_hi)
        kept.append(box_kept)
    full_lo, full_hi = corridor.box_regions_uv(boxes)
    assert sum(kept) >= 20  # most boxes can keep it
    for k in range(len(boxes)):
        assert np.all(lo[k] >= full_lo[k] - 1e-12) and np.all(hi[k] <= full_hi[k] + 1e-12)
        piece_lo, piece_hi = np.minimum(starts[k], ends[k]), np.maximum(starts[k], ends[k])
        assert np.all(lo[k] <= piece_lo + 1e-12) and np.all(hi[k] >= piece_hi - 1e-12)
        if kept[k]:
            assert region_to_squares(occupied, lo[k], hi[k]) >= radius - 1e-9
        else:  # only when the piece's own bounding box comes within the radius
            assert region_to_squares(occupied, piece_lo, piece_hi) < radius + 1e-9
    assert np.all(corridor.keep_radius(occupied, boxes, np.zeros((41, 2)), 0.0)[2])


def test_safe_corridor_halves_a_piece_that_passes_a_corner():
    occupied = np.zeros((12, 12), dtype=bool)
    occupied[5, 5] = True  # the diagonal passes its square 0.71 cells from its corner
    radius = 0.3
    blocked = occupied.copy()
    points = np.array([[9.0, 3.0], [3.0, 9.0]])  # the anti-diagonal row + col = 12
    split = corridor.split_segments(blocked, points)
    assert split.ok
    plain = corridor.keep_radius(occupied, split.boxes, split.points_uv, radius)
    safe = corridor.safe_corridor(blocked, occupied, split, radius, max_growth=2)
    assert not plain[2].all()  # a box holding a long diagonal piece cannot keep the radius
    assert safe.kept.all() and len(safe.points_uv) > len(split.points_uv)
    for lo, hi in zip(safe.lo_uv, safe.hi_uv, strict=True):
        assert region_to_squares(occupied, lo, hi) >= radius - 1e-9
    np.testing.assert_array_equal(safe.points_uv[safe.fixed], points)


@pytest.mark.slow  # the corridor fit tests stay
def test_corridor_trajectories_keep_the_radius_on_narrow_gap_scenarios():
    from gapjax.episode import PipelineConfig, fit_waypoints, plan_global
    from gapjax.local import RobotConfig
    from gapjax.maps.generators import narrow_gap_scenarios

    config = PipelineConfig(robot=RobotConfig(radius_m=0.25))
    for scenario in narrow_gap_scenarios(5, 4):
        plan = plan_global(scenario.grid, scenario.start_ij, scenario.goal_ij, config)
        assert int(plan.path.search.status) == 0
        result = fit_waypoints(scenario.grid, plan.waypoints_ij(), config)
        assert result.status == Status.OK, result.message
        assert result.min_clearance > 0, result.message


def test_clearance_cells_matches_scipy():
    rng = np.random.default_rng(4)
    occ = rng.random((20, 24)) < 0.1
    dist = ndimage.distance_transform_edt(~occ)
    pts = rng.uniform([-0.5, -0.5], [19.5, 23.5], size=(200, 2))
    ref = dist[np.rint(pts[:, 0]).astype(int), np.rint(pts[:, 1]).astype(int)]
    np.testing.assert_allclose(corridor.clearance_cells(jnp.asarray(dist), pts), ref, atol=1e-12)
    # on a shared edge the free side counts; off the map the excursion is subtracted
    edge = corridor.clearance_cells(jnp.asarray(dist), np.array([[2.5, 3.0], [-2.5, 3.0]]))
    assert edge[0] == max(dist[2, 3], dist[3, 3])
    assert np.isclose(edge[1], dist[0, 3] - 2.0)


def test_world_uv_roundtrip():
    grid, wp = corridor_map()
    uv = world_to_cell_float(grid, wp)
    np.testing.assert_allclose(uv, [[25, 5], [5, 5], [5, 15], [25, 15], [25, 25], [5, 25]], 1e-4)
    np.testing.assert_allclose(cell_to_world(grid, uv), wp, atol=1e-5)


def test_corridor_fit_is_collision_free_and_inside_boxes():
    grid, wp = corridor_map()
    radius_m = 0.15
    free_fit = tj.fit_trajectory(wp, dataclasses.replace(CFG, corridor=False), grid, radius_m)
    result = corridor_fit()
    assert result.status == Status.OK, result.message
    assert free_fit.min_clearance < 0 < result.min_clearance  # the corridor matters here
    cp = np.asarray(result.trajectory.control_points)
    lo, hi = result.box_lo_world[:, None, :], result.box_hi_world[:, None, :]
    assert np.all((cp >= lo - 1e-7) & (cp <= hi + 1e-7))
    dense = np.asarray(tj.evaluate_segments(result.trajectory, jnp.linspace(0, 1, 1000)))
    assert np.all((dense >= lo - 1e-7) & (dense <= hi + 1e-7))
    # independent clearance: scipy EDT of the cell holding each of 1000 samples per segment
    dist = ndimage.distance_transform_edt(~np.asarray(grid.occupied))
    uv = np.asarray(world_to_cell_float(grid, dense.reshape(-1, 2)))
    cells = np.rint(uv).astype(int)
    clearance = dist[cells[:, 0], cells[:, 1]] - radius_m / 0.1
    assert clearance.min() > 0 and result.min_clearance > 0
    # waypoints and rest-to-rest boundary still exact
    pos, vel, _ = tj.evaluate(result.trajectory, jnp.array([0.0, result.duration]))
    np.testing.assert_allclose(pos, wp[[0, -1]], atol=1e-7)
    np.testing.assert_allclose(vel, 0.0, atol=1e-7)


def test_corridor_continuity_c3():
    grid, wp = corridor_map()
    result = tj.fit_trajectory(wp, dataclasses.replace(CFG, continuity=3), grid, 0.15)
    assert result.status == Status.OK, result.message
    cp, durations = (
        np.asarray(result.trajectory.control_points),
        np.asarray(result.trajectory.durations),
    )
    for d in range(4):
        end = _bernstein_derivative_at(cp[:-1], durations[:-1], d, at_end=True)
        start = _bernstein_derivative_at(cp[1:], durations[1:], d, at_end=False)
        np.testing.assert_allclose(end, start, atol=1e-7 * max(1.0, np.abs(start).max()))


def test_infeasible_corridor_returns_status():
    grid, wp = corridor_map()
    config = dataclasses.replace(CFG, boundary="start_velocity")
    # the first segment runs up along the left wall; start moving fast into the wall (-x)
    result = tj.fit_trajectory(wp, config, grid, 0.15, start_velocity=np.array([-50.0, 0.0]))
    assert result.status == Status.INFEASIBLE, result.message
    assert np.all(np.isfinite(result.trajectory.control_points))
    assert math.isfinite(result.min_clearance) and math.isfinite(result.max_curvature)


def test_corridor_failed_when_waypoint_blocked():
    grid, wp = corridor_map()
    result = tj.fit_trajectory(wp, CFG, grid, 0.6)  # 6-cell radius closes the passage
    assert result.status == Status.CORRIDOR_FAILED
    assert "segment" in result.message or "waypoint" in result.message
    assert np.all(np.isfinite(result.trajectory.control_points))


def test_split_segments_diagonal():
    blocked = np.zeros((12, 12), bool)
    blocked[0:4, 7:12] = True  # off the diagonal, inside its bounding box
    points = np.array([[11.0, 11.0], [0.0, 0.0]])
    out = corridor.split_segments(blocked, points)
    assert out.ok and out.boxes.shape[0] > 1
    assert out.fixed[0] and out.fixed[-1] and not out.fixed[1:-1].any()
    for box in out.boxes:
        assert brute_force_free_box(blocked, box)


def test_split_segments_corner_passing_line():
    """A line of sight that passes a blocked cell within half a cell is covered by pieces
    cut at grid-line crossings; every piece box is free and holds its piece."""
    blocked = np.zeros((8, 8), bool)
    blocked[2, 1] = True  # inside the bounding box of (0,0)->(3,5), off the line itself
    blocked[3, 3] = True
    points = np.array([[0.0, 0.0], [3.0, 5.0]])
    out = corridor.split_segments(blocked, points)
    assert out.ok and out.boxes.shape[0] > 1
    for box, a, b in zip(out.boxes, out.points_uv[:-1], out.points_uv[1:], strict=True):
        assert brute_force_free_box(blocked, box)
        lo, hi = np.array([box[0], box[2]]) - 0.5, np.array([box[1], box[3]]) + 0.5
        assert np.all(np.minimum(a, b) >= lo - 1e-9) and np.all(np.maximum(a, b) <= hi + 1e-9)
    blocked[1, 2] = True  # the segment crosses this cell's square
    assert not corridor.split_segments(blocked, points).ok


def test_summary_and_validation():
    grid, wp = corridor_map()
    summary = tj.trajectory_summary(corridor_fit())
    assert set(summary) == {
        "traj_status",
        "traj_duration",
        "traj_max_curvature",
        "traj_min_clearance",
        "qp_time_s",
    }
    assert summary["traj_status"] == 0 and summary["traj_min_clearance"] > 0
    assert tj.trajectory_summary(tj.fit_trajectory(wp, CFG))["traj_min_clearance"] is None
    with pytest.raises(ValueError, match="coincide"):
        tj.fit_trajectory(np.array([[0.0, 0.0], [0.0, 0.0]]))
    with pytest.raises(ValueError, match="N >= 1"):
        tj.fit_trajectory(np.zeros((1, 2)))
    with pytest.raises(ValueError, match="NaN"):
        tj.fit_trajectory(np.array([[0.0, np.nan], [1.0, 1.0]]))
    with pytest.raises(ValueError, match="start_velocity"):
        tj.fit_trajectory(wp, dataclasses.replace(CFG, boundary="start_velocity"))
    with pytest.raises(ValueError, match="v_max"):
        tj.TrajectoryConfig(v_max=0.0)


# ----------------------------------------------------------------------------- guidance


def test_guidance_subgoals_equal_arc_length():
    wp = random_waypoints(14, 5)
    traj = tj.min_jerk_banded(jnp.asarray(wp), tj.allocate_times(jnp.asarray(wp), CFG))
    config = guidance.GuidanceConfig(num_subgoals=8, samples_per_segment=400)
    goals = np.asarray(jax.jit(guidance.guidance_subgoals, static_argnums=1)(traj, config))
    np.testing.assert_allclose(goals[-1], wp[-1], atol=1e-9)
    pos, _, _ = tj.evaluate(traj, jnp.linspace(0, float(tj.duration(traj)), 20001))
    pos = np.asarray(pos)
    arc = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(pos, axis=0), axis=1))])
    idx = [np.argmin(np.linalg.norm(pos - g, axis=1)) for g in goals]
    np.testing.assert_allclose(arc[idx], arc[-1] * np.arange(1, 9) / 8, rtol=2e-3)


def test_next_subgoal_index_switching():
    goals = jnp.array([[1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [4.0, 0.0]])
    step = jax.jit(guidance.next_subgoal_index)
    thr = jnp.asarray(0.3)
    assert int(step(goals, 0, jnp.array([0.0, 0.0]), thr)) == 0
    assert int(step(goals, 0, jnp.array([0.8, 0.1]), thr)) == 1
    assert int(step(goals, 1, jnp.array([0.9, 0.0]), thr)) == 1  # never goes back
    assert int(step(goals, 1, jnp.array([3.1, 0.0]), thr)) == 3  # skips reached ones
    assert int(step(goals, 3, jnp.array([4.0, 0.0]), thr)) == 3  # capped at the goal
    assert int(step(goals, 0, jnp.array([2.0, 0.0]), jnp.asarray(1.5))) == 3

    def body(index, robot):
        nxt = guidance.next_subgoal_index(goals, index, robot, thr)
        return nxt, nxt

    robots = jnp.stack([jnp.linspace(0, 4, 41), jnp.zeros(41)], -1)
    _, seq = jax.lax.scan(body, jnp.int32(0), robots)
    seq = np.asarray(seq)
    assert np.all(np.diff(seq) >= 0) and seq[-1] == 3
    np.testing.assert_allclose(guidance.current_subgoal(goals, 7), goals[3])


def test_result_speed_and_plot(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gapjax.plot.trajectory import plot_trajectory

    grid, wp = corridor_map()
    result = corridor_fit()
    _, vel, _ = tj.evaluate(result.trajectory, tj.sample_times(result.trajectory, 64))
    assert np.isclose(result.max_speed, np.linalg.norm(np.asarray(vel), axis=-1).max())
    goals = guidance.guidance_subgoals(result.trajectory)
    fig, ax = plt.subplots()
    plot_trajectory(ax, result, grid, wp, goals, title="corridor")
    assert len(ax.patches) == len(result.box_lo_world) and ax.collections
    fig.savefig(tmp_path / "traj.png")
    plt.close(fig)
    assert (tmp_path / "traj.png").stat().st_size > 0


def test_an_ill_conditioned_corridor_qp_converges_with_the_duration_floor(data_dir):
    """A real 0.05 m map (ROS depot), the gap pipeline's waypoints of one query: the corridor
    splits into pieces of a few centimetres beside pieces of seconds. Without the floor on the
    pieces' durations ProxQP stops NOT_CONVERGED at 1e-9 and only the retry at 1e-7 solves
    it; with the floor (the default) it converges at 1e-9, inside the boxes, the radius kept,
    the waypoints' ends exact."""
    from gapjax.maps import load_map

    grid = load_map(data_dir / "ros" / "depot.yaml")
    cells = [[262, 28], [217, 321], [217, 379], [216, 383], [203, 389], [184, 389]]
    cells += [[178, 392], [153, 440], [122, 491]]
    waypoints = cell_to_world(grid, np.array(cells, float))
    no_floor = dataclasses.replace(CFG, min_piece_s=0.0)
    once = tj.fit_trajectory(
        waypoints, dataclasses.replace(no_floor, retry_eps_abs=None), grid, 0.25
    )
    assert once.status == Status.NOT_CONVERGED
    retried = tj.fit_trajectory(waypoints, no_floor, grid, 0.25)
    assert retried.status == Status.OK and "at eps 1e-07" in retried.message
    result = tj.fit_trajectory(waypoints, CFG, grid, 0.25)
    assert result.status == Status.OK and "at eps" not in result.message, result.message
    assert np.asarray(result.trajectory.durations).min() >= CFG.min_piece_s - 1e-12
    assert np.asarray(retried.trajectory.durations).min() < CFG.min_piece_s  # the floor acts
    lo, hi = result.box_lo_world[:, None, :], result.box_hi_world[:, None, :]
    dense = np.asarray(tj.evaluate_segments(result.trajectory, jnp.linspace(0, 1, 200)))
    assert np.all((dense >= lo - 1e-7) & (dense <= hi + 1e-7))
    dist = ndimage.distance_transform_edt(~np.asarray(grid.occupied))  # [cells]
    cells = np.rint(np.asarray(world_to_cell_float(grid, dense.reshape(-1, 2)))).astype(int)
    assert dist[cells[:, 0], cells[:, 1]].min() * 0.05 > 0.25 and result.min_clearance > 0
    pos, _, _ = tj.evaluate(result.trajectory, jnp.array([0.0, result.duration]))
    np.testing.assert_allclose(pos, np.asarray(waypoints)[[0, -1]], atol=1e-7)


def test_visible_subgoal_against_a_loop_and_its_clearance_claim():
    """The furthest qualifying sub-goal of a run from the current one, against a Python loop
    over the same points; and the docstring's claim: every segment it accepts keeps half of
    the required clearance along its whole length (sampled densely)."""
    centre, radius = np.array([2.0, 0.4]), 0.6  # a disc obstacle: clearance 1-Lipschitz
    lookahead, required, slots = 2.5, 0.1, 4
    points = math.ceil(lookahead / required) + 1

    def clearance_of(p):
        return jnp.linalg.norm(p - centre, axis=-1) - radius

    def loop(subgoals, count, index, robot):
        best = index
        for k in range(1, slots + 1):
            target = subgoals[min(index + k, count - 1)]
            if np.linalg.norm(target - robot) > lookahead:
                break
            segment = [robot + f * (target - robot) for f in np.linspace(0, 1, points)]
            if min(np.linalg.norm(p - centre) - radius for p in segment) < required:
                break
            best = min(index + k, count - 1)
        return best

    pick = jax.jit(guidance.visible_subgoal, static_argnums=(4, 7, 8))
    rng = np.random.default_rng(3)
    outcomes = collections.Counter()
    for _ in range(200):
        robot = rng.uniform(-1.0, 4.0, 2)
        subgoals = robot + np.cumsum(rng.uniform(-0.2, 1.0, (6, 2)), axis=0)
        count = int(rng.integers(2, 7))
        index = int(rng.integers(0, count))
        got = int(
            pick(subgoals, count, index, robot, clearance_of, lookahead, required, slots, points)
        )
        assert got == loop(subgoals, count, index, robot)
        outcomes["advanced" if got > index else "kept"] += 1
        for j in range(index + 1, got + 1):  # the accepted segments, sampled densely
            dense = robot + np.linspace(0, 1, 5001)[:, None] * (subgoals[j] - robot)
            assert np.min(np.linalg.norm(dense - centre, axis=1) - radius) >= required / 2
    assert outcomes["advanced"] > 40 and outcomes["kept"] > 40
