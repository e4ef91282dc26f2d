"""Benchmark of one DWA control step (issue 13): gapjax's jitted scoring of every (v, w) sample
against a vectorized numpy scorer and a PythonRobotics-style per-sample loop, on the same
inputs.

Part 1 (speed): a 200 x 200 map (a crop of MovingAI's Berlin_1_256 at 5 cm per cell, 10 m x
10 m), one robot state in free space; 100 x 100 samples (+ the current command) x 30 horizon
points. gapjax runs `gapjax.local.dwa_step` (compile excluded and reported); the numpy
reference (`gapjax.testing.local.reference_scores`) runs the same step vectorized; the loop
(`loop_scores`) runs 101 samples one at a time and is scaled to the sample count. Both peers
and gapjax must choose the same sample (exactness, float64). Also timed: 1,024 and 4,096
samples, horizons 10-60, float32 against float64, and the gap term's cost (the same step with
the map's gap regions against none).

Part 2 (readings, ``--readings``): Eq 11's two rewards ("bounded", "reciprocal") in closed
loop on generated narrow-gap scenarios: the gap pipeline's global plan, its waypoints as
sub-goals, DWA steps until arrival, collision or 400 steps. Seeds 0-19 are where the default
was chosen; seeds 100-139 are reported as fresh scenarios.

Usage: python sweeps/bench_local.py [--quick] [--readings] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import pathlib
import statistics
import time

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.episode import PipelineConfig, gap_config_for, plan_global
from gapjax.gaps import gap_map
from gapjax.local import (
    DWAConfig,
    DWAWeights,
    RobotConfig,
    RobotState,
    advance,
    clearance_at,
    dwa_step,
    local_world,
)
from gapjax.maps import NarrowGapConfig, cell_to_world, load_map, make_grid, narrow_gap_walls
from gapjax.testing.bench import machine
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
    with_gaps, without = local_world(grid, gaps, dtype), local_world(grid, None, dtype)
    clearance = np.asarray(with_gaps.clearance_m)
    rows, cols = np.nonzero(clearance > 1.0)
    pick = len(rows) // 2
    xy = cell_to_world(grid, np.array([rows[pick], cols[pick]], float))
    state = RobotState.make(xy, 0.7, 0.5, 0.1, dtype=dtype)
    subgoal = jnp.asarray(xy + np.array([4.0, 2.5]), dtype)
    return grid, with_gaps, without, state, subgoal


def _median_s(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def time_gapjax(state, subgoal, world, weights, config, repeats: int) -> dict:
    """Compile and median step time of `dwa_step` (and its result)."""
    start = time.perf_counter()
    result = jax.block_until_ready(dwa_step(state, subgoal, world, weights, ROBOT, config))
    compile_s = time.perf_counter() - start

    def call():
        jax.block_until_ready(dwa_step(state, subgoal, world, weights, ROBOT, config))

    step_s = _median_s(call, repeats)
    sample_steps = config.num_samples * config.horizon_steps
    return {
        "samples": config.num_samples,
        "horizon_steps": config.horizon_steps,
        "compile_s": compile_s,
        "step_s": step_s,
        "sample_steps_per_s": sample_steps / step_s,
        "index": int(result.index),
    }


def _numpy_inputs(state, subgoal, world, weights):
    ends = (*np.asarray(state.xy, float), float(state.yaw), float(state.v), float(state.w))
    numpy_weights = DWAWeights(*(float(x) for x in weights))
    return ends, np.asarray(subgoal, float), jax.tree.map(np.asarray, world), numpy_weights


def speed_part(quick: bool) -> dict:
    repeats = 5 if quick else 25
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
                start = time.perf_counter()
                ref = reference_scores(*args, ROBOT, config)
                numpy_s = time.perf_counter() - start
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
    out["sizes"] = _size_rows(quick)
    return out


def _size_rows(quick: bool) -> list[dict]:
    """Sample counts (1,024, 4,096) and horizons (10-60) in float32."""
    _, world, _, state, subgoal = bench_inputs(jnp.float32)
    weights = DWAWeights.paper(jnp.float32)
    grids = [(8, 8)] if quick else [(32, 32), (64, 64), (100, 100)]
    horizons = [10] if quick else [10, 20, 30, 60]
    rows = []
    for num_v, num_w in grids:
        for steps in horizons:
            config = DWAConfig(num_v=num_v, num_w=num_w, horizon_steps=steps, horizon_s=3.0)
            rows.append(time_gapjax(state, subgoal, world, weights, config, 5 if quick else 15))
    return rows


# ------------------------------------------------------------------------------ readings
@jax.jit
def _move(state, v, w, world):
    """The state after one control period, and its clearance [m] (robot radius not taken)."""
    state = advance(state, v, w, ROBOT.dt)
    return state, clearance_at(world, state.xy)


def closed_loop(scenario, reward: str, max_steps: int = 400) -> dict:
    """One episode in Python: the gap pipeline's waypoints as sub-goals, DWA steps."""
    grid = scenario.grid
    plan = plan_global(grid, scenario.start_ij, scenario.goal_ij, PipelineConfig(pipeline="gap"))
    waypoints = cell_to_world(grid, np.asarray(plan.waypoints_ij(), float))
    if len(waypoints) < 2:
        return {"status": "no_plan"}
    gaps = gap_map(grid.occupied, gap_config_for(grid, ROBOT))
    world = local_world(grid, gaps)
    config = DWAConfig(num_v=32, num_w=32, gap_reward=reward)
    weights = DWAWeights.paper(jnp.float64)
    start = np.asarray(waypoints[0])
    heading = np.arctan2(*(waypoints[1] - start)[::-1])
    state = RobotState.make(start, heading, 0.0, 0.0)
    target = 1
    for step in range(max_steps):
        xy = np.asarray(state.xy)
        while target < len(waypoints) - 1 and np.linalg.norm(waypoints[target] - xy) < 0.5:
            target += 1
        if np.linalg.norm(waypoints[-1] - xy) <= config.goal_tolerance_m:
            return {"status": "arrived", "steps": step}
        result = dwa_step(state, jnp.asarray(waypoints[target]), world, weights, ROBOT, config)
        state, clearance = _move(state, result.v, result.w, world)
        if float(clearance) <= ROBOT.radius_m:
            return {"status": "collision", "steps": step + 1}
    return {"status": "timeout", "steps": max_steps}


