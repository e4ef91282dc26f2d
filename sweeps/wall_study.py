"""The clearance-keeping weights of the gap pipeline: the DWA's near-wall penalty
(`DWAWeights.wall`) and the global search's clearance cost (`EpisodeConfig.search_clearance`):
success, motion time and clearance on generated narrow-gap scenarios, chosen on one seed and
reported on another.

Scenarios: ``--count`` generated ones (`gapjax.maps.generators.narrow_gap_scenarios`, 30 x 30
cells at 1/3 m, as in `paper_hybrid.py`); ``--seed 1`` is the choosing set, ``--seed 2`` the
report set. Every pair of a ``--weights`` value and a ``--search`` value runs the gap pipeline
with `DWAWeights.paper`, that wall weight (``--decay``: `DWAConfig.wall_decay_m`) and that
search clearance weight (``--search-decay``: `EpisodeConfig.search_decay_m`), float64, in its
own child process, ``--jobs`` at a time (``--velocity``: `DWAWeights.velocity` in every
run). Reported per pair (keyed by the wall weight alone when ``--search`` is 0): success
rate with a 95% bootstrap interval, collisions, statuses, and over the successful episodes
motion time, the smallest clearance of each episode (mean and 10th percentile) and the mean
tracking error. Writes
``sweeps/results/wall_study_seed<S>.json`` (``--name``: another file name).

Usage: python sweeps/wall_study.py [--seed S] [--count N] [--weights 0,0.5] [--decay D]
       [--search 0,1] [--search-decay D] [--velocity W] [--jobs J] [--quick] [--name NAME]
       [--out DIR]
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
from gapjax.episode import EpisodeConfig, pipeline_weights, prepare_episode, run_in_batches  # noqa: E402
from gapjax.local import DWAConfig  # noqa: E402
from gapjax.maps.generators import narrow_gap_scenarios  # noqa: E402
from gapjax.testing.bench import (  # noqa: E402
    bootstrap_interval,
    machine,
    run_json_child,
    script_parser,
    write_report,
)

ROOT = pathlib.Path(__file__).resolve().parents[1]
BATCH = 16


def episode_config(decay_m: float, quick: bool, search=0.0, search_decay_m=0.3) -> EpisodeConfig:
    dwa = DWAConfig(wall_decay_m=decay_m)
    if quick:
        dwa = dataclasses.replace(dwa, num_v=9, num_w=15, horizon_steps=10)
    return EpisodeConfig(dwa=dwa, search_clearance=search, search_decay_m=search_decay_m)


def run_weight(
    seed: int,
    count: int,
    wall: float,
    decay_m: float,
    quick: bool,
    search=(0.0, 0.3),
    velocity=None,
):
    """One row per scenario: the gap pipeline with wall weight ``wall``, the search's
    clearance cost ``search`` = (weight, decay [m]) and ``velocity`` (None: the default)."""
    config = episode_config(decay_m, quick, *search)
    dtype = jnp.result_type(float)
    weights = pipeline_weights("gap", dtype)._replace(wall=jnp.asarray(wall, dtype))
    if velocity is not None:
        weights = weights._replace(velocity=jnp.asarray(velocity, dtype))
    prepared = [
        prepare_episode(
            s.grid, np.asarray(s.start_ij), np.asarray(s.goal_ij), float(s.start_yaw), "gap", config
        )
        for s in narrow_gap_scenarios(seed, count)
    ]
    rows = []
    for episode in run_in_batches(prepared, weights, BATCH):
        m = episode.metrics
        rows.append(
            {
                "status": status_name(episode.status),
                "success": bool(m.success),
                "collision": bool(m.collision),
                "motion_time_s": float(m.motion_time_s),
                "min_clearance_m": float(m.min_clearance_m),
                "tracking_error_m": float(m.tracking_error_m),
            }
        )
    return rows


def summarize(rows: list[dict], rng) -> dict:
    success = np.array([r["success"] for r in rows], float)
    solved = [r for r in rows if r["success"]]
    clearance = np.array([r["min_clearance_m"] for r in solved])
    return {
        "success_rate": float(success.mean()),
        "success_ci95": bootstrap_interval(success, rng),
        "collisions": int(sum(r["collision"] for r in rows)),
        "statuses": dict(collections.Counter(r["status"] for r in rows)),
        "motion_time_s": float(np.mean([r["motion_time_s"] for r in solved])),
        "min_clearance_m": float(clearance.mean()),
        "min_clearance_m_p10": float(np.percentile(clearance, 10)),
        "tracking_error_m": float(np.mean([r["tracking_error_m"] for r in solved])),
    }


def run_in_child(args, wall: float, search: float) -> list[dict]:
    """`run_weight` in a fresh child process (its own compiled programs)."""
    argv = [sys.executable, __file__, "--child", str(wall), "--seed", str(args.seed)]
    argv += ["--count", str(args.count), "--decay", str(args.decay)]
    argv += ["--search", str(search), "--search-decay", str(args.search_decay)]
    argv += ["--quick"] if args.quick else []
    argv += [] if args.velocity is None else ["--velocity", str(args.velocity)]
    return run_json_child(argv, f"wall weight {wall}, search clearance {search}")


def variant_name(wall: float, search: float, searches: list[float]) -> str:
    """A summary key: the wall weight, and the search weight unless every run has 0."""
    return f"{wall:g}" if searches == [0.0] else f"wall={wall:g} search={search:g}"


def main(argv=None) -> dict:
    parser = script_parser(__doc__, ROOT / "sweeps" / "results", quick="smoke size (2 scenarios)")
    parser.add_argument("--seed", type=int, default=1, help="generator seed (1: choosing set)")
    parser.add_argument("--count", type=int, default=96, help="generated scenarios")
    parser.add_argument("--weights", default="0,0.25,0.5,1.0", help="wall weights, commas")
    parser.add_argument("--decay", type=float, default=0.1, help="wall_decay_m [m]")
    parser.add_argument("--search", default="0", help="search clearance weights, commas")
    parser.add_argument("--search-decay", type=float, default=0.3, help="search_decay_m [m]")
    parser.add_argument("--name", help="results file name (default wall_study_seed<S>.json)")
    parser.add_argument("--velocity", type=float, help="DWAWeights.velocity (unset: default)")
    parser.add_argument("--jobs", type=int, default=2, help="weights run at once (processes)")
    parser.add_argument("--child", type=float, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    jax.config.update("jax_enable_x64", True)
    if args.quick:
        args.count = 2
    if args.child is not None:
        search = (float(args.search), args.search_decay)
        rows = run_weight(
            args.seed, args.count, args.child, args.decay, args.quick, search, args.velocity
        )
        print(json.dumps(rows))
        return {}
    t0 = time.perf_counter()
    searches = [float(w) for w in args.search.split(",")]
    pairs = [(float(w), s) for w in args.weights.split(",") for s in searches]
    with concurrent.futures.ThreadPoolExecutor(max(1, args.jobs)) as pool:
        results = list(pool.map(lambda pair: run_in_child(args, *pair), pairs))
    rng = np.random.default_rng(0)
    names = [variant_name(*pair, searches) for pair in pairs]
    summary = {name: summarize(rows, rng) for name, rows in zip(names, results, strict=True)}
    report = {
        "quick": args.quick,
        "machine": machine(),
        "seed": args.seed,
        "scenarios": args.count,
        "decay_m": args.decay,
        "search_decay_m": args.search_decay,
        "velocity_weight": args.velocity,
        "summary": summary,
        "rows": dict(zip(names, results, strict=True)),
        "wall_s": time.perf_counter() - t0,
    }
    print(f"{args.count} scenarios (seed {args.seed}), wall decay {args.decay} m")
    print(f"{'weights':>22}{'success':>9}{'coll':>6}{'time s':>8}{'min clear':>11}{'p10':>7}")
    for name, s in summary.items():
        print(
            f"{name:>22}{s['success_rate']:>9.3f}{s['collisions']:>6}{s['motion_time_s']:>8.2f}"
            f"{s['min_clearance_m']:>11.3f}{s['min_clearance_m_p10']:>7.3f}"
        )
    write_report(report, args.out, args.name or f"wall_study_seed{args.seed}.json")
    return report


if __name__ == "__main__":
    main()
