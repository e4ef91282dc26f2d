"""The corridor pieces' duration floor (`TrajectoryConfig.min_piece_s`) and the QP's retry
(`TrajectoryConfig.retry_eps_abs`), on fine and coarse real maps.

For each query, the pipeline's pruned waypoints (`gapjax.episode.plan_global`, robot radius
0.25 m) are fitted (`gapjax.trajectory.fit_trajectory`) in five variants, back to back:
``none`` (no floor, no retry), ``retry`` (no floor, the retry at 1e-7), and floors of 0.05,
0.1 and 0.2 s without the retry. Measured per fit: status, QP time, minimum clearance [m,
radius subtracted], peak curvature [1/m], duration [s] and the Hausdorff distance [m] of the
trajectory's samples to those of ``none`` (0: the same trajectory).

Query sets: ``choice`` (the floor was chosen on it): 6 ROS depot queries (0.05 m cells) and
4 Boston_0_256, 4 maze-32-32-2 queries (1 m cells), random free pairs of seed 1, and 24
generated narrow-gap scenarios of seed 11; ``report`` (never used for the choice): TenByTen,
6 depot queries of seed 2, 4 each of den520d, warehouse-10-20-10-2-1 and 64room_005, 3 of
Berlin_1_256 (seed 2), and 24 generated scenarios of seed 12. Both pipelines, gap and
conventional, for every query. Maps from ``tests/data``.

Writes ``sweeps/results/corridor_floor_study.json``.

Usage: python sweeps/corridor_floor_study.py [--sets choice,report] [--out DIR]
"""

from __future__ import annotations

import pathlib
import statistics
import time

import numpy as np
from scipy import ndimage

from gapjax.episode import PipelineConfig, plan_global
from gapjax.local import RobotConfig
from gapjax.maps import cell_to_world, load_map
from gapjax.maps.generators import narrow_gap_scenarios
from gapjax.testing.bench import machine, script_parser, write_report
from gapjax.trajectory import TrajectoryConfig, evaluate, fit_trajectory

ROOT = pathlib.Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"
RADIUS_M = 0.25
VARIANTS = {
    "none": TrajectoryConfig(min_piece_s=0.0, retry_eps_abs=None),
    "retry": TrajectoryConfig(min_piece_s=0.0),
    "floor_0.05": TrajectoryConfig(min_piece_s=0.05, retry_eps_abs=None),
    "floor_0.1": TrajectoryConfig(min_piece_s=0.1, retry_eps_abs=None),
    "floor_0.2": TrajectoryConfig(min_piece_s=0.2, retry_eps_abs=None),
}
SETS = {  # (map, queries, seed); "generated": narrow-gap scenarios of that seed
    "choice": [
        ("ros/depot.yaml", 6, 1),
        ("movingai/single/Boston_0_256.map", 4, 1),
        ("movingai/mapf/maze-32-32-2.map", 4, 1),
        ("generated", 24, 11),
    ],
    "report": [
        ("ros/TenByTen.yaml", 4, 2),
        ("ros/depot.yaml", 6, 2),
        ("movingai/mapf/den520d.map", 4, 2),
        ("movingai/mapf/warehouse-10-20-10-2-1.map", 4, 2),
        ("movingai/mapf/Berlin_1_256.map", 3, 2),
        ("movingai/single/64room_005.map", 4, 2),
        ("generated", 24, 12),
    ],
}


def free_pairs(grid, count: int, seed: int, margin_m: float = 0.3, apart_m: float = 5.0):
    """``count`` (start, goal) cells drawn in the largest region with ``margin_m`` of
    clearance, at least ``apart_m`` apart."""
    free = ~np.asarray(grid.occupied)
    res = float(grid.resolution)
    labels, _ = ndimage.label(ndimage.distance_transform_edt(free) * res > margin_m)
    largest = np.argmax(np.bincount(labels.ravel())[1:]) + 1
    cells = np.argwhere(labels == largest)
    rng = np.random.default_rng(seed)
    pairs = []
    while len(pairs) < count:
        a, b = cells[rng.integers(len(cells), size=2)]
        if np.linalg.norm(a - b) * res > apart_m:
            pairs.append((a, b))
    return pairs