def readings(quick: bool) -> dict:
    """Closed-loop arrival of the two Eq 11 rewards (chosen on seeds 0-19, reported on 100+)."""
    config = NarrowGapConfig(num_walls=3, gap_multiple=2.0)
    sets = {"choice": range(0, 4 if quick else 20), "fresh": range(100, 104 if quick else 140)}
    out = {}
    for name, seeds in sets.items():
        scenarios = []
        for seed in seeds:
            scenario, ok = narrow_gap_walls(jax.random.key(seed), config)
            if bool(ok):
                scenarios.append(scenario)
        for reward in ("bounded", "reciprocal"):
            runs = [closed_loop(s, reward) for s in scenarios]
            statuses = [r["status"] for r in runs]
            steps = [r["steps"] for r in runs if r["status"] == "arrived"]
            out[f"{name}_{reward}"] = {
                "episodes": len(runs),
                "arrived": statuses.count("arrived"),
                "collisions": statuses.count("collision"),
                "timeouts": statuses.count("timeout"),
                "steps_median": float(np.median(steps)) if steps else None,
            }
    return out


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
    print("goals:", report["goals"])
    if "readings" in report:
        print("\nEq 11 rewards in closed loop:", json.dumps(report["readings"], indent=1))


def goals(speed: dict) -> dict:
    """Issue 13's goals from this run (10,000 x 30, float32 for the time; exactness float64)."""
    rows = {(r["dtype"], r["scorer"]): r for r in speed["rows"]}
    fast = rows[("float32", "gap")]
    exact = [r["exact"] for r in speed["rows"] if "exact" in r]
    ratio = rows[("float64", "gap")]["ratio_numpy"]
    return {
        "step_ms_float32": fast["step_s"] * 1e3,
        "step_le_1ms": bool(fast["step_s"] * 1e3 <= GOAL_MS),
        "exact": bool(all(exact)),
        "ratio_numpy_float64": ratio,
        "ratio_numpy_float32": rows[("float64", "gap")]["numpy_s"] / fast["step_s"],
        "ge_10x_numpy": bool(ratio >= GOAL_NUMPY_RATIO),
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smoke size")
    parser.add_argument("--readings", action="store_true", help="also the closed-loop rewards")
    parser.add_argument("--out", default=str(ROOT / "sweeps" / "results"))
    args = parser.parse_args(argv)
    jax.config.update("jax_enable_x64", True)  # float64 for the exactness rows; float32 too
    t0 = time.perf_counter()
    report = {"quick": args.quick, "machine": machine()}
    report["speed"] = speed_part(args.quick)
    report["goals"] = goals(report["speed"])
    if args.readings:
        report["readings"] = readings(args.quick)
    report["wall_s"] = time.perf_counter() - t0
    print_tables(report)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_local.json").write_text(json.dumps(report, indent=1))
    return report


if __name__ == "__main__":
    main()
