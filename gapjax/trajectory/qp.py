"""Convex QP solves through proxsuite (ProxQP): the only gapjax module that imports it.

The problem is ``min 1/2 x^T P x + q^T x  s.t.  A x = b,  l <= C x <= u,  lb <= x <= ub``
with sparse (scipy CSC) matrices. `solve_qp` goes through qpsolvers (``solver="proxqp"``,
sparse backend); `WarmQP` keeps a proxsuite sparse model alive and re-solves an updated
problem with the same sparsity through proxsuite's own ``update`` and
``WARM_START_WITH_PREVIOUS_RESULT``. Both return a `QPResult` with a status code and a
finite ``x`` (zeros when the solver produced none).

With ``QPConfig.row_generation`` (the default) `solve_qp` solves with a growing subset of the
rows of ``C``: first none, then, round by round, the rows the last solution violates (and
those within ``row_slack`` of a bound), until it violates none. The last solution is
feasible for every row and optimal for a relaxation, so it is the full problem's minimizer (a
round that fails is solved again with every row: ProxQP's primal-infeasibility test fires on
some feasible subsets). A long city corridor QP keeps a few
dozen of its ~1,000 box rows; what that saves, and costs on small QPs, is measured in
``docs/decisions.md``.

Everything here is eager numpy/scipy (no JAX): the QP path is the slow, exact, constrained
stage; the differentiable equality-only case is `gapjax.trajectory.banded.min_jerk_banded`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import NamedTuple

import numpy as np
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from proxsuite import proxqp

from gapjax.core import validate as check
from gapjax.core.status import Status


@dataclasses.dataclass(frozen=True)
class QPConfig:
    """Static ProxQP settings.

    Attributes:
      eps_abs: absolute primal/dual residual tolerance.
      eps_rel: relative tolerance (0 = absolute only).
      max_iter: outer iteration cap; hitting it gives NOT_CONVERGED.
      interface: "qpsolvers" (``qpsolvers.solve_problem(solver="proxqp", backend="sparse")``;
        two-sided rows ``l <= C x <= u`` become two one-sided blocks) or "proxsuite"
        (``proxqp.sparse.QP`` directly, two-sided rows native; what `WarmQP` uses).
      preconditioner: let ProxQP compute its (Ruiz) preconditioner at init. Off by default:
        the trajectory QPs arrive scaled to unit mean diagonal (``docs/decisions.md``).
      check_duality_gap: also stop on the duality gap; without it ProxQP stops on
        primal/dual residuals alone, further from the solution where boxes are active.
      row_generation: solve with the violated rows of C only, added round by round (module
        docstring); `WarmQP` always keeps every row.
      row_slack: with row generation, the rows within this distance of a bound (in the rows'
        units: metres for the corridor QP) join the violated ones, which saves rounds.
      eps_gap_rel: the duality gap may also be this fraction of the objective's terms (it
        stops at gap <= eps_abs + eps_gap_rel * max(|x'Px|, |q'x|, ...), ProxQP's relative
        form). An absolute 1e-9 alone is below float64 rounding for the objectives of long
        city-map trajectories (about 1e6): half of such QPs never stopped
        (``docs/decisions.md``).
    """

    eps_abs: float = 1e-9
    eps_rel: float = 0.0
    max_iter: int = 1_000
    interface: str = "qpsolvers"
    preconditioner: bool = False
    check_duality_gap: bool = True
    eps_gap_rel: float = 1e-10
    row_generation: bool = True
    row_slack: float = 0.05

    def __post_init__(self):
        check.one_of(self, "interface", ("qpsolvers", "proxsuite"))
        check.number(self, "eps_abs", positive=True)
        check.number(self, "eps_rel", low=0)
        check.number(self, "eps_gap_rel", low=0)
        check.number(self, "row_slack", low=0)
        check.integer(self, "max_iter", low=1)


class QPProblem(NamedTuple):
    """A convex QP (eager, scipy CSC)::

        min 1/2 x'Px + q'x  s.t.  A x = b,  l <= C x <= u,  lb <= x <= ub

    Attributes:
      P: (n, n) symmetric PSD sparse matrix.
      q: (n,) float64.
      A: (m, n) sparse equality matrix, or None.
      b: (m,) float64, or None.
      lb, ub: (n,) float64 box bounds, or None (no box).
      C: (p, n) sparse two-sided inequality matrix, or None.
      l, u: (p,) float64 bounds of ``C x`` (may be +-inf), or None.
    """

    P: sp.csc_matrix
    q: np.ndarray
    A: sp.csc_matrix | None = None
    b: np.ndarray | None = None
    lb: np.ndarray | None = None
    ub: np.ndarray | None = None
    C: sp.csc_matrix | None = None
    l: np.ndarray | None = None
    u: np.ndarray | None = None


class QPResult(NamedTuple):
    """Outcome of one solve.

    Attributes:
      x: (n,) float64 primal solution; zeros unless the solver returned finite values.
      status: int `Status` code (OK, INFEASIBLE, NOT_CONVERGED).
      iterations: solver iterations.
      time_s: wall time of the solve call (model setup included for a cold solve).
      message: human-readable status.
    """

    x: np.ndarray
    status: int
    iterations: int
    time_s: float
    message: str


def _validate(problem: QPProblem) -> None:
    """Shape and finiteness checks at the public boundary."""
    n = problem.q.shape[0]
    if problem.P.shape != (n, n):
        raise ValueError(f"P must be ({n}, {n}), got {problem.P.shape}")
    if (problem.A is None) != (problem.b is None):
        raise ValueError("A and b must be given together")
    if problem.A is not None and problem.A.shape != (problem.b.shape[0], n):
        raise ValueError(f"A must be ({problem.b.shape[0]}, {n}), got {problem.A.shape}")
    for name in ("q", "b"):
        value = getattr(problem, name)
        if value is not None and not np.all(np.isfinite(value)):
            raise ValueError(f"{name} contains NaN or inf")
    if problem.lb is not None and problem.ub is not None and np.any(problem.lb > problem.ub):
        bad = int(np.argmax(problem.lb > problem.ub))
        raise ValueError(f"box bound lb > ub at variable {bad}")
    if (problem.C is None) != (problem.l is None) or (problem.C is None) != (problem.u is None):
        raise ValueError("C, l and u must be given together")
    if problem.C is not None:
        if problem.C.shape != (problem.l.shape[0], n) or problem.u.shape != problem.l.shape:
            raise ValueError(f"C must be (p, {n}) with l, u of length p")
        if np.any(np.isnan(problem.l)) or np.any(np.isnan(problem.u)):
            raise ValueError("l or u contains NaN")


def _violation(problem: QPProblem, x: np.ndarray) -> float:
    """The largest violation of ``problem``'s constraints at ``x`` (0 when feasible)."""
    worst = 0.0
    if problem.A is not None:
        worst = max(worst, float(np.max(np.abs(problem.A @ x - problem.b), initial=0.0)))
    if problem.C is not None:
        values = problem.C @ x
        below, above = problem.l - values, values - problem.u
        worst = max(worst, float(np.max(np.maximum(below, above), initial=0.0)))
    if problem.lb is not None:
        worst = max(worst, float(np.max(problem.lb - x, initial=0.0)))
    if problem.ub is not None:
        worst = max(worst, float(np.max(x - problem.ub, initial=0.0)))
    return worst