def _samples(result, count: int = 1500) -> np.ndarray:
    times = np.linspace(0.0, result.duration, count)
    return np.asarray(evaluate(result.trajectory, times)[0], float)


def _hausdorff(a: np.ndarray, b: np.ndarray) -> float:
    apart = np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(-1))
    return float(max(apart.min(1).max(), apart.min(0).max()))


def fit_row(grid, start, goal, pipeline: str, label: str) -> dict | None:
    """Every variant's fit of one query's waypoints (None: no path)."""
    plan = plan_global(grid, start, goal, PipelineConfig(pipeline, robot=RobotConfig()))
    if int(plan.path.search.status) != 0 or plan.trajectory is None:
        return None
    waypoints = np.asarray(cell_to_world(grid, plan.waypoints_ij().astype(float)))
    fits = {}
    for name, config in VARIANTS.items():
        t0 = time.perf_counter()
        fits[name] = (fit_trajectory(waypoints, config, grid, RADIUS_M), time.perf_counter() - t0)
    base = _samples(fits["none"][0])
    row = {"query": label, "pipeline": pipeline}
    for name, (result, seconds) in fits.items():
        row[name] = {
            "status": int(result.status),
            "qp_s": result.qp_time_s,
            "fit_s": seconds,
            "min_clearance_m": result.min_clearance * 1.0,
            "max_curvature": result.max_curvature,
            "duration_s": result.duration,
            "hausdorff_to_none_m": _hausdorff(base, _samples(result)),
        }
    return row


def run_set(name: str) -> list[dict]:
    rows = []
    for source, count, seed in SETS[name]:
        if source == "generated":
            for k, s in enumerate(narrow_gap_scenarios(seed, count)):
                for pipeline in ("gap", "conventional"):
                    row = fit_row(s.grid, s.start_ij, s.goal_ij, pipeline, f"generated-{seed}-{k}")
                    rows += [row] if row else []
            continue
        grid = load_map(DATA / source)
        for k, (a, b) in enumerate(free_pairs(grid, count, seed)):
            for pipeline in ("gap", "conventional"):
                row = fit_row(grid, a, b, pipeline, f"{source}-{seed}-{k}")
                rows += [row] if row else []
        print(name, source, len(rows), "fits", flush=True)
    return rows


def summary(rows: list[dict]) -> dict:
    """Per variant: converged fits, QP times, the worst clearance and curvature of the
    converged ones, fits that differ from ``none`` (> 1 mm), and durations against it."""
    out = {}
    for name in VARIANTS:
        fits = [r[name] for r in rows]
        ok = [f for f in fits if f["status"] == 0]
        base = [r["none"]["duration_s"] for r in rows]
        ratios = [f["duration_s"] / b for f, b in zip(fits, base, strict=True)]
        out[name] = {
            "fits": len(fits),
            "converged": len(ok),
            "qp_s_median": statistics.median(f["qp_s"] for f in fits),
            "qp_s_max": max(f["qp_s"] for f in fits),
            "min_clearance_m": min(f["min_clearance_m"] for f in ok),
            "max_curvature_median": statistics.median(f["max_curvature"] for f in ok),
            "max_curvature_max": max(f["max_curvature"] for f in ok),
            "changed_fits": sum(f["hausdorff_to_none_m"] > 1e-3 for f in fits),
            "changed_queries": sorted(
                {r["query"] for r in rows if r[name]["hausdorff_to_none_m"] > 1e-3}
            ),
            "duration_ratio_max": max(ratios),
        }
    return out


def main(argv=None) -> dict:
    parser = script_parser(__doc__, ROOT / "sweeps" / "results")
    parser.add_argument("--sets", default="choice,report")
    args = parser.parse_args(argv)
    report = {"machine": machine(), "radius_m": RADIUS_M, "sets": {}}
    for name in args.sets.split(","):
        rows = run_set(name)
        report["sets"][name] = {"summary": summary(rows), "rows": rows}
        for variant, s in report["sets"][name]["summary"].items():
            print(name, variant, {k: v for k, v in s.items() if k != "changed_queries"})
    write_report(report, args.out, "corridor_floor_study.json")
    return report


if __name__ == "__main__":
    main()
