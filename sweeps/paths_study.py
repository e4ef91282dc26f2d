"""Pruned paths and trajectories of each global-half reading (issue 15, "Measure and decide").

For every query, each reading's global half (`gapjax.episode.plan_global`: search, pruning,
quintic trajectory) on the robot-inflated grid, the pruned segments keeping the robot radius
(`PruneConfig.keep_clearance`). The readings (`READINGS`): "conventional" (classical A*,
line of sight), "gap_sight" (gap A*, line of sight), and gap A* (``gap_*``) or classical A*
(``classical_*``) with gap-point pruning: gap cells or gap middles as the candidates, the
farthest-in-sight or the paper's neighbour walk, with or without the final smoothing pass
(`gapjax.path.PruneConfig`). "gap" is the gap pipeline with the default `PruneConfig()`
(gap cells, farthest walk, smoothing: chosen on the choice set).
Measured: pruned length [cells], turning points (`gapjax.path.turning_points`: heading
changes above 10 degrees), the pruned polyline's minimum clearance over its whole length
(`gapjax.maps.clearance`, cells, robot radius subtracted), the trajectory's status,
duration [s], peak curvature [1/m] and minimum clearance.

Query sets (robot radius 0.25 m): generated narrow-gap scenarios (`narrow_gap_scenarios`,
30 x 30 cells at 1/3 m) of ``--seed`` (``--choice-count`` of them: the set the pruning
default was chosen on) and of ``--seed + 1`` (``--count``: the report set, never used for a
choice), the reconstructed paper scenarios 1-4, and ``--movingai`` queries of den312d and
Berlin_1_256 (evenly spaced rows of their scen files, 1 m per cell) and ``--movingai`` test
maps of each shared MPD gap file (`mpd_queries`).

Summaries per set: per reading the median pruned length, turning points and clearance, the
count of found paths whose polyline comes within the robot radius of an obstacle (clearance
<= 0), trajectory failures; and each reading against "conventional" on the queries both
solve: the share with no more turning points, the median and worst length ratio. Writes
``sweeps/results/paths_study.json``.

Each (set, pipeline) runs in a child process, two at a time (one process compiling every
pipeline's programs for every map ran out of memory maps in XLA's LLVM).

Usage: python sweeps/paths_study.py [--count N] [--choice-count N] [--seed S] [--movingai N]
  [--readings NAME,...] [--quick] [--out DIR]
"""

from __future__ import annotations

import argparse
import concurrent.futures
import dataclasses
import json
import math
import pathlib
import statistics
import subprocess
import sys

import jax
import numpy as np

from gapjax.episode import PipelineConfig, plan_global
from gapjax.local import RobotConfig
from gapjax.maps import load_map, load_scen, make_grid, paper_scenario
from gapjax.maps.clearance import DEFAULT_CAP_CELLS, pieces_bound, polyline_clearance
from gapjax.maps.generators import narrow_gap_scenarios
from gapjax.path import PruneConfig
from gapjax.testing.bench import machine, script_parser, write_report

ROOT = pathlib.Path(__file__).resolve().parents[1]
MAPF = ROOT / "tests" / "data" / "movingai" / "mapf"
MPD = ROOT / "tests" / "data" / "mpd"
ROBOT = RobotConfig(radius_m=0.25)
READINGS = {  # name: (pipeline, pruning settings)
    "conventional": ("conventional", PruneConfig()),
    "gap": ("gap", PruneConfig()),
    "gap_sight": ("no_gap_pruning", PruneConfig()),
    "gap_cells": ("gap", PruneConfig(gap_points="cells", smooth=False)),
    "gap_middle": ("gap", PruneConfig(gap_points="middle", smooth=False)),
    "gap_middle_smooth": ("gap", PruneConfig(gap_points="middle", smooth=True)),
    "gap_middle_neighbours": ("gap", PruneConfig(gap_points="middle", walk="neighbours")),
    "classical_cells_smooth": ("no_gap_search", PruneConfig(gap_points="cells", smooth=True)),
    "classical_middle_smooth": ("no_gap_search", PruneConfig(gap_points="middle", smooth=True)),
}