def _status_of(info, violation: float) -> tuple[int, str]:
    """Maps a proxsuite ``results.info`` to a `Status` and message. The constraint
    ``violation`` is computed here: ProxQP's sparse backend leaves ``info.pri_res`` and
    ``info.dua_res`` at 0."""
    out = proxqp.QPSolverOutput
    if info.status == out.PROXQP_SOLVED:
        return Status.OK, "solved"
    if info.status in (out.PROXQP_PRIMAL_INFEASIBLE, out.PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE):
        return Status.INFEASIBLE, f"primal infeasible (constraints violated by {violation:.3g})"
    if info.status == out.PROXQP_DUAL_INFEASIBLE:
        return Status.INFEASIBLE, "dual infeasible (objective unbounded below)"
    return Status.NOT_CONVERGED, (
        f"not converged after {info.iter} iterations (constraints violated by "
        f"{violation:.3g}, duality gap {info.duality_gap:.3g})"
    )


def _finite_or_zero(x, n: int) -> np.ndarray:
    x = np.zeros(n) if x is None else np.asarray(x, dtype=float)
    return x if x.shape == (n,) and np.all(np.isfinite(x)) else np.zeros(n)


def _result(problem: QPProblem, x, info, seconds: float) -> QPResult:
    """The `QPResult` of a solve; a closest-feasible solution whose constraints hold (within
    `FEASIBLE_TOLERANCE`) is the problem's solution."""
    x = _finite_or_zero(x, problem.q.shape[0])
    violation = _violation(problem, x)
    closest = info.status == proxqp.QPSolverOutput.PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE
    if closest and violation <= FEASIBLE_TOLERANCE * _bound_scale(problem):
        return QPResult(x, int(Status.OK), int(info.iter), seconds, "solved")
    status, message = _status_of(info, violation)
    return QPResult(x, int(status), int(info.iter), seconds, message)


