"""Moving discs in the report set: both pipelines on generated narrow-gap scenarios with a disc
crossing the path, or a disc coming head-on through a gap.

Scenarios: ``--count`` generated ones (`gapjax.maps.generators.narrow_gap_scenarios`, 30 x 30
cells at 1/3 m; ``--seed 2``, the report set of `paper_hybrid.py`). For each scenario the
discs are placed once on the gap pipeline's reference (`gapjax.episode.traffic`): "crossing"
(`crossing_disc`: 0.2 m, 0.5 m/s, across the path at its middle) and "head_on"
(`head_on_disc`: 0.15 m, 0.3 m/s, toward the robot through the gap nearest the path's middle;
scenarios without such a gap are left out of that set), and both pipelines drive among the
same discs, float64, with the default `EpisodeConfig` (recoveries on). Each (traffic,
pipeline) runs in a child process, ``--jobs`` at a time. Reported per (traffic, pipeline):
success rate with a 95% bootstrap interval, collisions with the map and with discs,
statuses, recoveries started, and the mean motion time over arrivals. ``--disc-dwell S``
sets `DWAConfig.disc_dwell_s` (unset: the default; for choosing it). Writes
``sweeps/results/traffic_study.json`` (``--name``).

Usage: python sweeps/traffic_study.py [--count N] [--seed S] [--disc-dwell S] [--jobs J]
       [--quick] [--name NAME] [--out DIR]
"""

from __future__ import annotations

import argparse
import collections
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

from gapjax.core.status import status_name  # noqa: E402
from gapjax.episode import (  # noqa: E402
    EpisodeConfig,
    pipeline_weights,
    prepare_episode,
    run_in_batches,
)
from gapjax.episode.traffic import crossing_disc, head_on_disc  # noqa: E402
from gapjax.local import DWAConfig, make_discs  # noqa: E402
from gapjax.maps.generators import narrow_gap_scenarios  # noqa: E402
from gapjax.testing.bench import (  # noqa: E402
    bootstrap_interval,
    machine,
    run_json_child,
    script_parser,
    write_report,
)

ROOT = pathlib.Path(__file__).resolve().parents[1]
TRAFFIC = ("crossing", "head_on")
PIPELINES = ("gap", "conventional")
BATCH = 16


def episode_config(quick: bool, disc_dwell_s: float | None = None) -> EpisodeConfig:
    config = EpisodeConfig(dwa=DWAConfig(num_v=9, num_w=15)) if quick else EpisodeConfig()
    if disc_dwell_s is None:
        return config
    return dataclasses.replace(
        config, dwa=dataclasses.replace(config.dwa, disc_dwell_s=disc_dwell_s)
    )


def _ends(scenario):
    return np.asarray(scenario.start_ij), np.asarray(scenario.goal_ij), float(scenario.start_yaw)


def disc_rows(scenario, traffic: str, config: EpisodeConfig):
    """The scenario's disc row for ``traffic`` (placed on the gap pipeline's reference), or
    None when the scenario has none (no path, or no gap near the path)."""
    gap = prepare_episode(scenario.grid, *_ends(scenario), "gap", config)
    if int(gap.reference.status) != 0:
        return None
    if traffic == "crossing":
        return crossing_disc(gap.reference)
    return head_on_disc(gap.reference, gap.world.gap_center_xy, gap.world.gap_valid)


def run_cell(seed, count, traffic: str, pipeline: str, quick: bool, disc_dwell_s=None) -> dict:
    """{scenario index: row} of one (traffic, pipeline)."""
    config = episode_config(quick, disc_dwell_s)
    names, prepared = [], []
    for k, scenario in enumerate(narrow_gap_scenarios(seed, count)):
        row = disc_rows(scenario, traffic, config)
        if row is None:
            continue
        discs = make_discs([row])
        names.append(k)
        prepared.append(
            prepare_episode(scenario.grid, *_ends(scenario), pipeline, config, discs=discs)
        )
    weights = pipeline_weights(pipeline, jnp.result_type(float))
    rows = {}
    for k, episode in zip(names, run_in_batches(prepared, weights, BATCH), strict=True):
        m = episode.metrics
        rows[str(k)] = {
            "status": status_name(episode.status),
            "success": bool(m.success),
            "collision": bool(m.collision),
            "disc_collision": bool(m.disc_collision),
            "recoveries": int(m.recoveries),
            "motion_time_s": float(m.motion_time_s),
            "min_clearance_m": float(m.min_clearance_m),
        }
    return rows