def query_sets(sizes: tuple[int, int, int, int], only: str | None = None) -> dict:
    """{set name: [(grid, start_ij, goal_ij), ...]} for ``sizes`` = (count, choice count,
    seed, MovingAI queries per map) (``only``: just that set)."""
    count, choice_count, seed, movingai = sizes
    sets = {}
    for name, n, s in (
        (f"choice_seed{seed}", choice_count, seed),
        (f"report_seed{seed + 1}", count, seed + 1),
    ):
        if only in (None, name):
            sets[name] = [
                (x.grid, np.asarray(x.start_ij), np.asarray(x.goal_ij))
                for x in narrow_gap_scenarios(s, n)
            ]
    if only in (None, "paper"):
        sets["paper"] = []
        for n in (1, 2, 3, 4):
            s = paper_scenario(n)
            sets["paper"].append((s.grid, np.asarray(s.start_ij), np.asarray(s.goal_ij)))
    if movingai and only in (None, "movingai"):
        real = []
        for name in ("den312d", "Berlin_1_256"):
            grid = load_map(MAPF / f"{name}.map")
            scen = load_scen(MAPF / f"{name}-random-1.scen", grid.shape)
            for k in np.linspace(0, len(scen.optimal) - 1, movingai).astype(int):
                ends = (scen.start_xy[k][::-1], scen.goal_xy[k][::-1])  # (row, col)
                real.append((make_grid(grid.occupied, 1.0), *ends))
        sets["movingai"] = real
    if movingai and only in (None, "mpd"):
        sets["mpd"] = mpd_queries(movingai)
    return sets


def mpd_queries(per_file: int) -> list:
    """The first ``per_file`` test maps of each shared MPD gap file (1/3 m cells, like the
    generated scenarios), from the cell farthest from the dataset's goal (among those with
    room for the robot) to the goal."""
    from gapjax.maps import inflate, load_mpd

    out = []
    for path in sorted(MPD.glob("*.npz")):
        maps = load_mpd(path, "test")
        for k in range(min(per_file, len(maps.occupied))):
            grid = make_grid(maps.occupied[k], 1.0 / 3.0)
            room = ~np.asarray(inflate(grid.occupied, ROBOT.radius_m / float(grid.resolution)))
            reach = np.where(room & np.isfinite(maps.distance[k]), maps.distance[k], -1.0)
            start = np.unravel_index(int(np.argmax(reach)), reach.shape)
            out.append((grid, np.asarray(start), np.asarray(maps.goal_ij[k])))
    return out


def _free_for_robot(grid, cell_ij) -> bool:
    from gapjax.maps import inflate

    inflated = np.asarray(inflate(grid.occupied, ROBOT.radius_m / float(grid.resolution)))
    return not inflated[tuple(int(v) for v in cell_ij)]


def measure(grid, start_ij, goal_ij, reading: str) -> dict:
    """One query's row for one reading."""
    if not (_free_for_robot(grid, start_ij) and _free_for_robot(grid, goal_ij)):
        return {"status": "NO_ROOM"}
    pipeline, prune = READINGS[reading]
    plan = plan_global(grid, start_ij, goal_ij, PipelineConfig(pipeline, robot=ROBOT, prune=prune))
    path = plan.path
    if int(path.search.status) != 0:
        return {"status": "NO_PATH"}
    count = int(path.pruned.count)
    radius = ROBOT.radius_m / float(grid.resolution)
    length = float(path.pruned.length)
    pieces = pieces_bound([length], [count])
    cap = math.ceil(radius) + DEFAULT_CAP_CELLS
    clearance = float(
        polyline_clearance(grid.occupied, path.pruned.waypoints_ij, count, pieces, cap)
    )
    row = {
        "status": "OK",
        "grid_length": float(path.search.length),
        "pruned_length": length,
        "turning_points": int(path.turning_points),
        "pruned_clearance": clearance - radius,
    }
    traj = plan.trajectory
    if traj is not None:
        row.update(
            traj_status=int(traj.status),
            traj_duration=float(traj.duration),
            traj_max_curvature=float(traj.max_curvature),
            traj_min_clearance=float(traj.min_clearance),
        )
    return row


def summarize(rows: dict) -> dict:
    """Per-reading medians and counts, and each reading against conventional."""
    out = {}
    for pipeline, per_query in rows.items():
        ok = [r for r in per_query if r["status"] == "OK"]
        fitted = [r for r in ok if r.get("traj_status") == 0]

        def median(key, group=ok):
            values = [r[key] for r in group]
            return statistics.median(values) if values else None

        out[pipeline] = {
            "found": len(ok),
            "queries": len(per_query),
            "median_pruned_length": median("pruned_length"),
            "median_turning_points": median("turning_points"),
            "median_pruned_clearance": median("pruned_clearance"),
            "min_pruned_clearance": min((r["pruned_clearance"] for r in ok), default=None),
            "within_radius": sum(r["pruned_clearance"] <= 0 for r in ok),
            "trajectory_failures": len(ok) - len(fitted),
            "median_traj_duration": median("traj_duration", fitted),
            "median_traj_max_curvature": median("traj_max_curvature", fitted),
            "traj_within_radius": sum(r["traj_min_clearance"] <= 0 for r in fitted),
        }
        out[pipeline]["vs_conventional"] = versus(per_query, rows["conventional"])
    return out