def equality_gap(problem: QPProblem, config: QPConfig = QPConfig()) -> float:
    """Smallest ``max |A x - b|`` over the box ``lb <= x <= ub`` (0 when feasible).

    A phase-1 QP ``min |s|^2  s.t.  A x + s = b, lb <= x <= ub`` (always feasible), solved
    with ProxQP; used to tell an infeasible problem from a slow one, since ProxQP can run
    to its iteration cap on infeasible box + equality problems instead of reporting them.
    """
    if problem.A is None:
        return 0.0
    n, m = problem.q.shape[0], problem.b.shape[0]
    big = np.full(m, 1e20)
    phase1 = QPProblem(
        P=sp.block_diag([1e-9 * sp.identity(n), sp.identity(m)], format="csc"),
        q=np.zeros(n + m),
        A=sp.hstack([sp.csc_matrix(problem.A), sp.identity(m)], format="csc"),
        b=problem.b,
        lb=None if problem.lb is None else np.concatenate([problem.lb, -big]),
        ub=None if problem.ub is None else np.concatenate([problem.ub, big]),
        C=None if problem.C is None else sp.hstack([problem.C, sp.csc_matrix((len(problem.l), m))]),
        l=problem.l,
        u=problem.u,
    )
    solution = _solve_once(phase1, dataclasses.replace(config, eps_abs=1e-10))
    return float(np.max(np.abs(solution.x[n:]))) if solution.x is not None else math.inf


def one_sided(problem: QPProblem):
    """``l <= C x <= u`` as qpsolvers' ``G x <= h`` (infinite sides dropped); (None, None)
    when there is no C."""
    if problem.C is None:
        return None, None
    c = sp.csc_matrix(problem.C)
    upper, lower = np.isfinite(problem.u), np.isfinite(problem.l)
    g = sp.vstack([c[upper], -c[lower]], format="csc")
    return g, np.concatenate([problem.u[upper], -problem.l[lower]])


def to_qpsolvers(problem: QPProblem) -> qpsolvers.Problem:  # noqa: F821 (imported below)
    """The same QP as a `qpsolvers.Problem` (for peers and `solve_qp`)."""
    import qpsolvers  # here, not at the top: it costs ~0.15 s to import (the CLI's start-up)

    g, h = one_sided(problem)
    return qpsolvers.Problem(
        sp.csc_matrix(problem.P),
        np.asarray(problem.q, dtype=float),
        G=g,
        h=h,
        A=None if problem.A is None else sp.csc_matrix(problem.A),
        b=problem.b,
        lb=problem.lb,
        ub=problem.ub,
    )


