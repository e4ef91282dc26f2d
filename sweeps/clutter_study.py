"""Closed loop in dense clutter (issue 30's goal worlds): BARN-style cellular-automaton fields
(`gapjax.maps.generators.cluttered_scenarios`: 30 x 30 cells of 0.15 m, the start in a free
band at the bottom, the goal in one at the top), both pipelines, two robots.

Robots: ``0.25`` (the 0.25 m default robot) and ``narrow``: per world, a disc 3 cm narrower
than the widest the world admits (`largest_radius_m` minus 1.5 cm: its narrowest passage on
the best route leaves the robot 1.5 cm a side). Every (pipeline, robot) cell runs in its own
child process, ``--jobs`` at a time, as ``gapjax run`` runs an episode: 4,097 samples, the
step budget from the longest reference, recoveries and replans (`gapjax.episode.run_in_batches`),
float64; the narrow robots are batched by radius (one compile per distinct radius). Reported
per cell: arrivals with a 95% bootstrap interval, collisions, statuses, and over the arrivals
the average speed over the reference's length as a fraction of the speed limit
(reference length / motion time / v_max, with its interval), the median motion time and the
10th percentile of the smallest clearance. No setting is chosen here: a report set only.
Writes ``sweeps/results/clutter_study.json`` (``--name``).

``--velocity`` and ``--gap`` override `DWAWeights.velocity` and `DWAWeights.gap`, and
``--horizon`` the DWA's prediction horizon (`DWAConfig.horizon_s`, its points one control
period apart), in every cell (for choosing them).

Usage: python sweeps/clutter_study.py [--seed S] [--count N] [--pipelines A,B]
       [--robots 0.25,narrow] [--velocity W] [--gap W] [--horizon S] [--jobs J] [--quick]
       [--name NAME] [--out DIR]
"""

from __future__ import annotations

import argparse
import concurrent.futures
import dataclasses
import json
import pathlib
import sys
import time

from gapjax.core.xla import NO_YNN_FUSION, add_xla_flag

add_xla_flag(NO_YNN_FUSION)  # before JAX starts its backend: the DWA's gathers fuse

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from gapjax.app.episode_run import episode_config, step_budget  # noqa: E402
from gapjax.core.status import status_name  # noqa: E402
from gapjax.episode import pipeline_weights, prepare_episode, run_in_batches  # noqa: E402
from gapjax.local import RobotConfig  # noqa: E402
from gapjax.local.config import horizon_points  # noqa: E402
from gapjax.maps.generators import cluttered_scenarios, largest_radius_m  # noqa: E402
from gapjax.sweep.summary import arrival_summary  # noqa: E402
from gapjax.testing.bench import (  # noqa: E402
    machine,
    run_json_child,
    script_parser,  # noqa: E402
    write_report,
)

ROOT = pathlib.Path(__file__).resolve().parents[1]
NARROWER_M = 0.015  # the narrow robot's radius below the largest the world admits
SAMPLES = 4097


def robot_radii(scenarios, robot: str) -> list[float]:
    """Each world's robot radius [m] for ``robot`` ("narrow" or a radius)."""
    if robot != "narrow":
        return [float(robot)] * len(scenarios)
    return [round(largest_radius_m(s) - NARROWER_M, 4) for s in scenarios]


def with_horizon(config, horizon_s: float | None):
    """``config`` with the DWA's horizon ``horizon_s`` [s] (points one control period apart);
    None: unchanged."""
    if horizon_s is None:
        return config
    steps = horizon_points(horizon_s, config.robot.dt)
    dwa = dataclasses.replace(config.dwa, horizon_s=horizon_s, horizon_steps=steps)
    return dataclasses.replace(config, dwa=dwa)


def run_group(scenarios, radius_m, pipeline, samples, overrides=None, horizon_s=None):
    """Rows of the worlds of one robot radius for one pipeline, in one batch of slots
    (``overrides``: `DWAWeights` field -> value, ``horizon_s``: the DWA's horizon; None = the
    defaults)."""
    config = with_horizon(episode_config(RobotConfig(radius_m=radius_m), samples), horizon_s)
    prepared = [
        prepare_episode(
            s.grid,
            np.asarray(s.start_ij),
            np.asarray(s.goal_ij),
            float(s.start_yaw),
            pipeline,
            config,
        )
        for s in scenarios
    ]
    lengths = [float(np.asarray(p.reference.arc_m)[-1]) for p in prepared]
    budget = dataclasses.replace(prepared[0].config, max_steps=step_budget(max(lengths), config))
    prepared = [p._replace(config=budget) for p in prepared]
    weights = pipeline_weights(pipeline, jnp.float64)
    for name, value in (overrides or {}).items():
        weights = weights._replace(**{name: jnp.asarray(value, jnp.float64)})
    episodes = run_in_batches(prepared, weights, 16)
    v_max = config.robot.v_max
    rows = []
    for episode, length in zip(episodes, lengths, strict=True):
        m = episode.metrics
        time_s = float(m.motion_time_s)
        rows.append(
            {
                "radius_m": radius_m,
                "status": status_name(episode.status),
                "success": bool(m.success),
                "collision": bool(m.collision),
                "motion_time_s": time_s,
                "reference_length_m": length,
                "speed_fraction": length / time_s / v_max if time_s > 0 else 0.0,
                "min_clearance_m": float(m.min_clearance_m),
                "recoveries": int(m.recoveries),
                "replans": int(m.replans),
            }
        )
    return rows


