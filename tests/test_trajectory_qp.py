"""Tests of gapjax.trajectory.qp and the corridor QP: KKT residuals, proxsuite called
directly, the banded min-jerk solve, warm-started re-solves and failure statuses."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import qpsolvers
import scipy.sparse as sp
from proxsuite import proxqp

from gapjax import trajectory as tj
from gapjax.core import Status
from gapjax.testing import kkt_residual
from gapjax.trajectory import assemble, qp
from gapjax.trajectory import vjp as tv

CFG = tj.TrajectoryConfig()
MIN_JERK = tj.TrajectoryConfig(tracking_time_s=None)  # Eq 19 alone, as the banded solve


def random_qp(seed, n=30, m=8, box=True):
    rng = np.random.default_rng(seed)
    root = rng.normal(size=(n, n))
    p = root @ root.T / n + 0.1 * np.eye(n)
    a = rng.normal(size=(m, n))
    x_feas = rng.uniform(-0.5, 0.5, n)
    lb, ub = (-np.ones(n), np.ones(n)) if box else (None, None)
    return qp.QPProblem(sp.csc_matrix(p), rng.normal(size=n), sp.csc_matrix(a), a @ x_feas, lb, ub)


def test_solve_qp_kkt_and_direct_proxsuite():
    problem = random_qp(0)
    result = qp.solve_qp(problem)
    assert result.status == Status.OK and result.message == "solved"
    residual, sign_ok = kkt_residual(problem, result.x)
    assert residual < 1e-7 and sign_ok
    n = problem.q.shape[0]
    dense = (problem.P.toarray(), problem.q, problem.A.toarray(), problem.b)
    direct = proxqp.dense.solve(*dense, np.eye(n), problem.lb, problem.ub, eps_abs=1e-10)
    np.testing.assert_allclose(result.x, direct.x, atol=1e-6)
    assert result.iterations > 0 and result.time_s > 0


@pytest.mark.parametrize(
    "form, interface",
    [("control_points", "qpsolvers"), ("hermite", "proxsuite"), ("hermite", "qpsolvers")],
)
def test_equality_only_trajectory_qp_equals_banded(form, interface):
    rng = np.random.default_rng(1)
    wp = np.cumsum(rng.uniform(0.3, 1.2, size=(21, 2)) * np.array([1, -1]), axis=0)
    durations = tj.allocate_times(jnp.asarray(wp), CFG)
    banded = tj.min_jerk_banded(jnp.asarray(wp), durations)
    config = dataclasses.replace(MIN_JERK, qp_form=form, qp_interface=interface)
    control_points, result = tj.solve_corridor_qp(wp, np.ones(21, bool), durations, config)
    assert result.status == Status.OK
    np.testing.assert_allclose(control_points, banded.control_points, atol=1e-8)


def test_corridor_qp_kkt_with_active_boxes():
    wp = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [4.0, 2.0]])
    durations = np.asarray(tj.allocate_times(jnp.asarray(wp), CFG))
    lo = np.minimum(wp[:-1], wp[1:]) - 0.05
    hi = np.maximum(wp[:-1], wp[1:]) + 0.05
    problem = assemble.build_qp(wp, np.ones(4, bool), durations, CFG, None, lo, hi)
    result = qp.solve_qp(problem)
    assert result.status == Status.OK
    residual, sign_ok = kkt_residual(problem, result.x)
    assert residual < 1e-6 and sign_ok
    free = qp.solve_qp(problem._replace(lb=None, ub=None)).x
    assert np.any(free < problem.lb - 1e-3) or np.any(free > problem.ub + 1e-3)  # boxes bind


def test_infeasible_and_not_converged_statuses():
    problem = random_qp(2)
    # |a_i . x| <= 1e-3 sum |a_i| < 0.05 inside the box, but b_i >= 10: infeasible
    inconsistent = problem._replace(
        b=np.abs(problem.b) + 10.0, lb=np.full(30, -1e-3), ub=np.full(30, 1e-3)
    )
    bad = qp.solve_qp(inconsistent)
    assert bad.status == Status.INFEASIBLE, bad.message
    assert np.all(np.isfinite(bad.x)) and "infeasible" in bad.message
    assert qp.equality_gap(inconsistent) > 9.0
    assert qp.equality_gap(problem) < 1e-8
    capped = qp.solve_qp(problem, qp.QPConfig(max_iter=1))
    assert capped.status == Status.NOT_CONVERGED
    assert np.all(np.isfinite(capped.x)) and "not converged" in capped.message
    # the message's violation is the constraints' at the returned x (a loop over the rows)
    x = capped.x
    worst = 0.0
    for row, target in zip(np.asarray(problem.A.todense()), problem.b, strict=True):
        worst = max(worst, abs(float(row @ x) - float(target)))
    if problem.lb is not None:
        worst = max([worst] + [lo - xi for lo, xi in zip(problem.lb, x, strict=True)])
        worst = max([worst] + [xi - hi for hi, xi in zip(problem.ub, x, strict=True)])
    reported = float(capped.message.split("violated by ")[1].split(",")[0])
    assert worst > 0 and reported == pytest.approx(worst, rel=5e-3)


def test_an_infeasibility_claim_on_split_rows_is_checked(data_dir):
    """A feasible corridor QP that ProxQP calls primal infeasible once qpsolvers splits its
    two-sided rows (tests/data/SOURCES.md): through qpsolvers it is solved, to the objective
    of proxsuite's own API and of Clarabel; made infeasible, it stays INFEASIBLE."""
    data = np.load(data_dir / "corridor_qp_split_rows.npz")
    problem = qp.QPProblem(
        sp.csc_matrix(data["P"]),
        data["q"],
        None,
        None,
        None,
        None,
        sp.csc_matrix(data["C"]),
        data["l"],
        data["u"],
    )
    config = qp.QPConfig(interface="qpsolvers")
    split = qpsolvers.solve_problem(qp.to_qpsolvers(problem), solver="proxqp", backend="sparse")
    assert split.extras["info"].status == proxqp.QPSolverOutput.PROXQP_PRIMAL_INFEASIBLE
    through = qp.solve_qp(problem, config)
    own = qp.solve_qp(problem, dataclasses.replace(config, interface="proxsuite"))
    clarabel = qpsolvers.solve_problem(qp.to_qpsolvers(problem), solver="clarabel")
    assert through.status == own.status == Status.OK, through.message

    def objective(x):  # P has eigenvalues of 4e-6: the minimizers agree in value, not in x
        return 0.5 * x @ data["P"] @ x + data["q"] @ x

    assert objective(through.x) == pytest.approx(objective(own.x), rel=1e-9)
    assert objective(through.x) == pytest.approx(objective(clarabel.x), rel=1e-7)
    values = data["C"] @ through.x
    assert np.all(values >= data["l"] - 1e-9) and np.all(values <= data["u"] + 1e-9)
    # rows 0 and 1 pinned to values apart by more than the rest allow: no feasible point
    row = np.asarray(data["C"][0])
    clash = problem._replace(
        C=sp.csc_matrix(np.vstack([data["C"], row])),
        l=np.concatenate([data["l"], [data["u"][0] + 1.0]]),
        u=np.concatenate([data["u"], [data["u"][0] + 2.0]]),
    )
    assert qp.solve_qp(clash, config).status == Status.INFEASIBLE