def _solve_once(problem: QPProblem, config: QPConfig, closest: bool = False):
    """One ProxQP solve through qpsolvers; ``closest``: ProxQP's closest-feasible mode (it
    minimizes the objective over the points nearest to satisfying the constraints, which on
    a feasible problem is its solution)."""
    import qpsolvers

    qp = to_qpsolvers(problem)
    return qpsolvers.solve_problem(
        qp,
        solver="proxqp",
        backend="sparse",
        eps_abs=config.eps_abs,
        eps_rel=config.eps_rel,
        max_iter=config.max_iter,
        compute_preconditioner=config.preconditioner,
        check_duality_gap=config.check_duality_gap,
        eps_duality_gap_abs=config.eps_abs,
        eps_duality_gap_rel=config.eps_gap_rel,
        primal_infeasibility_solving=closest,
    )


# The largest constraint violation at which a closest-feasible solve counts as feasible,
# relative to 1 + the largest finite bound
FEASIBLE_TOLERANCE = 1e-9


def _bound_scale(problem: QPProblem) -> float:
    """1 + the largest finite |bound| of ``problem`` (b, l, u, lb, ub)."""
    bounds = [v for v in (problem.b, problem.l, problem.u, problem.lb, problem.ub) if v is not None]
    finite = [np.abs(v[np.isfinite(v)]) for v in bounds]
    return 1.0 + max((float(np.max(v)) for v in finite if v.size), default=0.0)


def _checked_claim(problem: QPProblem, solution, config: QPConfig):
    """``solution``, or when ProxQP called the problem primal infeasible, the closest-feasible
    solve (`_solve_once`); the caller's `_result` reads it as solved when its violation is
    within `FEASIBLE_TOLERANCE`. ProxQP's infeasibility test can fire on a feasible problem
    whose two-sided rows qpsolvers has split into pairs of one-sided ones (a 20-variable
    corridor QP after one iteration; solved with the rows two-sided, and by Clarabel, OSQP
    and PIQP)."""
    if solution.extras["info"].status != proxqp.QPSolverOutput.PROXQP_PRIMAL_INFEASIBLE:
        return solution
    return _solve_once(problem, config, closest=True)


def _diagnose(problem: QPProblem, result: QPResult, config: QPConfig) -> QPResult:
    """Turns NOT_CONVERGED into INFEASIBLE when the phase-1 gap proves infeasibility."""
    if result.status != Status.NOT_CONVERGED or problem.A is None:
        return result
    gap = equality_gap(problem, config)
    if gap <= 1e-6 * max(1.0, float(np.max(np.abs(problem.b)))):
        return result
    message = f"primal infeasible (closest point of the box misses A x = b by {gap:.3g})"
    return result._replace(status=int(Status.INFEASIBLE), message=message)


def solve_qp(problem: QPProblem, config: QPConfig = QPConfig()) -> QPResult:
    """Solves a QP once (cold start) with ProxQP's sparse backend, through qpsolvers
    (``config.interface == "qpsolvers"``, the default) or proxsuite's own API ("proxsuite"),
    with every row of C or, with ``config.row_generation``, the rows it needs (module
    docstring).

    When ProxQP stops without a solution, a phase-1 solve (`equality_gap`) decides between
    INFEASIBLE and NOT_CONVERGED.

    Args:
      problem: the `QPProblem` (eager; matrices are converted to CSC).
      config: static tolerances.

    Returns:
      `QPResult`; ``status`` OK, INFEASIBLE or NOT_CONVERGED, ``x`` never NaN;
      ``iterations`` and ``time_s`` summed over the rounds of row generation.

    Raises:
      ValueError: on inconsistent shapes, NaN data or lb > ub.
    """
    _validate(problem)
    if config.row_generation and problem.C is not None:
        return _solve_generating_rows(problem, config)
    return _solve_all_rows(problem, config)