def run_cell(seed, count, pipeline, robot, samples, overrides=None, horizon_s=None):
    """One row per world (in the generator's order) for one (pipeline, robot) cell."""
    scenarios = cluttered_scenarios(seed, count)
    radii = robot_radii(scenarios, robot)
    rows: list[dict | None] = [None] * len(scenarios)
    for radius in sorted(set(radii)):
        picked = [k for k, r in enumerate(radii) if r == radius]
        picked_scenarios = [scenarios[k] for k in picked]
        group = run_group(picked_scenarios, radius, pipeline, samples, overrides, horizon_s)
        for k, row in zip(picked, group, strict=True):
            rows[k] = {"world": k, **row}
    return rows


def weight_overrides(args) -> dict:
    """The `DWAWeights` fields the command line sets: name -> value."""
    given = {"velocity": args.velocity, "gap": args.gap}
    return {name: value for name, value in given.items() if value is not None}


def run_in_child(args, pipeline: str, robot: str) -> list[dict]:
    argv = [sys.executable, __file__, "--child", f"{pipeline}:{robot}", "--seed", str(args.seed)]
    argv += ["--count", str(args.count)] + (["--quick"] if args.quick else [])
    argv += [] if args.velocity is None else ["--velocity", str(args.velocity)]
    argv += [] if args.gap is None else ["--gap", str(args.gap)]
    argv += [] if args.horizon is None else ["--horizon", str(args.horizon)]
    return run_json_child(argv, f"{pipeline} with robot {robot}")


def main(argv=None) -> dict:
    parser = script_parser(
        __doc__, ROOT / "sweeps" / "results", quick="smoke size (2 worlds, few samples)"
    )
    parser.add_argument("--seed", type=int, default=2, help="generator seed")
    parser.add_argument("--count", type=int, default=100, help="worlds")
    parser.add_argument("--pipelines", default="gap,conventional", help="commas")
    parser.add_argument("--robots", default="0.25,narrow", help="radii [m] or 'narrow', commas")
    parser.add_argument("--jobs", type=int, default=2, help="cells run at once (processes)")
    parser.add_argument("--velocity", type=float, help="DWAWeights.velocity (unset: default)")
    parser.add_argument("--gap", type=float, help="DWAWeights.gap (unset: default)")
    parser.add_argument("--horizon", type=float, help="DWA horizon [s] (unset: default)")
    parser.add_argument("--name", default="clutter_study")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    jax.config.update("jax_enable_x64", True)
    if args.quick:
        args.count = 2
    samples = 135 if args.quick else SAMPLES
    if args.child is not None:
        pipeline, robot = args.child.split(":")
        rows = run_cell(
            args.seed, args.count, pipeline, robot, samples, weight_overrides(args), args.horizon
        )
        print(json.dumps(rows))
        return {}
    t0 = time.perf_counter()
    cells = [(p, r) for r in args.robots.split(",") for p in args.pipelines.split(",")]
    with concurrent.futures.ThreadPoolExecutor(max(1, args.jobs)) as pool:
        results = list(pool.map(lambda cell: run_in_child(args, *cell), cells))
    rng = np.random.default_rng(0)
    names = [f"{p}:{r}" for p, r in cells]
    report = {
        "quick": args.quick,
        "machine": machine(),
        "seed": args.seed,
        "worlds": args.count,
        "narrower_m": NARROWER_M,
        "velocity_weight": args.velocity,
        "gap_weight": args.gap,
        "horizon_s": args.horizon,
        "summary": {n: arrival_summary(rows, rng) for n, rows in zip(names, results, strict=True)},
        "rows": dict(zip(names, results, strict=True)),
        "wall_s": time.perf_counter() - t0,
    }
    print(f"{args.count} cluttered worlds (seed {args.seed})")
    for name, s in report["summary"].items():
        speed = "-" if s["speed_fraction"] is None else f"{s['speed_fraction']:.3f}"
        print(
            f"{name:>20} arrived {s['arrived']}/{s['worlds']} {s['arrival_ci95']} "
            f"collisions {s['collisions']} speed {speed} {s['statuses']}"
        )
    write_report(report, args.out, f"{args.name}.json")
    return report


if __name__ == "__main__":
    main()
