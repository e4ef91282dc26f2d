"""Benchmark: minimum-jerk quintic solves, equality-only and with corridor boxes.

For N segments (default 10, 50, 200) on the same random zig-zag waypoints, times

* equality-only: gapjax banded `lax.scan` (jit, one trajectory, and vmap over a batch),
  a LAPACK banded solve of the same joint system (scipy ``solve_banded``, the O(N) limit),
  and the sparse QP through `gapjax.trajectory.qp` (ProxQP) and qpsolvers (osqp, clarabel,
  piqp, proxqp dense);
* corridor: tight boxes (segment bounding box + margin) so that constraints bind, the default
  objective (squared jerk + chord tracking, ``TrajectoryConfig.tracking_time_s``);
  `gapjax.trajectory.qp` cold (ProxQP through proxsuite with row generation, the default;
  every row; through qpsolvers), its `WarmQP` re-solve after moving the waypoints by a few
  millimetres, the same peers, and the squared jerk alone (the objective of runs before
  the tracking term). The equality-only part solves the squared jerk alone, the banded
  solve's objective.

Prints median milliseconds, ratios to the banded LAPACK / gapjax proxqp rows and the max
control-point difference to the reference solution; writes ``<out>/bench_qp.json``.

City part (issue 15): the 12 longest queries of MovingAI's Boston_0_256 scen (1 m per cell,
point robot), planned by the classical planner and fitted by `gapjax.episode.fit_waypoints`
(the command line's trajectory stage); each corridor QP it solves is recorded (the
`gapjax.trajectory.fit.solve_qp` it calls, wrapped here) and solved again by the qpsolvers
peers. Reported per query: pieces, variables, gapjax's status, iterations and QP time, each
peer's time and its objective relative to the best one found.
"""

from __future__ import annotations

import json
import math
import pathlib
import statistics
import time

import jax
import jax.numpy as jnp
import numpy as np
import qpsolvers
import scipy.linalg

from gapjax import trajectory as tj
from gapjax.testing.bench import interleaved_medians_s, machine, median_time_s, script_parser
from gapjax.trajectory import assemble, banded, bernstein, qp

ROOT = pathlib.Path(__file__).resolve().parents[1]
PEERS = ("osqp", "clarabel", "piqp")
PEER_OPTIONS = {
    "osqp": {
        "eps_abs": 1e-9,
        "eps_rel": 0.0,
        "max_iter": 200_000,
        "polish": True,
        "verbose": False,
    },
    "clarabel": {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10},
    "piqp": {"eps_abs": 1e-9, "eps_rel": 0.0},
}


def make_waypoints(seed: int, n_seg: int) -> np.ndarray:
    """Zig-zag waypoints [m]: steps of 0.5-1.5 m, turning left and right."""
    rng = np.random.default_rng(seed)
    angle = np.cumsum(rng.uniform(-1.2, 1.2, n_seg))
    step = rng.uniform(0.5, 1.5, n_seg)[:, None] * np.stack([np.cos(angle), np.sin(angle)], -1)
    return np.concatenate([np.zeros((1, 2)), np.cumsum(step, axis=0)])


def tight_boxes(waypoints: np.ndarray, margin: float):
    """Per-segment bounding boxes grown by ``margin`` [m]."""
    lo = np.minimum(waypoints[:-1], waypoints[1:]) - margin
    hi = np.maximum(waypoints[:-1], waypoints[1:]) + margin
    return lo, hi


def median_ms(fn, repeats: int) -> float:
    return 1e3 * median_time_s(fn, repeats)


def interleaved_median_ms(fns: dict, repeats: int) -> dict:
    """Median ms of each callable, called in turn (the cheap equality-only rows swing by ~2x
    between back-to-back runs otherwise)."""
    return {name: 1e3 * s for name, s in interleaved_medians_s(fns, repeats).items()}


