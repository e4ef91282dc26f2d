"""Benchmark of the command line's latency (issue 17): what a user waits for, per call.

Every figure is the wall time of a fresh ``gapjax`` process (the installed script)
against ``python -c "import jax"`` measured in the same run, each timed ``--repeats`` times
(median), each sequence in a fresh cache folder (``GAPJAX_JAX_CACHE``):

- plan: ``gapjax plan den312d.map --start 10,20 --goal 60,70 --json`` (classical, then
  ``--planner gap``): the first call (compiles and fills the caches), the second identical
  call, then a different map of similar size (a 90 x 72 crop of Berlin_1_256: the same
  bucket, 96 x 80, as den312d's 81 x 65) and a map in another bucket (random-64-64-10);
- the same plan calls with ``--no-cache`` (every call compiles);
- demo: ``gapjax demo`` twice;
- padding's cost: `gapjax.app.solve_queries` per-query time on the bucket-padded grid against
  the map's own size, on maps whose sizes are not bucket sizes (same results, checked).

Goals (issue 17), as differences to ``import jax``: the second plan call within 1 s, the
different map within 2 s, the second demo within 4 s.

Usage: python sweeps/bench_cli.py [--quick] [--repeats N] [--out DIR]
"""

from __future__ import annotations

import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
MAPF = ROOT / "tests" / "data" / "movingai" / "mapf"
DEN312D = MAPF / "den312d.map"
OTHER_BUCKET = MAPF / "random-64-64-10.map"
QUERY = ["--start", "10,20", "--goal", "60,70", "--json"]
OTHER_QUERY = ["--start", "9,30", "--goal", "57,16", "--json"]  # free cells of random-64-64-10
GOALS_S = {"second_plan": 1.0, "other_map_same_bucket": 2.0, "second_demo": 4.0}


def _wall(command: list[str], env: dict) -> float:
    start = time.perf_counter()
    subprocess.run(command, env=env, check=True, capture_output=True, cwd=ROOT)
    return time.perf_counter() - start


def gapjax_command(*args: str) -> list[str]:
    """The installed ``gapjax`` script next to this Python (what a user runs), else
    ``python -m gapjax.app.cli``."""
    script = pathlib.Path(sys.executable).parent / "gapjax"
    if script.exists():
        return [str(script), *args]
    return [sys.executable, "-m", "gapjax.app.cli", *args]


def similar_map(folder: pathlib.Path) -> pathlib.Path:
    """A 90 x 72 crop of Berlin_1_256 as a MovingAI map (den312d's bucket, 96 x 80), with the
    query's cells (10,20) and (60,70) free."""
    from gapjax.maps import load_map

    occupied = np.asarray(load_map(MAPF / "Berlin_1_256.map").occupied)[100:190, 40:112].copy()
    occupied[20, 10] = occupied[70, 60] = False
    rows = ["".join("@" if cell else "." for cell in row) for row in occupied]
    path = folder / "berlin_crop_90x72.map"
    header = f"type octile\nheight {occupied.shape[0]}\nwidth {occupied.shape[1]}\nmap\n"
    path.write_text(header + "\n".join(rows) + "\n")
    return path


def plan_sequence(planner: str, other: pathlib.Path, cache: bool, base_env: dict) -> dict:
    """Four plan calls in one fresh cache folder (or with --no-cache)."""
    with tempfile.TemporaryDirectory() as folder:
        env = dict(base_env, GAPJAX_JAX_CACHE=folder)
        flags = ["--planner", planner] + ([] if cache else ["--no-cache"])
        first = _wall(gapjax_command("plan", str(DEN312D), *QUERY, *flags), env)
        second = _wall(gapjax_command("plan", str(DEN312D), *QUERY, *flags), env)
        same_bucket = _wall(gapjax_command("plan", str(other), *QUERY, *flags), env)
        other_bucket = _wall(gapjax_command("plan", str(OTHER_BUCKET), *OTHER_QUERY, *flags), env)
    return {
        "first_plan": first,
        "second_plan": second,
        "other_map_same_bucket": same_bucket,
        "other_map_other_bucket": other_bucket,
    }


def demo_sequence(base_env: dict, samples: int) -> dict:
    with tempfile.TemporaryDirectory() as folder:
        env = dict(base_env, GAPJAX_JAX_CACHE=folder)
        command = gapjax_command("demo", "--out", str(pathlib.Path(folder) / "out"))
        command += ["--samples", str(samples)]
        return {"first_demo": _wall(command, env), "second_demo": _wall(command, env)}


def _medians(runs: list[dict]) -> dict:
    return {key: statistics.median(run[key] for run in runs) for key in runs[0]}