@pytest.mark.parametrize("form", ["hermite", "control_points"])
def test_waypoint_outside_box_is_infeasible(form):
    wp = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    durations = np.array([1.0, 1.0])
    lo = np.array([[0.0, -0.1], [0.5, 0.2]])  # second box misses waypoint 1 (y = 0)
    hi = np.array([[1.0, 0.1], [1.1, 1.0]])
    config = tj.TrajectoryConfig(qp_form=form, qp_interface="qpsolvers")
    cp, result = tj.solve_corridor_qp(wp, np.ones(3, bool), durations, config, None, lo, hi)
    assert result.status == Status.INFEASIBLE, result.message
    assert np.all(cp == 0.0)


def test_warm_resolve_matches_cold_and_saves_iterations():
    solver = qp.WarmQP()
    problem = random_qp(3)
    first = solver.solve(problem)
    perturbed = problem._replace(q=problem.q + 0.01, b=problem.b * 1.001)
    warm = solver.solve(perturbed)
    cold = qp.solve_qp(perturbed)
    assert first.status == warm.status == cold.status == Status.OK
    np.testing.assert_allclose(warm.x, cold.x, atol=1e-7)
    assert warm.iterations <= cold.iterations
    other = random_qp(4, n=12, m=3)  # new structure: re-initialized, still right
    np.testing.assert_allclose(solver.solve(other).x, qp.solve_qp(other).x, atol=1e-7)