def _solve_all_rows(problem: QPProblem, config: QPConfig) -> QPResult:
    if config.interface == "proxsuite":
        return WarmQP(config).solve(problem)
    start = time.perf_counter()
    first = _solve_once(problem, config)
    solution = _checked_claim(problem, first, config)
    seconds = time.perf_counter() - start
    result = _result(problem, solution.x, solution.extras["info"], seconds)
    if solution is not first:  # both solves' iterations
        result = result._replace(iterations=result.iterations + int(first.extras["info"].iter))
    return _diagnose(problem, result, config)


def _with_rows(problem: QPProblem, rows: sp.csr_matrix, chosen: np.ndarray) -> QPProblem:
    """``problem`` keeping the rows ``chosen`` of C (none: no C)."""
    if not chosen.any():
        return problem._replace(C=None, l=None, u=None)
    return problem._replace(C=rows[chosen].tocsc(), l=problem.l[chosen], u=problem.u[chosen])


BANDED_LIMIT = 64  # widest band of P solved as a banded Cholesky in `_equality_minimizer`


def _banded_minimizer(problem: QPProblem) -> np.ndarray | None:
    """``P x = -q`` by a banded Cholesky when P's band is at most `BANDED_LIMIT` wide (the
    trajectory QPs: joints in order), None otherwise or when P is not positive definite."""
    entries = sp.coo_matrix(problem.P)
    if entries.nnz == 0:
        return None
    band = int(np.max(np.abs(entries.row - entries.col)))
    if band > BANDED_LIMIT:
        return None
    upper = entries.row <= entries.col
    stored = np.zeros((band + 1, problem.q.shape[0]))
    np.add.at(
        stored,
        (band + entries.row[upper] - entries.col[upper], entries.col[upper]),
        entries.data[upper],
    )
    try:
        return scipy.linalg.solveh_banded(stored, -problem.q, check_finite=False)
    except np.linalg.LinAlgError:
        return None


def _equality_minimizer(problem: QPProblem) -> np.ndarray | None:
    """Minimizer of ``problem`` without C and boxes (a banded Cholesky or one sparse KKT
    solve), None when the KKT matrix is singular. Row generation's first round: ProxQP's
    dual-infeasibility test fires on such problems when P has eigenvalues below its 1e-4
    threshold."""
    n = problem.q.shape[0]
    if problem.A is None:
        x = _banded_minimizer(problem)
        if x is not None:
            return x if np.all(np.isfinite(x)) else None
        kkt, rhs = _csc(problem.P), -problem.q
    else:
        a = _csc(problem.A)
        kkt = sp.bmat([[problem.P, a.T], [a, None]], format="csc")
        rhs = np.concatenate([-problem.q, problem.b])
    try:
        x = spla.splu(kkt).solve(rhs)[:n]
    except RuntimeError:  # exactly singular
        return None
    return x if np.all(np.isfinite(x)) else None


def _solve_generating_rows(problem: QPProblem, config: QPConfig) -> QPResult:
    """Row generation (module docstring): at most one round per row of C."""
    start = time.perf_counter()
    rows = sp.csr_matrix(problem.C)
    chosen = np.zeros(rows.shape[0], dtype=bool)
    plain = dataclasses.replace(config, row_generation=False)
    first = _equality_minimizer(problem) if problem.lb is None and problem.ub is None else None
    result = None if first is None else QPResult(first, int(Status.OK), 1, 0.0, "solved")
    iterations = 0
    while True:
        if result is None:
            result = _solve_all_rows(_with_rows(problem, rows, chosen), plain)
        iterations += result.iterations
        if result.status != Status.OK:
            if not chosen.all():  # ProxQP's infeasibility tests misfire on some subsets
                result = _solve_all_rows(problem, plain)
                iterations += result.iterations
            break
        values = rows @ result.x
        low, high = values < problem.l - config.eps_abs, values > problem.u + config.eps_abs
        violated = ~chosen & (low | high)
        if not violated.any():
            break
        near = (values < problem.l + config.row_slack) | (values > problem.u - config.row_slack)
        chosen |= violated | near
        result = None
    return result._replace(iterations=iterations, time_s=time.perf_counter() - start)