def versus(reading_rows: list, conventional_rows: list) -> dict:
    """A reading against "conventional" on the queries both solve."""
    pairs = [
        (g, c)
        for g, c in zip(reading_rows, conventional_rows, strict=True)
        if g["status"] == c["status"] == "OK"
    ]
    ratios = [g["pruned_length"] / c["pruned_length"] for g, c in pairs if c["pruned_length"] > 0]
    return {
        "pairs": len(pairs),
        "share_no_more_turns": (
            sum(g["turning_points"] <= c["turning_points"] for g, c in pairs) / len(pairs)
            if pairs
            else None
        ),
        "median_length_ratio": statistics.median(ratios) if ratios else None,
        "max_length_ratio": max(ratios, default=None),
    }


def child_rows(set_name: str, reading: str, sizes: tuple[int, int, int, int]) -> list:
    """The rows of one (set, reading) (run in a child process)."""
    queries = query_sets(sizes, only=set_name)[set_name]
    return [measure(*q, reading) for q in queries]


def _run_child(set_name: str, reading: str, sizes: tuple[int, int, int, int]) -> list:
    count, choice_count, seed, movingai = sizes
    command = [sys.executable, __file__, "--child", set_name, reading, "--count", str(count)]
    command += ["--choice-count", str(choice_count), "--seed", str(seed)]
    command += ["--movingai", str(movingai)]
    done = subprocess.run(command, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.splitlines()[-1])


def main(argv=None) -> dict:
    parser = script_parser(__doc__, ROOT / "sweeps" / "results", quick="smoke size")
    parser.add_argument("--count", type=int, default=200, help="report-set scenarios")
    parser.add_argument("--choice-count", type=int, default=100, help="choice-set scenarios")
    parser.add_argument("--seed", type=int, default=2)
    parser.add_argument("--movingai", type=int, default=24, help="queries per MovingAI map")
    parser.add_argument("--child", nargs=2, metavar=("SET", "PIPELINE"), help=argparse.SUPPRESS)
    parser.add_argument(
        "--readings",
        help="comma-separated subset of READINGS (conventional is always run); writes "
        "paths_study_<readings>.json",
    )
    args = parser.parse_args(argv)
    jax.config.update("jax_enable_x64", True)
    readings = list(READINGS)
    if args.readings:
        wanted = ["conventional"] + [r for r in args.readings.split(",") if r != "conventional"]
        unknown = sorted(set(wanted) - set(READINGS))
        if unknown:
            parser.error(f"unknown readings {unknown}; choose from {list(READINGS)}")
        readings = wanted
    if args.quick:
        sizes = (3, 2, args.seed, 1)
    else:
        sizes = (args.count, args.choice_count, args.seed, args.movingai)
    if args.child:
        print(json.dumps(child_rows(*args.child, sizes)))
        return {}
    report = {"machine": machine(), "quick": args.quick, "robot_radius_m": ROBOT.radius_m}
    report["readings"] = {k: [READINGS[k][0], dataclasses.asdict(READINGS[k][1])] for k in readings}
    names = [f"choice_seed{args.seed}", f"report_seed{args.seed + 1}", "paper"]
    names += ["movingai", "mpd"] if sizes[3] else []
    jobs = [(name, reading) for name in names for reading in readings]
    with concurrent.futures.ThreadPoolExecutor(2) as pool:
        results = list(pool.map(lambda job: _run_child(*job, sizes), jobs))
    rows = dict(zip(jobs, results, strict=True))
    report["sets"] = {}
    for name in names:
        per_pipeline = {p: rows[(name, p)] for p in readings}
        report["sets"][name] = {"summary": summarize(per_pipeline), "rows": per_pipeline}
        print(name, json.dumps(report["sets"][name]["summary"], indent=1))
    stem = "paths_study" + ("" if not args.readings else "_" + "_".join(readings[1:]))
    write_report(report, args.out, f"{stem}_quick.json" if args.quick else f"{stem}.json")
    return report


if __name__ == "__main__":
    main()
