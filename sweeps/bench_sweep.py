"""Benchmark of the sweep layer (issue 31): (scenario, weights) episodes on generated 30 x 30
narrow-gap maps, global half included, five ways on the same episodes in one run.

Episodes: ``--maps`` scenarios (`narrow_gaps`, seed 11) x ``--points`` weight points (the
gap weight x the heading weight, an even grid), the gap pipeline, 4,097 samples, the step
budget 1,000, float64 (as `gapjax sweep` runs them).

- ``direct``: `prepare_episode` per map, then every episode through
  `gapjax.episode.run_in_batches` (16 slots, a weights set per episode) in this process: the
  episode engine without the sweep layer (bench_episode's way of running a batch).
- ``in_process``: `gapjax.sweep.run_sweep` in this process (rows written to Parquet).
- ``dask_1``, ``dask_2``: `run_sweep` on a `LocalCluster` of 1 and 2 single-threaded workers.
- ``loop``: a Python loop over `gapjax.episode.run_episode` (compiled once, one episode per
  call, the global half per map as above).

Each is timed after a warm-up on other maps with the same shapes (it compiles; its time is
reported apart). Reported: episodes per second, the ratios the issue sets as goals
(in-process >= 0.9x direct, 2 workers >= 1.7x one, in-process or 2 workers >= 4x the loop),
and the cost split of the sweeps (global half, closed loop, writing rows, the rest:
scheduling and waiting). Writes ``sweeps/results/bench_sweep.json``.

Usage: python sweeps/bench_sweep.py [--maps N] [--points P] [--chunk C] [--quick] [--out DIR]
"""

from __future__ import annotations

import pathlib
import tempfile
import time

from gapjax.core.xla import NO_YNN_FUSION, add_xla_flag

add_xla_flag(NO_YNN_FUSION)  # before JAX starts its backend

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402

from gapjax.episode import pipeline_weights, run_episode, run_in_batches  # noqa: E402
from gapjax.sweep import load_spec, read_rows, run_sweep  # noqa: E402
from gapjax.sweep.execute import BATCH_SLOTS, clear_cache, prepared_case  # noqa: E402
from gapjax.sweep.plan import episodes  # noqa: E402
from gapjax.sweep.spec import episode_config, weight_points  # noqa: E402
from gapjax.testing.bench import (  # noqa: E402
    machine,
    script_parser,  # noqa: E402
    write_report,
)

ROOT = pathlib.Path(__file__).resolve().parents[1]
SEED, WARM_SEED = 11, 12
GOALS = {"in_process_vs_direct": 0.9, "two_vs_one_worker": 1.7, "vs_loop": 4.0}


def spec_body(maps: int, points: int, seed: int) -> dict:
    """The benchmark's spec: ``maps`` scenarios x ``points`` weight points."""
    heading = 5 if points >= 10 else 1
    gap = max(1, points // heading)
    return {
        "scenarios": [{"generator": "narrow_gaps", "count": maps, "seed": seed}],
        "pipelines": ["gap"],
        "weights": {
            "gap": [round(float(x), 4) for x in np.linspace(0.0, 1.0, gap)],
            "heading": [round(float(x), 4) for x in np.linspace(0.5, 1.5, heading)],
        },
        "static": {"samples": 4097, "max_steps": 1000},
    }


def write_spec(folder: pathlib.Path, name: str, body: dict):
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(body))
    return load_spec(path)


def _inputs(spec):
    """(prepared episodes, weights sets) of every episode of ``spec``, in plan order, and the
    global half's seconds."""
    ((group, refs),) = episodes(spec).items()
    config = episode_config(spec, dict(group.static))
    prepared, weights, global_s = [], [], 0.0
    base = jax.tree.map(np.asarray, pipeline_weights("gap", jnp.float64))
    for ref in refs:
        one, seconds = prepared_case(spec, (ref.source, ref.seed, ref.case), "gap", config)
        prepared.append(one)
        weights.append(base._replace(**{k: np.asarray(v) for k, v in ref.weights}))
        global_s += seconds
    return prepared, weights, global_s


def run_direct(spec) -> dict:
    t0 = time.perf_counter()
    prepared, weights, global_s = _inputs(spec)
    t1 = time.perf_counter()
    out = run_in_batches(
        prepared, weights, BATCH_SLOTS, per_episode=True, full_batch=True, bucketed=True
    )
    t2 = time.perf_counter()
    arrived = sum(int(e.metrics.success) for e in out)
    return {
        "episodes": len(out),
        "s": t2 - t0,
        "global_s": t1 - t0,
        "local_s": t2 - t1,
        "arrived": arrived,
    }