def joint_system_numpy(waypoints, durations):
    """Banded (LAPACK) form of the joint system of `tj.min_jerk_banded`, one matrix for both
    axes: ``ab`` (7, 2(N+1)) diagonal-ordered and ``rhs`` (2(N+1), 2)."""
    diag, lower, upper, rhs = (
        np.asarray(a)
        for a in banded.joint_system(
            jnp.asarray(durations), jnp.asarray(waypoints), jnp.zeros((2, 2)), jnp.zeros((2, 2))
        )
    )
    n = diag.shape[0]
    dense_rows = np.zeros((2 * n, 2 * n))
    idx = np.arange(n)
    for r in range(2):
        for c in range(2):
            dense_rows[2 * idx + r, 2 * idx + c] = diag[:, r, c]
            dense_rows[2 * idx[1:] + r, 2 * idx[:-1] + c] = lower[1:, r, c]
            dense_rows[2 * idx[:-1] + r, 2 * idx[1:] + c] = upper[:-1, r, c]
    ab = np.zeros((7, 2 * n))
    for offset in range(-3, 4):
        diagonal = np.diagonal(dense_rows, offset)
        if offset >= 0:
            ab[3 - offset, offset:] = diagonal
        else:
            ab[3 - offset, : 2 * n + offset] = diagonal
    return ab, rhs.reshape(2 * n, 2)


def lapack_banded(waypoints, durations, ab, rhs):
    """Solve + control points from the joint (v, a) values (numpy only)."""
    joint = scipy.linalg.solve_banded((3, 3), ab, rhs, check_finite=False).reshape(-1, 2, 2)
    hermite = np.concatenate(
        [waypoints[:-1, None], joint[:-1], waypoints[1:, None], joint[1:]], axis=1
    )
    scale = durations[:, None, None] ** np.array([0, 1, 2, 0, 1, 2])[None, :, None]
    return np.einsum("ij,njd->nid", bernstein.hermite_unit(), hermite * scale)


def peer_solve(problem: qp.QPProblem, solver: str, to_cp):
    """Solves ``problem`` with a qpsolvers backend; control points or None on failure."""
    kwargs = dict(PEER_OPTIONS.get(solver, {}))
    qps = qp.to_qpsolvers(problem)
    if solver == "proxqp_dense":
        solver, kwargs = "proxqp", {"backend": "dense", "eps_abs": 1e-9, "eps_rel": 0.0}
        qps = qpsolvers.Problem(
            *(m.toarray() if hasattr(m, "toarray") else m for m in qps.unpack())
        )
    solution = qpsolvers.solve_problem(qps, solver=solver, **kwargs)
    if solution.x is None or not solution.found:
        return None
    return to_cp(solution.x)


def row(n_seg, kind, method, ms, diff, note=""):
    return {
        "n_segments": n_seg,
        "problem": kind,
        "method": method,
        "median_ms": ms,
        "max_diff": diff,
        "note": note,
    }


def diff_to(ref, value) -> float:
    return math.inf if value is None else float(np.max(np.abs(np.asarray(value) - ref)))


EQ19 = tj.TrajectoryConfig(tracking_time_s=None)  # squared jerk alone: the banded solve's


def forms(waypoints, durations, boxes, config):
    """The two QP forms of the same trajectory problem: name -> (problem, x -> cp)."""
    fixed = np.ones(len(waypoints), bool)
    lo, hi = boxes if boxes is not None else (None, None)
    cp_problem = assemble.build_qp(waypoints, fixed, durations, config, None, lo, hi)
    hermite = assemble.build_hermite_qp(waypoints, fixed, durations, config, None, lo, hi)
    k = len(durations)
    return {
        "control_points": (cp_problem, lambda x: assemble.control_points_from_qp(x, k)),
        "hermite": (hermite.problem, hermite.control_points),
    }


