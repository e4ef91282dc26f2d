"""Closed-loop episodes on real maps, as ``gapjax run`` runs them (issue 14: "try it as a user
would").

Maps: MovingAI's room-32-32-4, maze-32-32-2, random-32-32-20, random-64-64-10 and den312d at
their full size and 1 m per cell (`gapjax.maps.load_map`); ``--queries`` rows of each map's
scen file, evenly spaced over its rows (so short and long queries), whose start and goal leave
room for the robot (``--radius``, default 0.25 m). ``depot`` (in ``--maps``; the default set,
that of ``sweeps/results/closed_loop_maps.json``, has it) is the ROS depot map (0.05 m cells)
with ``--depot-queries`` random pairs of its largest region with 0.3 m of
clearance, at least 5 m apart (seed 1). Every query runs the "gap" and the "conventional" pipeline
with the defaults of ``gapjax run`` (`gapjax.app.episode_run.episode_config`: 4,097 samples,
the step budget from the reference's length), float64, batched per map
(`gapjax.episode.run_in_batches`, which replans between chunks as ``gapjax run`` does).
``--field``, ``--clearance-scale`` and ``--search-clearance`` set
`EpisodeConfig.clearance_field`, `DWAConfig.clearance_scale` and
`EpisodeConfig.search_clearance` (for comparisons; unset, the library's defaults). Reported per
(map, pipeline): arrivals, statuses, median motion time over the arrivals, with a 95%
bootstrap interval of the arrival rate over every query; the rows carry each episode's
smallest clearance, recoveries started and replans. Writes
``sweeps/results/closed_loop_maps.json`` (``--name``).

Usage: python sweeps/closed_loop_maps.py [--queries N] [--maps A,B] [--radius R]
       [--depot-queries N] [--field F] [--clearance-scale S] [--search-clearance W]
       [--name NAME] [--out DIR]
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import statistics
import time

from gapjax.core.xla import NO_YNN_FUSION, add_xla_flag

add_xla_flag(NO_YNN_FUSION)  # before JAX starts its backend

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from scipy import ndimage  # noqa: E402

from gapjax.app.episode_run import episode_config, step_budget  # noqa: E402
from gapjax.core.status import status_name  # noqa: E402
from gapjax.episode import (  # noqa: E402
    pipeline_weights,
    prepare_episode,
    run_in_batches,
)
from gapjax.local import DWAConfig, RobotConfig  # noqa: E402
from gapjax.maps import inflate, load_map, load_scen  # noqa: E402
from gapjax.testing.bench import (  # noqa: E402
    bootstrap_interval,
    machine,
    script_parser,  # noqa: E402
    write_report,
)

ROOT = pathlib.Path(__file__).resolve().parents[1]
MAPS = ROOT / "tests" / "data" / "movingai" / "mapf"
DEPOT = ROOT / "tests" / "data" / "ros" / "depot.yaml"
NAMES = ("room-32-32-4", "maze-32-32-2", "random-32-32-20", "random-64-64-10", "den312d")
PIPELINES = ("gap", "conventional")


def keep_m(robot: RobotConfig) -> float:
    """The clearance the closed loop's global half keeps [m]: radius plus the DWA's margin."""
    return robot.radius_m + DWAConfig().margin_m


def depot_queries(count: int, robot: RobotConfig, margin_m: float = 0.3, apart_m: float = 5.0):
    """(grid, pairs): ``count`` random (start, goal) cells of the depot's largest region with
    ``margin_m`` of clearance, at least ``apart_m`` apart, free for the robot (seed 1)."""
    grid = load_map(DEPOT)
    res = float(grid.resolution)
    blocked = np.asarray(inflate(grid.occupied, keep_m(robot) / res))
    roomy = ndimage.distance_transform_edt(~np.asarray(grid.occupied)) * res > margin_m
    labels, _ = ndimage.label(roomy & ~blocked)
    largest = np.argmax(np.bincount(labels.ravel())[1:]) + 1
    cells = np.argwhere(labels == largest)
    rng = np.random.default_rng(1)
    pairs = []
    while len(pairs) < count:
        a, b = cells[rng.integers(len(cells), size=2)]
        if np.linalg.norm(a - b) * res > apart_m:
            pairs.append((tuple(int(v) for v in a), tuple(int(v) for v in b)))
    return grid, pairs


def queries(name: str, count: int, robot: RobotConfig):
    """(grid, [(start_ij, goal_ij)]): ``count`` scen rows spread evenly over the file, kept
    when both ends leave room for the robot."""
    grid = load_map(MAPS / f"{name}.map")
    scen = load_scen(MAPS / f"{name}-random-1.scen", grid.occupied.shape)
    blocked = np.asarray(inflate(grid.occupied, keep_m(robot) / float(grid.resolution)))
    rows = []
    for k in np.linspace(0, len(scen.start_xy) - 1, 4 * count).astype(int):
        start = (int(scen.start_xy[k, 1]), int(scen.start_xy[k, 0]))
        goal = (int(scen.goal_xy[k, 1]), int(scen.goal_xy[k, 0]))
        if not blocked[start] and not blocked[goal] and start != goal:
            rows.append((start, goal))
    picked = np.linspace(0, len(rows) - 1, min(count, len(rows))).astype(int)
    return grid, [rows[k] for k in picked]


def run_map(grid, pairs, pipeline: str, config) -> list[dict]:
    """Rows of one map's queries for one pipeline, in one batch of slots (with replans)."""
    prepared = [prepare_episode(grid, s, g, 0.0, pipeline, config) for s, g in pairs]
    longest = max(float(np.asarray(p.reference.arc_m)[-1]) for p in prepared)
    budget = dataclasses.replace(prepared[0].config, max_steps=step_budget(longest, config))
    prepared = [p._replace(config=budget) for p in prepared]
    weights = pipeline_weights(pipeline, jnp.float64)
    episodes = run_in_batches(prepared, weights, len(prepared))
    out = []
    for (start, goal), episode in zip(pairs, episodes, strict=True):
        m = episode.metrics
        out.append(
            {
                "start_ij": list(start),
                "goal_ij": list(goal),
                "status": status_name(int(episode.status)),
                "motion_time_s": float(m.motion_time_s),
                "min_clearance_m": float(m.min_clearance_m),
                "recoveries": int(m.recoveries),
                "replans": int(m.replans),
            }
        )
    return out