def test_validation_errors():
    problem = random_qp(5)
    with pytest.raises(ValueError, match="P must be"):
        qp.solve_qp(problem._replace(P=sp.identity(3, format="csc")))
    with pytest.raises(ValueError, match="NaN"):
        qp.solve_qp(problem._replace(q=np.full(30, np.nan)))
    with pytest.raises(ValueError, match="lb > ub"):
        qp.solve_qp(problem._replace(lb=np.ones(30), ub=np.zeros(30)))
    with pytest.raises(ValueError, match="together"):
        qp.solve_qp(problem._replace(b=None))


@pytest.mark.parametrize("continuity", [2, 3])
def test_hermite_form_matches_control_point_form_and_clarabel(continuity):
    pytest.importorskip("clarabel")  # a [bench] extra
    rng = np.random.default_rng(6)
    angle = np.cumsum(rng.uniform(-1.2, 1.2, 8))
    steps = rng.uniform(0.5, 1.5, (8, 1)) * np.stack([np.cos(angle), np.sin(angle)], -1)
    wp = np.concatenate([np.zeros((1, 2)), np.cumsum(steps, axis=0)])
    durations = np.asarray(tj.allocate_times(jnp.asarray(wp), CFG))
    lo, hi = np.minimum(wp[:-1], wp[1:]) - 0.02, np.maximum(wp[:-1], wp[1:]) + 0.02
    fixed = np.ones(9, bool)
    config = tj.TrajectoryConfig(continuity=continuity)
    hermite = assemble.build_hermite_qp(wp, fixed, durations, config, None, lo, hi)
    result = qp.solve_qp(hermite.problem, qp.QPConfig(interface="proxsuite"))
    assert result.status == Status.OK
    cp = hermite.control_points(result.x)
    full = assemble.build_qp(wp, fixed, durations, config, None, lo, hi)
    ref_cp = assemble.control_points_from_qp(qp.solve_qp(full).x, 8)
    np.testing.assert_allclose(cp, ref_cp, atol=1e-6)
    clarabel = qpsolvers.solve_problem(
        qp.to_qpsolvers(hermite.problem),
        solver="clarabel",
        tol_gap_abs=1e-12,
        tol_gap_rel=1e-12,
        tol_feas=1e-12,
    )
    np.testing.assert_allclose(cp, hermite.control_points(clarabel.x), atol=1e-7)
    assert np.all(cp >= lo[:, None] - 1e-8) and np.all(cp <= hi[:, None] + 1e-8)
    banded = np.asarray(tj.min_jerk_banded(jnp.asarray(wp), jnp.asarray(durations)).control_points)
    assert np.abs(banded - cp).max() > 1e-3  # the boxes bind


@pytest.mark.parametrize("config", [CFG, MIN_JERK], ids=["tracking", "min_jerk"])
def test_corridor_qp_custom_vjp_matches_finite_differences(config):
    rng = np.random.default_rng(6)
    angle = np.cumsum(rng.uniform(-1.2, 1.2, 6))
    steps = rng.uniform(0.5, 1.5, (6, 1)) * np.stack([np.cos(angle), np.sin(angle)], -1)
    wp = jnp.asarray(np.concatenate([np.zeros((1, 2)), np.cumsum(steps, axis=0)]))
    durations = tj.allocate_times(wp, CFG)
    lo = jnp.minimum(wp[:-1], wp[1:]) - 0.02
    hi = jnp.maximum(wp[:-1], wp[1:]) + 0.02

    def loss(w, low, high):
        cp, _ = tv.corridor_control_points(w, durations, low, high, config)
        return jnp.sum(jnp.sin(3 * cp))

    cp, status = tv.corridor_control_points(wp, durations, lo, hi, config)
    assert int(status) == 0
    banded = tj.min_jerk_banded(wp, durations).control_points
    assert float(jnp.max(jnp.abs(cp - banded))) > 1e-3  # boxes bind: a real QP gradient
    grads = jax.jit(jax.grad(loss, argnums=(0, 1, 2)))(wp, lo, hi)
    args = [wp, lo, hi]
    eps = 1e-4  # the solution is piecewise linear in the data: FD is exact up to O(eps^2)
    for i, grad in enumerate(grads):
        direction = jnp.asarray(rng.normal(size=args[i].shape))
        plus, minus = list(args), list(args)
        plus[i], minus[i] = args[i] + eps * direction, args[i] - eps * direction
        fd = (loss(*plus) - loss(*minus)) / (2 * eps)
        assert np.isclose(jnp.vdot(grad, direction), fd, rtol=1e-5), i
    batched = jax.vmap(lambda w: tv.corridor_control_points(w, durations, lo, hi, config)[0])
    np.testing.assert_allclose(batched(jnp.stack([wp, wp + 0.001]))[0], cp, atol=1e-12)


