"""Benchmark of one DWA control step (issue 13): gapjax's jitted scoring of every (v, w) sample
against a vectorized numpy scorer and a PythonRobotics-style per-sample loop, on the same
inputs.

Part 1 (speed): a 200 x 200 map (a crop of MovingAI's Berlin_1_256 at 5 cm per cell, 10 m x
10 m), one robot state in free space; 100 x 100 samples (+ the current command) x 30 horizon
points. gapjax runs `gapjax.local.dwa_step` (compile excluded and reported); the numpy
reference (`gapjax.testing.local.reference_scores`) runs the same step vectorized; the loop
(`loop_scores`) runs 101 samples one at a time and is scaled to the sample count. Times are
medians: of 100 calls for gapjax (40 in the size table; minima are reported too), of 5 for the
numpy scorer. The goal's pair (the float32 gap step and the float64 numpy scorer) is also timed
in 10 alternating rounds, so that both see the same phases of a machine whose speed moves
within a run; the goals read that pair. Both peers
and gapjax must choose the same sample (exactness, float64). Also timed: 1,024 and 4,096
samples, horizons 10-60, float32 against float64, and the gap term's cost (the same step with
the map's gap regions against none).

The speed part runs twice: in this process (XLA's default flags) and in a child process with
XLA's YNN fusions off (``--xla_cpu_experimental_ynn_fusion_type=``, `gapjax.core.xla`), which
the ``gapjax dwa`` command sets for itself.

Usage: python sweeps/bench_local.py [--quick] [--out DIR]
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import pathlib
import statistics
import subprocess
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.core.xla import NO_YNN_FUSION, add_xla_flag
from gapjax.episode import gap_config_for
from gapjax.gaps import gap_map
from gapjax.local import DWAConfig, DWAWeights, RobotConfig, RobotState, dwa_step, local_world
from gapjax.maps import cell_to_world, load_map, make_grid
from gapjax.testing.bench import call_times_s, machine, script_parser, write_report
from gapjax.testing.local import loop_scores, reference_scores

ROOT = pathlib.Path(__file__).resolve().parents[1]
BERLIN = ROOT / "tests" / "data" / "movingai" / "mapf" / "Berlin_1_256.map"
ROBOT = RobotConfig()
GOAL_MS = 1.0  # issue 13: one scoring call of 10,000 x 30 in <= 1 ms ...
GOAL_NUMPY_RATIO = 10.0  # ... and >= 10x the vectorized numpy scorer


def bench_inputs(dtype):
    """(grid, world with gap regions, world without, state, sub-goal) of the speed part."""
    occupied = np.asarray(load_map(BERLIN).occupied)[20:220, 20:220]
    grid = make_grid(occupied, 0.05)
    gaps = gap_map(grid.occupied, gap_config_for(grid, ROBOT))
    with_gaps = local_world(grid, gaps, dtype)
    without = with_gaps._replace(gap_valid=jnp.zeros_like(with_gaps.gap_valid))  # same shapes
    clearance = np.asarray(with_gaps.clearance_m)
    rows, cols = np.nonzero(clearance > 1.0)
    pick = len(rows) // 2
    xy = cell_to_world(grid, np.array([rows[pick], cols[pick]], float))
    state = RobotState.make(xy, 0.7, 0.5, 0.1, dtype=dtype)
    subgoal = jnp.asarray(xy + np.array([4.0, 2.5]), dtype)
    return grid, with_gaps, without, state, subgoal


def time_gapjax(state, subgoal, world, weights, config, repeats: int) -> dict:
    """Compile and median step time of `dwa_step` (and its result)."""
    start = time.perf_counter()
    result = jax.block_until_ready(dwa_step(state, subgoal, world, weights, ROBOT, config))
    compile_s = time.perf_counter() - start

    def call():
        jax.block_until_ready(dwa_step(state, subgoal, world, weights, ROBOT, config))

    times = call_times_s(call, repeats)
    step_s = statistics.median(times)
    sample_steps = config.num_samples * config.horizon_steps
    return {
        "samples": config.num_samples,
        "horizon_steps": config.horizon_steps,
        "compile_s": compile_s,
        "step_s": step_s,
        "step_s_min": min(times),
        "sample_steps_per_s": sample_steps / step_s,
        "index": int(result.index),
    }


def _numpy_inputs(state, subgoal, world, weights):
    ends = (*np.asarray(state.xy, float), float(state.yaw), float(state.v), float(state.w))
    numpy_weights = DWAWeights(*(float(x) for x in weights))
    return ends, np.asarray(subgoal, float), jax.tree.map(np.asarray, world), numpy_weights


def speed_part(quick: bool) -> dict:
    repeats = 5 if quick else 100
    size = (20, 20) if quick else (100, 100)
    steps = 10 if quick else 30
    out = {"rows": []}
    for dtype in (jnp.float64, jnp.float32):
        grid, world, no_gaps, state, subgoal = bench_inputs(dtype)
        weights = DWAWeights.paper(dtype)
        for scorer in ("gap", "pythonrobotics"):
            shape = {"num_v": size[0], "num_w": size[1], "horizon_steps": steps}
            config = DWAConfig(**shape, horizon_s=3.0, scorer=scorer)
            row = time_gapjax(state, subgoal, world, weights, config, repeats)
            row.update(dtype=jnp.dtype(dtype).name, scorer=scorer, world="gaps")
            out["rows"].append(row)
            if dtype == jnp.float64:
                args = _numpy_inputs(state, subgoal, world, weights)
                ref = reference_scores(*args, ROBOT, config)
                numpy_s = statistics.median(
                    call_times_s(
                        functools.partial(reference_scores, *args, ROBOT, config), 1 if quick else 5
                    )
                )
                row["numpy_s"], row["numpy_index"] = numpy_s, ref.choice
                tie = abs(ref.score[row["index"]] - ref.score[ref.choice]) <= 1e-9
                row["exact"] = bool(row["index"] == ref.choice or tie)
                row["ratio_numpy"] = numpy_s / row["step_s"]
                if scorer == "pythonrobotics":
                    few = {"num_v": 10, "num_w": 10, "horizon_steps": steps}
                    subset = DWAConfig(**few, horizon_s=3.0, scorer=scorer)
                    start = time.perf_counter()
                    loop_scores(*args, ROBOT, subset)
                    per_sample = (time.perf_counter() - start) / subset.num_samples
                    row["loop_s_scaled"] = per_sample * config.num_samples
                    row["loop_s_per_sample"] = per_sample
            if scorer == "gap":
                cost = time_gapjax(state, subgoal, no_gaps, weights, config, repeats)
                row["step_s_without_gaps"] = cost["step_s"]
    out["goal"] = interleaved_goal(quick)
    out["sizes"] = _size_rows(quick)
    return out


def interleaved_goal(quick: bool) -> dict:
    """The goal's two timings in alternating rounds, so that both see the same phases of the
    machine: per round, 20 calls of the float32 gap step and one of the float64 numpy scorer
    (10 rounds; 2 with ``quick``)."""
    size = (20, 20) if quick else (100, 100)
    config = DWAConfig(
        num_v=size[0], num_w=size[1], horizon_steps=10 if quick else 30, horizon_s=3.0
    )
    _, world, _, state, subgoal = bench_inputs(jnp.float32)
    weights = DWAWeights.paper(jnp.float32)

    def call():
        jax.block_until_ready(dwa_step(state, subgoal, world, weights, ROBOT, config))

    call()  # compiled outside the timing
    _, world64, _, state64, subgoal64 = bench_inputs(jnp.float64)
    args = _numpy_inputs(state64, subgoal64, world64, DWAWeights.paper(jnp.float64))
    numpy = functools.partial(reference_scores, *args, ROBOT, config)
    gapjax_times, numpy_times = [], []
    for _ in range(2 if quick else 10):
        gapjax_times += call_times_s(call, 20)
        numpy_times += call_times_s(numpy, 1)
    step_s, numpy_s = statistics.median(gapjax_times), statistics.median(numpy_times)
    return {
        "samples": config.num_samples,
        "horizon_steps": config.horizon_steps,
        "step_s": step_s,
        "step_s_min": min(gapjax_times),
        "numpy_s": numpy_s,
        "ratio_numpy": numpy_s / step_s,
    }


def _size_rows(quick: bool) -> list[dict]:
    """Sample counts (1,024, 4,096) and horizons (10-60) in float32."""
    _, world, _, state, subgoal = bench_inputs(jnp.float32)
    weights = DWAWeights.paper(jnp.float32)
    grids = [(20, 20)] if quick else [(32, 32), (64, 64), (100, 100)]  # quick: compiled already
    horizons = [10] if quick else [10, 20, 30, 60]
    rows = []
    for num_v, num_w in grids:
        for steps in horizons:
            config = DWAConfig(num_v=num_v, num_w=num_w, horizon_steps=steps, horizon_s=3.0)
            rows.append(time_gapjax(state, subgoal, world, weights, config, 5 if quick else 40))
    return rows


def no_ynn_child(quick: bool) -> dict:
    """The speed part again in a child process whose XLA runs without YNN fusions
    (`gapjax.core.xla.NO_YNN_FUSION`, a process flag read when JAX starts its backend)."""
    env = dict(os.environ)
    add_xla_flag(NO_YNN_FUSION, env)
    args = [sys.executable, __file__, "--speed-child"] + (["--quick"] if quick else [])
    child = subprocess.run(args, env=env, capture_output=True, text=True, check=True)
    return json.loads(child.stdout.splitlines()[-1])


def print_tables(report: dict) -> None:
    print("\nDWA step (median ms; ratios: peer time / gapjax time)")
    head = ("dtype", "scorer", "samples", "steps", "gapjax ms", "numpy ms", "x numpy")
    head += ("loop ms", "exact", "no gaps ms")
    print("  ".join(head))
    nan = float("nan")
    for r in report["speed"]["rows"]:
        cells = (
            r["dtype"],
            r["scorer"],
            r["samples"],
            r["horizon_steps"],
            f"{r['step_s'] * 1e3:.3f}",
            f"{r.get('numpy_s', nan) * 1e3:.2f}",
            f"{r.get('ratio_numpy', nan):.1f}",
            f"{r.get('loop_s_scaled', nan) * 1e3:.0f}",
            r.get("exact", "-"),
            f"{r.get('step_s_without_gaps', nan) * 1e3:.3f}",
        )
        print("  ".join(str(c) for c in cells))
    print("\nfloat32, scorer gap: samples x horizon -> ms")
    for r in report["speed"]["sizes"]:
        rate = r["sample_steps_per_s"] / 1e6
        size = f"{r['samples']:>6} x {r['horizon_steps']:>3}"
        print(f"  {size}: {r['step_s'] * 1e3:7.3f} ms ({rate:.0f} M sample-steps/s)")
    goal = report["speed"]["goal"]
    print(
        f"goal pair, alternating rounds: {goal['step_s'] * 1e3:.3f} ms (min"
        f" {goal['step_s_min'] * 1e3:.3f}), numpy {goal['numpy_s'] * 1e3:.2f} ms"
    )
    print("goals:", report["goals"])


def goals(speed: dict) -> dict:
    """Issue 13's goals from this run: 10,000 x 30 in float32, its time and its ratio to the
    float64 numpy scorer from the interleaved rounds (`interleaved_goal`); exactness in
    float64."""
    goal = speed["goal"]
    exact = [r["exact"] for r in speed["rows"] if "exact" in r]
    return {
        "step_ms_float32": goal["step_s"] * 1e3,
        "step_min_ms_float32": goal["step_s_min"] * 1e3,
        "step_le_1ms": bool(goal["step_s"] * 1e3 <= GOAL_MS),
        "exact": bool(all(exact)),
        "ratio_numpy_float32": goal["ratio_numpy"],
        "ge_10x_numpy": bool(goal["ratio_numpy"] >= GOAL_NUMPY_RATIO),
    }


def main(argv=None):
    parser = script_parser(__doc__, ROOT / "sweeps" / "results", quick="smoke size")
    parser.add_argument("--speed-child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    jax.config.update("jax_enable_x64", True)  # float64 for the exactness rows; float32 too
    if args.speed_child:
        print(json.dumps(speed_part(args.quick)))
        return None
    t0 = time.perf_counter()
    report = {"quick": args.quick, "machine": machine(), "xla_flags": os.environ.get("XLA_FLAGS")}
    report["speed"] = speed_part(args.quick)
    report["goals"] = goals(report["speed"])
    report["no_ynn"] = {"flag": NO_YNN_FUSION, "speed": no_ynn_child(args.quick)}
    report["no_ynn"]["goals"] = goals(report["no_ynn"]["speed"])
    report["wall_s"] = time.perf_counter() - t0
    print_tables(report)
    print("\nwith YNN fusions off:")
    print_tables({"speed": report["no_ynn"]["speed"], "goals": report["no_ynn"]["goals"]})
    write_report(report, args.out, "bench_local.json")
    return report


if __name__ == "__main__":
    main()