def summarize(rows: list[dict]) -> dict:
    statuses = [r["status"] for r in rows]
    times = [r["motion_time_s"] for r in rows if r["status"] == "OK"]
    return {
        "queries": len(rows),
        "arrived": statuses.count("OK"),
        "statuses": {s: statuses.count(s) for s in sorted(set(statuses))},
        "median_motion_time_s": statistics.median(times) if times else None,
    }


def main(argv=None) -> dict:
    parser = script_parser(__doc__, ROOT / "sweeps" / "results")
    parser.add_argument("--queries", type=int, default=8, help="queries per map")
    parser.add_argument("--field", default=None, help="EpisodeConfig.clearance_field")
    parser.add_argument("--clearance-scale", default=None, help="DWAConfig.clearance_scale")
    maps = ",".join((*NAMES, "depot"))
    parser.add_argument("--maps", default=maps, help="MovingAI names and/or depot")
    parser.add_argument("--radius", type=float, default=0.25, help="robot radius [m]")
    parser.add_argument("--depot-queries", type=int, default=4, help="queries on the depot")
    parser.add_argument(
        "--search-clearance",
        type=float,
        default=None,
        help="EpisodeConfig.search_clearance (unset: the default)",
    )
    parser.add_argument("--name", default="closed_loop_maps")
    args = parser.parse_args(argv)
    jax.config.update("jax_enable_x64", True)
    t0 = time.perf_counter()
    robot = RobotConfig(radius_m=args.radius)
    config = episode_config(robot, 4097)
    if args.clearance_scale is not None:
        dwa = dataclasses.replace(config.dwa, clearance_scale=args.clearance_scale)
        config = dataclasses.replace(config, dwa=dwa)
    if args.field is not None:
        config = dataclasses.replace(config, clearance_field=args.field)
    if args.search_clearance is not None:
        config = dataclasses.replace(config, search_clearance=args.search_clearance)
    report = {
        "machine": machine(),
        "field": config.clearance_field,
        "clearance_scale": config.dwa.clearance_scale,
        "radius_m": robot.radius_m,
        "search_clearance": config.search_clearance,
        "max_replans": config.max_replans,
    }
    report["maps"] = {}
    for name in args.maps.split(","):
        if name == "depot":
            grid, pairs = depot_queries(args.depot_queries, robot)
        else:
            grid, pairs = queries(name, args.queries, robot)
        entry = {}
        for pipeline in PIPELINES:
            rows = run_map(grid, pairs, pipeline, config)
            entry[pipeline] = {"summary": summarize(rows), "rows": rows}
            print(name, pipeline, json.dumps(entry[pipeline]["summary"]), flush=True)
        report["maps"][name] = entry
    report["total"] = {
        p: sum(m[p]["summary"]["arrived"] for m in report["maps"].values()) for p in PIPELINES
    }
    report["queries"] = sum(m["gap"]["summary"]["queries"] for m in report["maps"].values())
    rng = np.random.default_rng(0)
    report["arrival_ci95"] = {
        p: bootstrap_interval(
            [r["status"] == "OK" for m in report["maps"].values() for r in m[p]["rows"]], rng
        )
        for p in PIPELINES
    }
    report["wall_s"] = time.perf_counter() - t0
    print("arrived:", report["total"], "of", report["queries"])
    write_report(report, args.out, f"{args.name}.json")
    return report


if __name__ == "__main__":
    main()