def test_corridor_qp_custom_vjp_failure_is_finite():
    wp = jnp.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    durations = jnp.array([1.0, 1.0])
    lo = jnp.array([[0.0, -0.1], [0.5, 0.2]])  # misses waypoint 1: infeasible
    hi = jnp.array([[1.0, 0.1], [1.1, 1.0]])
    cp, status = tv.corridor_control_points(wp, durations, lo, hi, CFG)
    assert int(status) == Status.INFEASIBLE and np.all(cp == 0)
    grad = jax.grad(lambda w: jnp.sum(tv.corridor_control_points(w, durations, lo, hi, CFG)[0]))
    assert np.all(grad(wp) == 0)


@pytest.mark.parametrize("interface", ["proxsuite", "qpsolvers"])
def test_a_qp_with_a_large_objective_converges(interface):
    """Objective about -1e9 (as long city-map trajectories have about -1e6): an absolute
    duality-gap tolerance of 1e-9 is below its rounding; the relative one stops at the
    solution. min 1/2 |x|^2 - 1e4 sum(x), 0 <= x <= u: x = min(1e4, u)."""
    n = 40
    upper = np.linspace(5e3, 2e4, n)  # half the bounds active
    problem = qp.QPProblem(
        P=sp.identity(n, format="csc"),
        q=np.full(n, -1e4),
        C=sp.identity(n, format="csc"),
        l=np.zeros(n),
        u=upper,
    )
    result = qp.solve_qp(problem, qp.QPConfig(interface=interface))
    assert result.status == Status.OK, result.message
    np.testing.assert_allclose(result.x, np.minimum(1e4, upper), rtol=1e-9, atol=1e-6)


def _integrals(control_points, durations, points, nodes: int = 8):
    """(int |jerk|^2 dt, int |p - chord|^2 dt) by Gauss-Legendre on each piece (exact:
    the integrands are polynomials of degree <= 10), through scipy's BPoly."""
    from gapjax.testing import bpoly

    curve = bpoly(tj.Trajectory(control_points, durations))
    jerk = curve.derivative(3)
    s, weights = np.polynomial.legendre.leggauss(nodes)
    s, weights = (s + 1) / 2, weights / 2
    starts = np.concatenate([[0.0], np.cumsum(durations)])
    jerk_sq = track_sq = 0.0
    for k, length in enumerate(durations):
        t = starts[k] + length * s
        chord = points[k] + s[:, None] * (points[k + 1] - points[k])
        jerk_sq += length * weights @ np.sum(jerk(t) ** 2, axis=1)
        track_sq += length * weights @ np.sum((curve(t) - chord) ** 2, axis=1)
    return jerk_sq, track_sq


def test_objective_is_squared_jerk_plus_chord_tracking():
    rng = np.random.default_rng(11)
    points = np.cumsum(rng.uniform(-1.0, 2.0, (6, 2)), axis=0)
    durations = rng.uniform(0.5, 3.0, 5)
    config = tj.TrajectoryConfig(tracking_time_s=1.7)
    m, t = assemble.objective_terms(points, durations, config)
    r = assemble.chord_control_points(points)
    weight = 1.7**-6
    constant = weight * np.einsum(
        "id,ij,jd->", r, assemble.tracking_matrix(durations, config).toarray() / weight, r
    )
    for _ in range(3):
        cp = rng.normal(size=(5, 6, 2)) * 2.0
        c = cp.reshape(-1, 2)
        ours = np.einsum("id,ij,jd->", c, m.toarray(), c) - 2 * np.sum(t * c) + constant
        jerk_sq, track_sq = _integrals(cp, durations, points)
        np.testing.assert_allclose(ours, jerk_sq + weight * track_sq, rtol=1e-10)
    untracked, zero = assemble.objective_terms(points, durations, MIN_JERK)
    cp = rng.normal(size=(5, 6, 2))
    c = cp.reshape(-1, 2)
    np.testing.assert_allclose(
        np.einsum("id,ij,jd->", c, untracked.toarray(), c),
        _integrals(cp, durations, points)[0],
        rtol=1e-10,
    )
    assert np.all(zero == 0)