GAPJAX_VARIANTS = (
    ("hermite", qp.QPConfig(interface="proxsuite")),
    ("hermite", qp.QPConfig(interface="proxsuite", row_generation=False)),
    ("hermite", qp.QPConfig(interface="proxsuite", preconditioner=True)),
    ("hermite", qp.QPConfig(interface="qpsolvers")),
    ("control_points", qp.QPConfig(interface="qpsolvers")),
    ("control_points", qp.QPConfig(interface="proxsuite")),
)


def qp_rows(n_seg, kind, problems, ref, repeats):
    """gapjax.qp variants, then the qpsolvers peers on both forms."""
    rows = []
    for form, config in GAPJAX_VARIANTS:
        problem, to_cp = problems[form]
        result = qp.solve_qp(problem, config)
        ms = median_ms(lambda p=problem, c=config: qp.solve_qp(p, c), repeats)
        name = f"gapjax.qp proxqp {config.interface} {form}"
        name += " precond" if config.preconditioner else ""
        name += "" if config.row_generation else " all rows"
        note = f"{result.message}, {result.iterations} it"
        rows.append(row(n_seg, kind, name, ms, diff_to(ref, to_cp(result.x)), note))
    for form, (problem, to_cp) in problems.items():
        if problem.A is None and problem.C is None:
            continue  # unconstrained (hermite, equality-only): peers fall back to LSQR
        for solver in ("proxqp_dense",) + PEERS:
            if solver == "proxqp_dense" and (n_seg > 50 or form == "control_points"):
                continue
            value = peer_solve(problem, solver, to_cp)
            ms = median_ms(lambda s=solver, p=problem, f=to_cp: peer_solve(p, s, f), repeats)
            rows.append(row(n_seg, kind, f"qpsolvers {solver} {form}", ms, diff_to(ref, value)))
    return rows