def summarize(rows: dict, rng) -> dict:
    values = list(rows.values())
    success = np.array([r["success"] for r in values], float)
    arrived = [r["motion_time_s"] for r in values if r["success"]]
    disc = sum(r["disc_collision"] for r in values)
    return {
        "scenarios": len(values),
        "success_rate": float(success.mean()) if len(values) else float("nan"),
        "success_ci95": bootstrap_interval(success, rng),
        "wall_collisions": int(sum(r["collision"] for r in values) - disc),
        "disc_collisions": int(disc),
        "statuses": dict(collections.Counter(r["status"] for r in values)),
        "recoveries": int(sum(r["recoveries"] for r in values)),
        "motion_time_s": float(np.mean(arrived)) if arrived else float("nan"),
    }


def run_in_child(args, traffic: str, pipeline: str) -> dict:
    argv = [sys.executable, __file__, "--child", f"{traffic}:{pipeline}"]
    argv += ["--seed", str(args.seed), "--count", str(args.count)]
    argv += ["--quick"] if args.quick else []
    argv += [] if args.disc_dwell is None else ["--disc-dwell", str(args.disc_dwell)]
    return run_json_child(argv, f"{traffic}:{pipeline}")


def main(argv=None) -> dict:
    parser = script_parser(__doc__, ROOT / "sweeps" / "results", quick="smoke size (2 scenarios)")
    parser.add_argument("--count", type=int, default=200, help="generated scenarios")
    parser.add_argument("--seed", type=int, default=2, help="generator seed (2: report set)")
    parser.add_argument("--jobs", type=int, default=2, help="cells run at once (processes)")
    parser.add_argument("--disc-dwell", type=float, help="DWAConfig.disc_dwell_s (unset: default)")
    parser.add_argument("--name", default="traffic_study")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    jax.config.update("jax_enable_x64", True)
    if args.quick:
        args.count = 2
    if args.child:
        traffic, pipeline = args.child.split(":")
        rows = run_cell(args.seed, args.count, traffic, pipeline, args.quick, args.disc_dwell)
        print(json.dumps(rows))
        return {}
    t0 = time.perf_counter()
    config = episode_config(args.quick, args.disc_dwell)
    cells = [(t, p) for t in TRAFFIC for p in PIPELINES]
    with concurrent.futures.ThreadPoolExecutor(max(1, args.jobs)) as pool:
        results = list(pool.map(lambda cell: run_in_child(args, *cell), cells))
    rng = np.random.default_rng(0)
    summary = collections.defaultdict(dict)
    rows = collections.defaultdict(dict)
    for (traffic, pipeline), cell_rows in zip(cells, results, strict=True):
        summary[traffic][pipeline] = summarize(cell_rows, rng)
        rows[traffic][pipeline] = cell_rows
    report = {
        "quick": args.quick,
        "machine": machine(),
        "seed": args.seed,
        "scenarios": args.count,
        "config": {
            "samples": config.dwa.num_samples,
            "max_steps": config.max_steps,
            "disc_dwell_s": config.dwa.disc_dwell_s,
        },
        "summary": summary,
        "rows": rows,
        "wall_s": time.perf_counter() - t0,
    }
    print(f"{args.count} scenarios (seed {args.seed})")
    print(f"{'traffic':<10}{'pipeline':<14}{'n':>5}{'success':>9}{'95% CI':>15}{'wall':>6}")
    for traffic, by_pipeline in summary.items():
        for pipeline, s in by_pipeline.items():
            ci = "[{:.2f}, {:.2f}]".format(*s["success_ci95"])
            print(
                f"{traffic:<10}{pipeline:<14}{s['scenarios']:>5}{s['success_rate']:>9.3f}"
                f"{ci:>15}{s['wall_collisions']:>6}  discs {s['disc_collisions']}"
                f"  recoveries {s['recoveries']}  {s['statuses']}"
            )
    write_report(report, args.out, f"{args.name}.json")
    return report


if __name__ == "__main__":
    main()
