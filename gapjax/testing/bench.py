"""The small harness the benchmark scripts (``sweeps/bench_*.py``) and the studies share:
timing (median and interleaved wall times), the machine a results file records, result
files, child processes; and the targets the issues set and the names of search-engine
variants."""

from __future__ import annotations

import argparse
import json
import pathlib
import statistics
import subprocess
import time

from gapjax.search import AStarConfig
from gapjax.sweep.stats import BOOTSTRAP_DRAWS, bootstrap_interval  # noqa: F401  (re-exported)

# Issue 4, gap mode: <= 50% of the classical search's closed cells at <= 2% longer paths.
GOAL_EXPANDED_RATIO = 0.5
GOAL_LENGTH_RATIO = 1.02


def speed_goal_ratio(shape) -> float | None:
    """Issue 4's throughput goal (gapjax / scipy time): <= 1 up to 64 x 64, <= 2 on 256 x 256
    and 512 x 512; other sizes have none."""
    if shape[0] * shape[1] <= 64 * 64:
        return 1.0
    return 2.0 if tuple(shape) in ((256, 256), (512, 512)) else None


def parse_variants(text: str) -> list[tuple[str, float, int | None, int | None]]:
    """``engine:band[:tile[:capacity]],...`` -> [(engine, band, tile, capacity)], None where
    not given."""
    out = []
    for item in text.split(","):
        engine, band, *tiling = item.split(":")
        tile, capacity = ([int(x) for x in tiling] + [None, None])[:2]
        out.append((engine, float(band), tile, capacity))
    return out


def variant_config(engine: str, band: float, tile: int | None, capacity: int | None, shape):
    """The search settings of one ``engine:band[:tile[:capacity]]`` variant on a grid of
    ``shape`` (tiles: ``tile`` rounds per visit, ``capacity`` tiles per iteration, default 8).
    The search alone: ``expanded`` not counted (the peers count nothing either)."""
    tiles = {}
    if tile is not None:
        tiles = {"tile": tile, "local_steps": tile, "tile_capacity": capacity or 8}
    return AStarConfig(engine=engine, band=band, path_capacity=4 * sum(shape), **tiles)


def variant_key(config: AStarConfig) -> str:
    """JSON key of a variant: engine, band and (for the tiled relaxation) tile side and
    tiles per iteration."""
    tile = f"_t{config.tile}_c{config.tile_capacity}" if config.engine == "relax_tiled" else ""
    return f"{config.engine}_b{config.band:g}{tile}"


def script_parser(doc: str, results, quick: str | None = None) -> argparse.ArgumentParser:
    """The argument parser of a benchmark or study script: described by the first line of
    its docstring ``doc``, with ``--out`` (the folder of its results file, ``results`` by
    default) and, when ``quick`` names a smoke size, ``--quick`` (its help text)."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument(
        "--out", type=pathlib.Path, default=pathlib.Path(results), help="results folder"
    )
    if quick is not None:
        parser.add_argument("--quick", action="store_true", help=quick)
    return parser


def call_times_s(fn, repeats: int) -> list[float]:
    """Wall seconds of ``repeats`` calls of ``fn()`` (no warm-up; block on jax results inside
    ``fn``)."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return times


def median_time_s(fn, repeats: int) -> float:
    """The median of `call_times_s`."""
    return statistics.median(call_times_s(fn, repeats))


def interleaved_medians_s(fns: dict, repeats: int) -> dict:
    """{name: median wall seconds} of each callable of ``fns``, called in turn ``repeats``
    times, so that all of them see the same machine load (the way peers are compared)."""
    times = {name: [] for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            start = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - start)
    return {name: statistics.median(values) for name, values in times.items()}


def machine() -> dict:
    """What the benchmark ran on: CPU model, core count, platform and JAX version (the CPU
    under these machines changes between runs, so every results file records it)."""
    import os
    import platform

    import jax

    from gapjax.sweep.provenance import cpu_model

    return {
        "cpu": cpu_model(),
        "cores": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "jax": jax.__version__,
        "device": jax.devices()[0].device_kind,
    }


def write_report(report: dict, folder, name: str) -> pathlib.Path:
    """Writes ``report`` as indented JSON to ``folder / name`` (the folder made if needed)
    and returns the path."""
    path = pathlib.Path(folder) / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(report, indent=1) + "\n")
    return path


def run_json_child(argv: list[str], label: str):
    """Runs ``argv`` (a study's child process) and returns the JSON of its last stdout line;
    raises RuntimeError with the end of its stderr when it fails."""
    child = subprocess.run(argv, capture_output=True, text=True)
    if child.returncode != 0:
        raise RuntimeError(f"{label} failed:\n{child.stderr[-3000:]}")
    return json.loads(child.stdout.splitlines()[-1])