def bench_equality(n_seg, waypoints, durations, batch, repeats, compile_s):
    wp_j, dur_j = jnp.asarray(waypoints), jnp.asarray(durations)
    start = time.perf_counter()
    ref = np.asarray(jax.block_until_ready(tj.min_jerk_banded(wp_j, dur_j)).control_points)
    compile_s[f"banded_N{n_seg}"] = time.perf_counter() - start
    ab, rhs = joint_system_numpy(waypoints, durations)
    lapack = lapack_banded(waypoints, durations, ab, rhs)
    single = interleaved_median_ms(
        {
            "jax": lambda: jax.block_until_ready(tj.min_jerk_banded(wp_j, dur_j)),
            "lapack": lambda: scipy.linalg.solve_banded((3, 3), ab, rhs, check_finite=False),
            "lapack_cp": lambda: lapack_banded(waypoints, durations, ab, rhs),
        },
        10 * repeats,  # microsecond rows: cheap to repeat, noisy otherwise
    )
    rows = [row(n_seg, "eq", "gapjax banded jit", single["jax"], 0.0, "interleaved with LAPACK")]
    wps = jnp.asarray(np.stack([waypoints + 0.01 * k for k in range(batch)]))
    durs = jnp.broadcast_to(dur_j, (batch, n_seg))
    batched = jax.jit(jax.vmap(tj.min_jerk_banded))
    start = time.perf_counter()
    jax.block_until_ready(batched(wps, durs))
    compile_s[f"banded_vmap{batch}_N{n_seg}"] = time.perf_counter() - start
    ms = median_ms(lambda: jax.block_until_ready(batched(wps, durs)), max(3, repeats // 4))
    name = f"gapjax banded vmap x{batch} (per traj)"
    rows.append(row(n_seg, "eq", name, ms / batch, 0.0, f"batch call {ms:.2f} ms"))
    lapack_diff = diff_to(ref, lapack)
    rows.append(
        row(n_seg, "eq", "LAPACK solve_banded", single["lapack"], lapack_diff, "solve only")
    )
    name, note = "LAPACK solve_banded + control points", "solve + Hermite->Bernstein (numpy)"
    rows.append(row(n_seg, "eq", name, single["lapack_cp"], lapack_diff, note))
    rows += qp_rows(n_seg, "eq", forms(waypoints, durations, None, EQ19), ref, repeats)
    return rows


def bench_corridor(n_seg, waypoints, durations, margin, repeats):
    config = tj.TrajectoryConfig()
    boxes = tight_boxes(waypoints, margin)
    problems = forms(waypoints, durations, boxes, config)
    problem, to_cp = problems["hermite"]
    result = qp.solve_qp(problem, qp.QPConfig(interface="proxsuite"))
    ref = to_cp(result.x)
    fixed = np.ones(n_seg + 1, bool)
    build_ms = median_ms(
        lambda: assemble.build_hermite_qp(waypoints, fixed, durations, config, None, *boxes),
        repeats,
    )
    rows = [row(n_seg, "corridor", "gapjax build_hermite_qp (assembly)", build_ms, 0.0)]
    rows += qp_rows(n_seg, "corridor", problems, ref, repeats)
    rows.append(warm_row(n_seg, waypoints, durations, boxes, problem, result, repeats))
    rows.append(eq19_row(n_seg, waypoints, durations, boxes, repeats))
    active = int(np.sum(np.isclose(problem.C @ result.x, problem.l, atol=1e-7)))
    active += int(np.sum(np.isclose(problem.C @ result.x, problem.u, atol=1e-7)))
    rows[1]["note"] += f"; {active} active box rows of {problem.C.shape[0]}"
    return rows


def eq19_row(n_seg, waypoints, durations, boxes, repeats):
    """The corridor QP with the squared jerk alone (no chord tracking; the objective of the
    runs before it), against its own solution: timing only."""
    problem = forms(waypoints, durations, boxes, EQ19)["hermite"][0]
    result = qp.solve_qp(problem, qp.QPConfig(interface="proxsuite"))
    ms = median_ms(lambda: qp.solve_qp(problem, qp.QPConfig(interface="proxsuite")), repeats)
    note = f"{result.message}, {result.iterations} it; another objective: no diff"
    return row(n_seg, "corridor", "gapjax.qp proxqp proxsuite hermite Eq 19 alone", ms, 0.0, note)


def warm_row(n_seg, waypoints, durations, boxes, problem, cold, repeats):
    """WarmQP re-solves after moving the waypoints by up to 5 mm (same structure)."""
    config = tj.TrajectoryConfig()
    fixed = np.ones(n_seg + 1, bool)
    rng = np.random.default_rng(n_seg)
    moved = [waypoints + rng.uniform(-0.005, 0.005, waypoints.shape) for _ in range(repeats)]
    hermites = [assemble.build_hermite_qp(w, fixed, durations, config, None, *boxes) for w in moved]
    solver = qp.WarmQP(qp.QPConfig(interface="proxsuite"))
    solver.solve(problem)
    times, iters, diffs = [], [], []
    for h in hermites:
        start = time.perf_counter()
        warm = solver.solve(h.problem)
        times.append(time.perf_counter() - start)
        iters.append(warm.iterations)
        again = qp.solve_qp(h.problem, qp.QPConfig(interface="proxsuite"))
        diffs.append(diff_to(h.control_points(again.x), h.control_points(warm.x)))
    note = f"median iterations {statistics.median(iters)} (cold {cold.iterations}); "
    note += "diff vs a cold solve of the moved problem"
    name = "gapjax.qp WarmQP re-solve hermite"
    return row(n_seg, "corridor", name, 1e3 * statistics.median(times), max(diffs), note)


def print_table(rows):
    header = f"{'N':>4} {'problem':9} {'method':50} {'median ms':>10} {'ratio':>8} {'max diff':>9}"
    print(header)
    print("-" * len(header))
    for r in rows:
        cells = f"{r['n_segments']:>4} {r['problem']:9} {r['method']:50} {r['median_ms']:>10.3f}"
        print(f"{cells} {r['ratio']:>8.2f} {r['max_diff']:>9.1e}  {r['note']}")


def add_ratios(rows):
    """Ratio to LAPACK banded (equality rows) or to gapjax proxqp sparse (corridor rows)."""
    for r in rows:
        base_method = (
            "LAPACK solve_banded" if r["problem"] == "eq" else "gapjax.qp proxqp proxsuite hermite"
        )
        base = next(
            b["median_ms"]
            for b in rows
            if b["n_segments"] == r["n_segments"]
            and b["problem"] == r["problem"]
            and b["method"] == base_method
        )
        r["ratio"] = r["median_ms"] / base


def goal_checks(rows) -> dict:
    """The issue's goals, from the rows of this run (None where a size was not run)."""

    def ms(n_seg, problem, method):
        key = (n_seg, problem, method)
        found = [r for r in rows if (r["n_segments"], r["problem"], r["method"]) == key]
        return found[0]["median_ms"] if found else None

    corridor = ms(50, "corridor", "gapjax.qp proxqp proxsuite hermite")
    warm = ms(50, "corridor", "gapjax.qp WarmQP re-solve hermite")
    single = ms(200, "eq", "gapjax banded jit")
    batched = ms(200, "eq", "gapjax banded vmap x1000 (per traj)")
    lapack = ms(200, "eq", "LAPACK solve_banded")

    def within(value, limit):
        return None if value is None or limit is None else bool(value <= limit)

    return {
        "corridor_N50_le_2ms": within(corridor, 2.0),
        "warm_resolve_N50_le_1ms": within(warm, 1.0),
        "banded_single_N200_within_3x_lapack": within(
            single, None if lapack is None else 3 * lapack
        ),
        "banded_batched_N200_within_3x_lapack": within(
            batched, None if lapack is None else 3 * lapack
        ),
        "banded_single_N200_over_lapack": None if None in (single, lapack) else single / lapack,
    }


def city_goals(city: dict) -> dict:
    """Issue 15's goals on the city part: every QP converges, median QP time <= 5 ms."""
    summary = city["summary"]
    if summary is None:
        return {"city_all_converged": None, "city_median_le_5ms": None}
    return {
        "city_all_converged": summary["converged"] == summary["queries"],
        "city_median_le_5ms": summary["median_gapjax_ms"] <= 5.0,
    }


BOSTON = pathlib.Path(__file__).resolve().parents[1] / "tests/data/movingai/single/Boston_0_256.map"


def _objective(problem: qp.QPProblem, x) -> float:
    return float(0.5 * x @ (problem.P @ x) + problem.q @ x)


def _feasible(problem: qp.QPProblem, x, tol: float = 1e-6) -> bool:
    rows, low, up = qp._inequality_rows(problem)  # noqa: SLF001 (the solver's own rows)
    values = rows @ x
    return bool(np.all(values >= low - tol) and np.all(values <= up + tol))


def city_part(quick: bool) -> dict:
    """The corridor QPs of long city-map queries (module docstring)."""
    from gapjax.app.queries import solve_queries
    from gapjax.episode import PipelineConfig, fit_waypoints
    from gapjax.local import RobotConfig
    from gapjax.maps import load_map, load_scen
    from gapjax.trajectory import fit

    grid = load_map(BOSTON)
    scen = load_scen(BOSTON.with_suffix(".map.scen"), grid.shape)
    longest = np.argsort(scen.optimal)[::-1][: 1 if quick else 12]
    paths, _ = solve_queries(grid.occupied, scen.start_xy[longest], scen.goal_xy[longest])
    recorded = []
    solve = fit.solve_qp

    def recording(problem, config):
        result = solve(problem, config)
        recorded.append((problem, result))
        return result

    fit.solve_qp = recording
    rows = []
    try:
        for k in range(len(longest)):
            count = int(paths.pruned.count[k])
            waypoints = np.asarray(paths.pruned.waypoints_ij[k])[:count]
            recorded.clear()
            fitted = fit_waypoints(grid, waypoints, PipelineConfig(robot=RobotConfig(radius_m=0.0)))
            ((problem, result),) = recorded
            row = {
                "query": int(longest[k]),
                "optimal": float(scen.optimal[longest[k]]),
                "waypoints": count,
                "variables": int(problem.q.shape[0]),
                "status": int(fitted.status),
                "message": fitted.message,
                "iterations": int(result.iterations),
                "gapjax_ms": fitted.qp_time_s * 1e3,
            }
            objectives = {"gapjax": _objective(problem, result.x) if result.status == 0 else None}
            for solver in PEERS:
                start = time.perf_counter()
                solution = qpsolvers.solve_problem(qp.to_qpsolvers(problem), solver=solver)
                row[f"{solver}_ms"] = (time.perf_counter() - start) * 1e3
                ok = solution.found and solution.x is not None and _feasible(problem, solution.x)
                objectives[solver] = _objective(problem, solution.x) if ok else None
            best = min(v for v in objectives.values() if v is not None)
            scale = max(abs(best), 1e-300)
            for name, value in objectives.items():
                row[f"{name}_excess"] = None if value is None else (value - best) / scale
            rows.append(row)
    finally:
        fit.solve_qp = solve
    converged = sum(r["status"] == 0 for r in rows)
    summary = {
        "queries": len(rows),
        "converged": converged,
        "median_gapjax_ms": statistics.median(r["gapjax_ms"] for r in rows),
        **{f"median_{s}_ms": statistics.median(r[f"{s}_ms"] for r in rows) for s in PEERS},
    }
    return {"rows": rows, "summary": summary}


def main(argv=None):
    parser = script_parser(__doc__, ROOT / "sweeps" / "results", quick="smoke size (< 30 s)")
    parser.add_argument("--sizes", default="10,50,200", help="segment counts")
    parser.add_argument("--batch", type=int, default=1000, help="vmap batch size")
    parser.add_argument("--repeats", type=int, default=21)
    parser.add_argument("--margin", type=float, default=0.1, help="box margin [m]")
    parser.add_argument("--no-city", action="store_true", help="skip the city-map part")
    args = parser.parse_args(argv)
    jax.config.update("jax_enable_x64", True)
    sizes = [10] if args.quick else [int(s) for s in args.sizes.split(",")]
    batch, repeats = (20, 3) if args.quick else (args.batch, args.repeats)
    rows, compile_s = [], {}
    for n_seg in sizes:
        waypoints = make_waypoints(n_seg, n_seg)
        durations = np.asarray(tj.allocate_times(jnp.asarray(waypoints), tj.TrajectoryConfig()))
        rows += bench_equality(n_seg, waypoints, durations, batch, repeats, compile_s)
        rows += bench_corridor(n_seg, waypoints, durations, args.margin, repeats)
    add_ratios(rows)
    print_table(rows)
    print("compile / first call [s]:", {k: round(v, 3) for k, v in compile_s.items()})
    city = {"rows": [], "summary": None} if args.no_city else city_part(args.quick)
    print("goals:", goal_checks(rows) | city_goals(city))
    print("city map (Boston_0_256, longest queries):", json.dumps(city["summary"]))
    for r in city["rows"]:
        print(
            f"  q{r['query']:<5} {r['variables']:4d} vars  status {r['status']}  "
            f"{r['iterations']:4d} it  gapjax {r['gapjax_ms']:7.1f} ms  "
            + "  ".join(f"{s} {r[f'{s}_ms']:6.1f} ms" for s in PEERS)
        )
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    payload = {
        "machine": machine(),
        "sizes": sizes,
        "batch": batch,
        "repeats": repeats,
        "margin_m": args.margin,
        "float64": True,
        "compile_s": compile_s,
        "rows": rows,
        "goals": goal_checks(rows) | city_goals(city),
        "city": city,
    }
    (out / "bench_qp.json").write_text(json.dumps(payload, indent=2))
    return payload


if __name__ == "__main__":
    main()