def run_loop(spec) -> dict:
    t0 = time.perf_counter()
    prepared, weights, _ = _inputs(spec)
    t1 = time.perf_counter()
    arrived = 0
    for one, w in zip(prepared, weights, strict=True):
        episode = run_episode(one.world, one.reference, one.config, w)
        arrived += int(episode.metrics.success)
    t2 = time.perf_counter()
    return {
        "episodes": len(prepared),
        "s": t2 - t0,
        "global_s": t1 - t0,
        "local_s": t2 - t1,
        "arrived": arrived,
    }


def run_swept(spec, folder: pathlib.Path, chunk: int, scheduler=None) -> dict:
    result = run_sweep(spec, folder, chunk_size=chunk, scheduler=scheduler, quiet=True)
    rows = read_rows(folder).to_pylist()
    split = {
        "global_s": sum(r["global_s"] for r in rows),
        "local_s": sum(r["local_s"] for r in rows),
        "write_s": result.write_s,
    }
    return {
        "episodes": result.ran,
        "s": result.wall_s,
        **split,
        "arrived": sum(int(r["success"]) for r in rows),
    }


def _timed(label, run, *args) -> dict:
    print(f"{label} ...", flush=True)
    clear_cache()  # every way plans its global halves itself
    out = run(*args)
    out["episodes_per_s"] = out["episodes"] / out["s"]
    print(
        f"{label}: {out['episodes']} episodes in {out['s']:.1f} s "
        f"({out['episodes_per_s']:.2f}/s), arrived {out['arrived']}",
        flush=True,
    )
    return out


def main(argv=None) -> dict:
    parser = script_parser(__doc__, ROOT / "sweeps" / "results", quick="4 maps x 4 points")
    parser.add_argument("--maps", type=int, default=200)
    parser.add_argument("--points", type=int, default=50)
    parser.add_argument("--chunk", type=int, default=64)
    args = parser.parse_args(argv)
    maps, points = (4, 4) if args.quick else (args.maps, args.points)
    from dask.distributed import LocalCluster

    from gapjax.sweep.run import worker_environment

    report = {"machine": machine(), "maps": maps, "weight_points": points, "chunk": args.chunk}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        spec = write_spec(tmp, "timed", spec_body(maps, points, SEED))
        warm = write_spec(tmp, "warm", spec_body(max(2, maps // 10), points, WARM_SEED))
        report["episodes"] = len(weight_points(spec)) * maps
        t0 = time.perf_counter()
        run_direct(warm)
        run_loop(write_spec(tmp, "warm1", spec_body(1, 1, WARM_SEED)))
        report["warm_in_process_s"] = time.perf_counter() - t0
        report["direct"] = _timed("direct", run_direct, spec)
        report["in_process"] = _timed("in_process", run_swept, spec, tmp / "in", args.chunk)
        for workers in (1, 2):
            with LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                dashboard_address=None,
                env=worker_environment(),
            ) as cluster:
                address = cluster.scheduler_address
                t0 = time.perf_counter()
                run_swept(warm, tmp / f"warm{workers}", args.chunk // workers or 1, address)
                report[f"warm_dask_{workers}_s"] = time.perf_counter() - t0
                report[f"dask_{workers}"] = _timed(
                    f"dask_{workers}",
                    run_swept,
                    spec,
                    tmp / f"dask{workers}",
                    args.chunk,
                    address,
                )
        report["loop"] = _timed("loop", run_loop, spec)
        same = [
            read_rows(tmp / name).select(["row_id", "success", "motion_time_s"]).to_pylist()
            for name in ("in", "dask1", "dask2")
        ]
        report["rows_identical"] = same[0] == same[1] == same[2]
    rate = {
        k: report[k]["episodes_per_s"] for k in ("direct", "in_process", "dask_1", "dask_2", "loop")
    }
    best = max(rate["in_process"], rate["dask_2"])
    ratios = {
        "in_process_vs_direct": rate["in_process"] / rate["direct"],
        "two_vs_one_worker": rate["dask_2"] / rate["dask_1"],
        "vs_loop": best / rate["loop"],
    }
    report["ratios"] = ratios
    report["goals_met"] = {k: ratios[k] >= GOALS[k] for k in GOALS}
    for name in ("in_process", "dask_1", "dask_2"):
        part = report[name]
        workers = 1 if name != "dask_2" else 2
        part["rest_s"] = (
            part["s"] - (part["global_s"] + part["local_s"]) / workers - part["write_s"]
        )
    print("\nepisodes/s: " + ", ".join(f"{k} {v:.2f}" for k, v in rate.items()))
    print("ratios: " + ", ".join(f"{k} {v:.2f} (goal {GOALS[k]})" for k, v in ratios.items()))
    name = "bench_sweep_quick.json" if args.quick else "bench_sweep.json"
    write_report(report, args.out, name)
    return report


if __name__ == "__main__":
    main()