def padding_rows(quick: bool) -> list[dict]:
    """Per-query search time with and without bucket padding (both planners; same results)."""
    import jax

    jax.config.update("jax_enable_x64", True)
    from gapjax.app.queries import bucket_shape, solve_queries
    from gapjax.maps import load_map, load_scen

    names = (
        ["den312d", "warehouse-10-20-10-2-1"]
        if quick
        else ["den312d", "warehouse-10-20-10-2-1", "ht_chantry", "lak303d", "den520d"]
    )
    rows = []
    for name in names:
        grid = load_map(MAPF / f"{name}.map")
        scen = load_scen(next(MAPF.glob(f"{name}*.scen")), map_shape=grid.shape)
        pick = np.linspace(0, len(scen.optimal) - 1, 8 if quick else 32).astype(int)
        for planner in ("classical", "gap"):
            out = {}
            for bucket in (False, True):
                args = (grid.occupied, scen.start_xy[pick], scen.goal_xy[pick], planner)
                solve_queries(*args, bucket=bucket)  # compile
                times = []
                for _ in range(1 if quick else 3):
                    paths, per_query = solve_queries(*args, bucket=bucket)
                    times.append(per_query)
                out[bucket] = (paths, statistics.median(times))
            same = all(
                np.array_equal(np.asarray(a), np.asarray(b))
                for a, b in zip(
                    jax.tree.leaves(out[False][0].search.length),
                    jax.tree.leaves(out[True][0].search.length),
                    strict=True,
                )
            ) and np.array_equal(
                np.asarray(out[False][0].turning_points), np.asarray(out[True][0].turning_points)
            )
            rows.append(
                {
                    "map": name,
                    "shape": list(grid.shape),
                    "bucket": list(bucket_shape(grid.shape)),
                    "planner": planner,
                    "queries": len(pick),
                    "per_query_s": out[False][1],
                    "per_query_padded_s": out[True][1],
                    "ratio": out[True][1] / out[False][1],
                    "same_results": bool(same),
                }
            )
    return rows


def main(argv=None) -> dict:
    from gapjax.testing.bench import machine, script_parser, write_report

    parser = script_parser(__doc__, ROOT / "sweeps" / "results", quick="smoke size (tests)")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)

    repeats = 1 if args.quick else args.repeats
    base_env = dict(os.environ)
    import_jax = [
        _wall([sys.executable, "-c", "import jax"], base_env) for _ in range(max(3, repeats))
    ]
    help_s = [_wall(gapjax_command("--help"), base_env) for _ in range(max(3, repeats))]
    report = {"quick": args.quick, "machine": machine(), "repeats": repeats}
    report["import_jax_s"] = statistics.median(import_jax)
    report["gapjax_help_s"] = statistics.median(help_s)
    with tempfile.TemporaryDirectory() as folder:
        other = similar_map(pathlib.Path(folder))
        planners = ("classical",) if args.quick else ("classical", "gap")
        report["plan"] = {
            planner: {
                "cache": _medians(
                    [plan_sequence(planner, other, True, base_env) for _ in range(repeats)]
                ),
                "no_cache": plan_sequence(planner, other, False, base_env),
            }
            for planner in planners
        }
    report["demo"] = _medians(
        [
            demo_sequence(base_env, 401 if args.quick else 4097)
            for _ in range(1 if args.quick else 2)
        ]
    )
    report["padding"] = padding_rows(args.quick)
    report["goals"] = goals(report)
    print_tables(report)
    write_report(report, args.out, "bench_cli_quick.json" if args.quick else "bench_cli.json")
    return report


def goals(report: dict) -> dict:
    """Issue 17's goals: each time minus ``import jax`` against its bound (classical plan)."""
    base = report["import_jax_s"]
    plan = report["plan"]["classical"]["cache"]
    over = {
        "second_plan": plan["second_plan"] - base,
        "other_map_same_bucket": plan["other_map_same_bucket"] - base,
        "second_demo": report["demo"]["second_demo"] - base,
    }
    return {
        key: {"over_import_s": value, "bound_s": GOALS_S[key], "met": value <= GOALS_S[key]}
        for key, value in over.items()
    }


def print_tables(report: dict) -> None:
    print(
        f"import jax {report['import_jax_s']:.2f} s, gapjax --help {report['gapjax_help_s']:.2f} s"
    )
    for planner, runs in report["plan"].items():
        for mode, times in runs.items():
            cells = ", ".join(f"{key} {value:.2f} s" for key, value in times.items())
            print(f"plan {planner:9s} {mode:8s}: {cells}")
    print("demo: " + ", ".join(f"{k} {v:.2f} s" for k, v in report["demo"].items()))
    print("padding (per query, padded / own size):")
    for row in report["padding"]:
        print(
            f"  {row['map']:24s} {row['shape']} -> {row['bucket']} {row['planner']:9s} "
            f"{row['per_query_s'] * 1e3:8.2f} ms -> {row['per_query_padded_s'] * 1e3:8.2f} ms "
            f"(x{row['ratio']:.2f}) same: {row['same_results']}"
        )
    print("goals:", json.dumps(report["goals"]))


if __name__ == "__main__":
    main()