def _inequality_rows(problem: QPProblem):
    """``C`` and box bounds stacked as proxsuite's two-sided rows ``l <= C x <= u``."""
    n = problem.q.shape[0]
    mats, lows, ups = [], [], []
    if problem.C is not None:
        mats.append(_csc(problem.C))
        lows.append(np.clip(problem.l, -1e20, 1e20))
        ups.append(np.clip(problem.u, -1e20, 1e20))
    if problem.lb is not None or problem.ub is not None:
        mats.append(sp.identity(n, format="csc"))
        lows.append(np.full(n, -1e20) if problem.lb is None else np.asarray(problem.lb, float))
        ups.append(np.full(n, 1e20) if problem.ub is None else np.asarray(problem.ub, float))
    if not mats:
        return None, None, None
    if len(mats) == 1:
        return mats[0], lows[0], ups[0]
    return sp.vstack(mats, format="csc"), np.concatenate(lows), np.concatenate(ups)


def _signature(problem: QPProblem) -> tuple:
    """Sizes and sparsity patterns that must match for an in-place proxsuite update."""

    def pattern(m):
        if m is None:
            return None
        m = _csc(m)
        return (m.shape, m.indptr.tobytes(), m.indices.tobytes())

    has_box = problem.lb is not None or problem.ub is not None
    return (pattern(problem.P), pattern(problem.A), pattern(problem.C), has_box)


class WarmQP:
    """A proxsuite sparse model kept alive between solves of same-structure problems.

    The first `solve` initializes the model (cold); later calls with the same sizes and
    sparsity patterns update the data in place (matrices only when their values changed)
    and warm start from the previous primal-dual result
    (``InitialGuess.WARM_START_WITH_PREVIOUS_RESULT``). A problem with another structure
    re-initializes. Eager and stateful: not for use under `jax.jit`.
    """

    def __init__(self, config: QPConfig = QPConfig()):
        self.config = config
        self._model = None
        self._signature = None
        self._matrices = None

    def _init(self, problem: QPProblem, matrices) -> None:
        P, A, C, l, u = matrices
        n = problem.q.shape[0]
        self._model = proxqp.sparse.QP(
            n, 0 if A is None else A.shape[0], 0 if C is None else C.shape[0]
        )
        settings = self._model.settings
        settings.eps_abs, settings.eps_rel = self.config.eps_abs, self.config.eps_rel
        settings.max_iter = self.config.max_iter
        settings.check_duality_gap = self.config.check_duality_gap
        settings.eps_duality_gap_abs = self.config.eps_abs
        settings.eps_duality_gap_rel = self.config.eps_gap_rel
        settings.initial_guess = proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS
        self._model.init(
            P, problem.q, A, problem.b, C, l, u, compute_preconditioner=self.config.preconditioner
        )

    def _update(self, problem: QPProblem, matrices) -> None:
        P, A, C, l, u = matrices
        changed = [
            None if new is None or np.array_equal(new.data, old.data) else new
            for new, old in zip((P, A, C), self._matrices[:3], strict=True)
        ]
        self._model.settings.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        self._model.update(
            H=changed[0], g=problem.q, A=changed[1], b=problem.b, C=changed[2], l=l, u=u
        )

    def solve(self, problem: QPProblem) -> QPResult:
        """Solves ``problem``, warm-started when the structure matches the previous one.

        Returns:
          `QPResult` (``time_s`` covers model init or update plus the solve).
        """
        _validate(problem)
        start = time.perf_counter()
        C, l, u = _inequality_rows(problem)
        matrices = (_csc(problem.P), _csc(problem.A), C, l, u)
        signature = _signature(problem)
        if self._model is None or signature != self._signature:
            self._init(problem, matrices)
            self._signature = signature
        else:
            self._update(problem, matrices)
        self._matrices = matrices
        self._model.solve()
        seconds = time.perf_counter() - start
        results = self._model.results
        result = _result(problem, results.x, results.info, seconds)
        return _diagnose(problem, result, self.config)


def _csc(matrix):
    return None if matrix is None else sp.csc_matrix(matrix).tocsc()
