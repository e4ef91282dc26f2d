"""The corridor QP's objective and solve (issue 15): chord tracking and row generation.

For each query's pruned waypoints, the quintic trajectory (`gapjax.episode.fit_waypoints`,
the command line's trajectory stage) is fitted with ``TrajectoryConfig.tracking_time_s`` in
``TAUS`` (None: Eq 19's squared jerk alone), with and without row generation
(``qp_row_generation``), each query's variants back to back.
Measured per fit: status, QP time (``qp_time_s``: the solver, all rounds), peak curvature
[1/m], peak speed over ``v_max``, minimum clearance (cells, radius subtracted), the
squared-jerk integral, and the largest distance [cells] of the trajectory's samples from the
pruned polyline.

Query sets:
* ``choice``: the ``--city`` longest queries of MovingAI's Boston_0_256 scen (1 m cells, point
  robot: the issue's city queries); the default ``tracking_time_s`` is chosen here.
* ``report_*``: never used for a choice: the next ``--city`` longest Boston queries, the
  ``--mapf`` longest queries of Berlin_1_256 and den312d (point robot), generated narrow-gap
  scenarios of seed 3 (robot radius 0.25 m) and the paper scenarios 1-4.

Rule (`gapjax.sweep.rules.tracking_time_choice`): the default is the largest
``tracking_time_s`` (the closest to Eq 19) for which, with or without row generation, every
QP of the choice set converges and the median QP time is <= 5 ms (issue 15's goal), with
the faster of the two row modes.
Writes ``sweeps/results/trajectory_study.json``.

Usage: python sweeps/trajectory_study.py [--city N] [--mapf N] [--generated N] [--out DIR]
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import statistics

import jax
import numpy as np

from gapjax.app.queries import solve_queries
from gapjax.episode import PipelineConfig, fit_waypoints, plan_global
from gapjax.local import RobotConfig
from gapjax.maps import cell_to_world, load_map, load_scen, make_grid, paper_scenario
from gapjax.maps.generators import narrow_gap_scenarios
from gapjax.sweep.rules import tracking_time_choice
from gapjax.testing import bpoly
from gapjax.testing.bench import machine, script_parser
from gapjax.trajectory import jerk_cost

ROOT = pathlib.Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "movingai"
TAUS = (None, 8.0, 4.0, 2.0, 1.0)
POINT = RobotConfig(radius_m=0.0)
ROBOT = RobotConfig(radius_m=0.25)


def _variants() -> dict:
    """{name: (tracking_time_s, row generation)}: every tau with and without row generation."""
    out = {}
    for tau in TAUS:
        out[f"tau_{tau}"] = (tau, True)
        out[f"tau_{tau}_all_rows"] = (tau, False)
    return out


def _scen_waypoints(path: pathlib.Path, scen_path: pathlib.Path, ranks: slice):
    """[(grid, waypoints_ij, robot)] of the scen queries ranked ``ranks`` by optimal length."""
    grid = load_map(path)
    scen = load_scen(scen_path, grid.shape)
    chosen = np.argsort(scen.optimal)[::-1][ranks]
    paths, _ = solve_queries(grid.occupied, scen.start_xy[chosen], scen.goal_xy[chosen])
    grid = make_grid(grid.occupied, 1.0)
    out = []
    for k in range(len(chosen)):
        count = int(paths.pruned.count[k])
        if int(paths.search.status[k]) == 0 and count >= 2:
            out.append((grid, np.asarray(paths.pruned.waypoints_ij[k])[:count], POINT))
    return out


def _planned_waypoints(scenarios):
    """[(grid, waypoints_ij, robot)] from the default gap pipeline (robot radius 0.25 m)."""
    out = []
    for grid, start, goal in scenarios:
        plan = plan_global(grid, start, goal, PipelineConfig(robot=ROBOT))
        if int(plan.path.search.status) == 0 and len(plan.waypoints_ij()) >= 2:
            out.append((grid, plan.waypoints_ij(), ROBOT))
    return out


def query_sets(city: int, mapf: int, generated: int) -> dict:
    boston = DATA / "single" / "Boston_0_256.map"
    sets = {
        "choice": _scen_waypoints(boston, boston.with_suffix(".map.scen"), slice(0, city)),
        "report_boston": _scen_waypoints(
            boston, boston.with_suffix(".map.scen"), slice(city, 2 * city)
        ),
    }
    for name in ("Berlin_1_256", "den312d"):
        mapf_dir = DATA / "mapf"
        sets[f"report_{name}"] = _scen_waypoints(
            mapf_dir / f"{name}.map", mapf_dir / f"{name}-random-1.scen", slice(0, mapf)
        )
    narrow = narrow_gap_scenarios(3, generated)
    sets["report_generated_seed3"] = _planned_waypoints(
        [(s.grid, np.asarray(s.start_ij), np.asarray(s.goal_ij)) for s in narrow]
    )
    paper = [paper_scenario(n) for n in (1, 2, 3, 4)]
    sets["report_paper"] = _planned_waypoints(
        [(s.grid, np.asarray(s.start_ij), np.asarray(s.goal_ij)) for s in paper]
    )
    return sets


def _deviation_cells(grid, traj, waypoints_ij) -> float:
    """Largest distance [cells] of the trajectory's samples (32 per piece) from the pruned
    polyline (numpy: shapes vary per query)."""
    polyline = np.asarray(cell_to_world(grid, np.asarray(waypoints_ij, dtype=float)))
    curve = bpoly(traj)
    positions = curve(np.linspace(curve.x[0], curve.x[-1], 32 * (len(curve.x) - 1)))
    start, along = polyline[:-1], np.diff(polyline, axis=0)
    rel = positions[:, None, :] - start[None]
    frac = np.clip(np.sum(rel * along, -1) / np.maximum(np.sum(along**2, -1), 1e-30), 0, 1)
    gaps = rel - frac[..., None] * along[None]
    return float(np.sqrt(np.min(np.sum(gaps**2, -1), axis=1)).max()) / float(grid.resolution)


def measure(grid, waypoints_ij, robot, tau, row_generation) -> dict:
    base = PipelineConfig(robot=robot).trajectory_config()
    trajectory = dataclasses.replace(base, tracking_time_s=tau, qp_row_generation=row_generation)
    config = PipelineConfig(robot=robot, trajectory=trajectory)
    result = fit_waypoints(grid, waypoints_ij, config)
    row = {"status": int(result.status), "qp_ms": result.qp_time_s * 1e3}
    if result.status == 0:
        row.update(
            max_curvature=result.max_curvature,
            speed_over_vmax=result.max_speed / trajectory.v_max,
            min_clearance=result.min_clearance,
            jerk=float(jerk_cost(result.trajectory)),
            deviation_cells=_deviation_cells(grid, result.trajectory, waypoints_ij),
        )
    return row


def summarize(rows: list) -> dict:
    ok = [r for r in rows if r["status"] == 0]

    def median(key):
        values = [r[key] for r in ok]
        return statistics.median(values) if values else None

    qp = [r["qp_ms"] for r in rows]
    return {
        "queries": len(rows),
        "converged": len(ok),
        "median_qp_ms": statistics.median(qp) if qp else None,
        "p90_qp_ms": float(np.percentile(qp, 90)) if qp else None,
        "max_qp_ms": max(qp) if qp else None,
        "median_max_curvature": median("max_curvature"),
        "median_speed_over_vmax": median("speed_over_vmax"),
        "median_deviation_cells": median("deviation_cells"),
        "max_deviation_cells": max((r["deviation_cells"] for r in ok), default=None),
        "min_clearance": min((r["min_clearance"] for r in ok), default=None),
        "median_jerk": median("jerk"),
    }


def main(argv=None) -> dict:
    parser = script_parser(__doc__, ROOT / "sweeps" / "results")
    parser.add_argument("--city", type=int, default=30, help="Boston queries per set")
    parser.add_argument("--mapf", type=int, default=20, help="queries per MAPF map")
    parser.add_argument("--generated", type=int, default=50, help="narrow-gap scenarios")
    args = parser.parse_args(argv)
    jax.config.update("jax_enable_x64", True)
    sets = query_sets(args.city, args.mapf, args.generated)
    results = {"machine": machine(), "args": vars(args) | {"out": str(args.out)}, "sets": {}}
    variants = _variants()
    for name, queries in sets.items():  # the choice set comes first
        rows = {v: [] for v in variants}
        for query in queries:  # interleaved: each query's variants back to back
            for v, setting in variants.items():
                rows[v].append(measure(*query, *setting))
        summaries = {v: summarize(r) for v, r in rows.items()}
        results["sets"][name] = {"summaries": summaries, "rows": rows}
        if name == "choice":
            tau, generation = tracking_time_choice(summaries, TAUS)
            results["default_tracking_time_s"] = tau
            results["default_row_generation"] = generation
        for v, s in summaries.items():
            shown = {k: round(x, 3) if isinstance(x, float) else x for k, x in s.items()}
            print(name, v, json.dumps(shown), flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "trajectory_study.json"
    path.write_text(json.dumps(results, indent=1, default=lambda x: None if x != x else x))
    chosen = (results["default_tracking_time_s"], results["default_row_generation"])
    print("default (tracking_time_s, row generation):", chosen, "->", path)
    return results


if __name__ == "__main__":
    main()