@pytest.mark.parametrize("interface", ["proxsuite", "qpsolvers"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_row_generation_finds_the_all_rows_minimizer(seed, interface):
    pytest.importorskip("clarabel")  # a [bench] extra
    rng = np.random.default_rng(seed)
    angle = np.cumsum(rng.uniform(-1.4, 1.4, 12))
    steps = rng.uniform(0.5, 2.0, (12, 1)) * np.stack([np.cos(angle), np.sin(angle)], -1)
    wp = np.concatenate([np.zeros((1, 2)), np.cumsum(steps, axis=0)])
    fixed = rng.uniform(size=13) < 0.5  # free joints: the corridor's split points
    fixed[[0, -1]] = True
    durations = np.asarray(tj.allocate_times(jnp.asarray(wp), CFG))
    lo, hi = np.minimum(wp[:-1], wp[1:]) - 0.05, np.maximum(wp[:-1], wp[1:]) + 0.05
    problem = assemble.build_hermite_qp(wp, fixed, durations, CFG, None, lo, hi).problem
    every = qp.solve_qp(problem, qp.QPConfig(interface=interface, row_generation=False))
    grown = qp.solve_qp(problem, qp.QPConfig(interface=interface))
    assert every.status == grown.status == Status.OK, grown.message
    values = problem.C @ grown.x
    assert np.all(values >= problem.l - 1e-9) and np.all(values <= problem.u + 1e-9)
    free = qp.solve_qp(problem._replace(C=None, l=None, u=None)).x
    assert np.sum((problem.C @ free < problem.l) | (problem.C @ free > problem.u)) >= 3  # rows bind
    clarabel = qpsolvers.solve_problem(
        qp.to_qpsolvers(problem),
        solver="clarabel",
        tol_gap_abs=1e-12,
        tol_gap_rel=1e-12,
        tol_feas=1e-12,
    )
    np.testing.assert_allclose(grown.x, clarabel.x, atol=1e-6)
    np.testing.assert_allclose(grown.x, every.x, atol=1e-6)


def test_free_joint_between_boxes_that_do_not_meet_is_infeasible():
    wp = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    fixed = np.array([True, False, True])
    lo = np.array([[-0.1, -0.1], [1.5, -0.1]])  # the free joint would have to be in both
    hi = np.array([[1.2, 0.1], [2.1, 0.1]])
    cp, result = tj.solve_corridor_qp(wp, fixed, np.ones(2), CFG, None, lo, hi)
    assert result.status == Status.INFEASIBLE and "do not meet" in result.message
    assert np.all(cp == 0.0)
    hi[0, 0] = 1.6  # now they overlap on x in [1.5, 1.6]
    cp, result = tj.solve_corridor_qp(wp, fixed, np.ones(2), CFG, None, lo, hi)
    assert result.status == Status.OK, result.message
    assert 1.5 - 1e-8 <= cp[0, 5, 0] <= 1.6 + 1e-8


def test_banded_first_round_equals_a_sparse_solve():
    rng = np.random.default_rng(3)
    wp = np.cumsum(rng.uniform(0.3, 1.5, (9, 2)), axis=0)
    fixed = np.array([True, False, True, False, False, True, True, False, True])
    durations = np.asarray(tj.allocate_times(jnp.asarray(wp), CFG))
    problem = assemble.build_hermite_qp(wp, fixed, durations, CFG).problem
    banded = qp._banded_minimizer(problem)
    direct = sp.linalg.spsolve(problem.P.tocsc(), -problem.q)
    np.testing.assert_allclose(banded, direct, rtol=1e-9, atol=1e-9)
    wide = problem._replace(
        P=sp.csc_matrix(np.eye(200) + np.eye(200, k=100) * 0.1 + np.eye(200, k=-100) * 0.1),
        q=np.ones(200),
    )
    assert qp._banded_minimizer(wide) is None  # band 100 > BANDED_LIMIT: the sparse solve
    np.testing.assert_allclose(qp._equality_minimizer(wide), sp.linalg.spsolve(wide.P, -wide.q))
