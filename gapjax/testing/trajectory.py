"""References for the trajectory stage: scipy's Bernstein polynomials, dense KKT algebra."""

from __future__ import annotations

import numpy as np
from scipy.interpolate import BPoly


def bpoly(traj) -> BPoly:
    """The piecewise quintic of a `gapjax.trajectory.Trajectory` as a scipy `BPoly`."""
    cp = np.asarray(traj.control_points)
    breaks = np.concatenate([[0.0], np.cumsum(np.asarray(traj.durations))])
    return BPoly(cp.transpose(1, 0, 2), breaks)


def solve_kkt(problem) -> np.ndarray:
    """Dense KKT solve of an equality-only `gapjax.trajectory.qp.QPProblem` (numpy)."""
    p, a = problem.P.toarray(), problem.A.toarray()
    n, m = p.shape[0], a.shape[0]
    kkt = np.block([[p, a.T], [a, np.zeros((m, m))]])
    return np.linalg.solve(kkt, np.concatenate([-problem.q, problem.b]))[:n]


def kkt_residual(problem, x, tol=1e-6) -> tuple[float, bool]:
    """(max residual of stationarity, equality and box feasibility, box multiplier signs
    right) of a candidate solution ``x`` of a box + equality `QPProblem`.

    The multipliers of the equalities and the active bounds are recovered by least squares.
    """
    p, a = problem.P.toarray(), problem.A.toarray()
    grad = p @ x + problem.q
    lb = np.full_like(x, -np.inf) if problem.lb is None else problem.lb
    ub = np.full_like(x, np.inf) if problem.ub is None else problem.ub
    active = (x <= lb + tol) | (x >= ub - tol)
    basis = np.concatenate([a.T, np.eye(len(x))[:, active]], axis=1)
    mult = np.linalg.lstsq(basis, -grad, rcond=None)[0]
    stationarity = np.abs(grad + basis @ mult).max()
    box_mult = mult[a.shape[0] :]
    at_lower = x[active] <= lb[active] + tol
    at_upper = x[active] >= ub[active] - tol
    sign_ok = bool(np.all(box_mult[at_lower] <= 1e-6) and np.all(box_mult[at_upper] >= -1e-6))
    feasibility = max(np.abs(a @ x - problem.b).max(), np.max(lb - x), np.max(x - ub), 0.0)
    return max(stationarity, feasibility), sign_ok
