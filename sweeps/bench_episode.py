"""Benchmark of closed-loop episodes (issue 14): the local loop's throughput, and whole
episodes (global half included) per minute on 30 x 30 scenarios.

Part 1 (loop): one generated narrow-gap scenario, 300 control steps x 4,097 samples x 20
horizon steps (``chunk_steps = max_steps``: every step runs, none skipped after the end),
float32. Timed: one episode (`gapjax.episode.run_episode`), a vmapped batch of 16
(`run_episodes`), and two processes at once, each pinned to one core, each running batches
of 16 (episodes per second over both). The peer: the vectorized numpy DWA scorer
(`gapjax.testing.local.reference_scores`) for one step, times 300 (scoring only: an estimate
of a numpy loop's episode from below).

Part 2 (pipeline): 96 generated scenarios with the default `EpisodeConfig` (step budget
1,000, episodes end when they arrive, collide or stall), the gap pipeline: the scenarios
drawn first (untimed), then the global half per scenario (gap map, A*, pruning, trajectory
QP: `prepare_episode`) and the episodes through 16 vmapped slots, each refilled with the next
episode as its own ends (`gapjax.episode.run_in_batches`), in two processes at once, each
pinned to one core (48 scenarios each, after a warm-up of the same on 48 other scenarios,
which compiles). Reported: episodes per minute, the cost split (global half, of which QP,
local loop), and the compiles of the warm-up and those left in the timed part.

Every process runs with XLA's YNN fusions off (`gapjax.core.xla.NO_YNN_FUSION`); a pinned
child's XLA runs one thread. Writes ``sweeps/results/bench_episode.json``.

Usage: python sweeps/bench_episode.py [--quick] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import time

from gapjax.core.xla import NO_YNN_FUSION, add_xla_flag


def _pin_child() -> None:
    """Pins a child (``GAPJAX_BENCH_SHARE`` set) to one core, where the platform can, before
    JAX starts its backend: its XLA then runs one thread, and the two children do not compete
    for both cores."""
    share = os.environ.get("GAPJAX_BENCH_SHARE")
    cores = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    if share is not None and len(cores) >= 2:
        os.sched_setaffinity(0, {cores[int(share) % len(cores)]})


_pin_child()
add_xla_flag(NO_YNN_FUSION)  # before JAX starts its backend

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from gapjax.episode import (  # noqa: E402
    EpisodeConfig,
    pipeline_weights,
    prepare_episode,
    run_episode,
    run_episodes,
    run_in_batches,
    stack_episodes,
)
from gapjax.local import DWAConfig  # noqa: E402
from gapjax.maps.generators import narrow_gap_scenarios  # noqa: E402
from gapjax.testing.bench import (  # noqa: E402
    machine,
    median_time_s,
    script_parser,  # noqa: E402
    write_report,
)
from gapjax.testing.local import reference_scores  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
GOAL_LOOP_EPISODES_PER_S = 20.0  # issue 14: 300 x 4,096 x 20 episodes, both cores
GOAL_PIPELINE_EPISODES_PER_MIN = 1000.0  # issue 14: 30 x 30 scenarios, global half included
GOAL_SUCCESS = 0.95  # issue 14: gap pipeline on generated narrow gaps, zero collisions
BATCH_LOOP, BATCH_PIPELINE = 16, 16
PIPELINE_SHARE = 48  # scenarios per child in part 2


def loop_config(quick: bool) -> EpisodeConfig:
    steps = 40 if quick else 300
    dwa = DWAConfig(num_v=16, num_w=16) if quick else DWAConfig(num_v=64, num_w=64)
    return EpisodeConfig(dwa=dwa, max_steps=steps, chunk_steps=steps)


def _prepare(scenarios, config: EpisodeConfig):
    """The gap pipeline's prepared episodes of ``scenarios``."""
    out = []
    for s in scenarios:
        start, goal, yaw = np.asarray(s.start_ij), np.asarray(s.goal_ij), float(s.start_yaw)
        out.append(prepare_episode(s.grid, start, goal, yaw, "gap", config))
    return out


def _prepared(count: int, seed: int, config: EpisodeConfig):
    """The gap pipeline's prepared episodes of ``count`` generated scenarios."""
    return _prepare(narrow_gap_scenarios(seed, count), config)


def _timed(fn, repeats: int) -> float:
    """Median seconds of ``fn`` after one warm-up call, blocking on its results."""
    jax.block_until_ready(fn())
    return median_time_s(lambda: jax.block_until_ready(fn()), repeats)


def loop_part(quick: bool) -> dict:
    """One episode, a batch of 16, and the numpy scorer's estimate, in this process."""
    config = loop_config(quick)
    batch_of = _prepared(BATCH_LOOP // 2, 3, config)  # the batch: 2 x these 8 scenarios
    one = batch_of[0]
    weights = pipeline_weights("gap", jnp.float32)
    t0 = time.perf_counter()
    run_episode.lower(one.world, one.reference, one.config, weights).compile()
    compile_one = time.perf_counter() - t0
    single = _timed(lambda: run_episode(one.world, one.reference, one.config, weights), 3)
    worlds, refs = stack_episodes(batch_of * 2)
    t0 = time.perf_counter()
    run_episodes.lower(worlds, refs, one.config, weights).compile()
    compile_batch = time.perf_counter() - t0
    batch = _timed(lambda: run_episodes(worlds, refs, one.config, weights), 2)
    # the numpy peer: one scoring step at the start state, times the episode's steps
    world = jax.tree.map(np.asarray, one.world)
    state = np.array([*np.asarray(one.reference.start_xy), float(one.reference.start_yaw), 0, 0])
    subgoal = np.asarray(one.reference.subgoals_xy[0], float)
    numpy_weights = type(weights)(*(float(x) for x in weights))
    t0 = time.perf_counter()
    for _ in range(3):
        reference_scores(state, subgoal, world, numpy_weights, one.config.robot, one.config.dwa)
    numpy_step = (time.perf_counter() - t0) / 3
    return {
        "steps": config.max_steps,
        "samples": config.dwa.num_samples,
        "horizon_steps": config.dwa.horizon_steps,
        "compile_single_s": compile_one,
        "compile_batch_s": compile_batch,
        "single_s": single,
        "batch": BATCH_LOOP,
        "batch_s_per_episode": batch / BATCH_LOOP,
        "numpy_step_s": numpy_step,
        "numpy_episode_s_estimate": numpy_step * config.max_steps,
        "ratio_numpy_vs_single": numpy_step * config.max_steps / single,
    }


def loop_child(quick: bool, batches: int) -> dict:
    """A child's share of the two-process run: ``batches`` batches of 16, timed together."""
    config = loop_config(quick)
    prepared = _prepared(BATCH_LOOP // 2, 3, config) * 2
    worlds, refs = stack_episodes(prepared)
    weights = pipeline_weights("gap", jnp.float32)
    jax.block_until_ready(run_episodes(worlds, refs, prepared[0].config, weights))
    t0 = time.perf_counter()
    for _ in range(batches):
        jax.block_until_ready(run_episodes(worlds, refs, prepared[0].config, weights))
    return {"episodes": batches * BATCH_LOOP, "s": time.perf_counter() - t0}


class _Compiles:
    """Counts XLA compiles (and their seconds) from the moment it is made."""

    def __init__(self):
        self.count, self.seconds = 0, 0.0
        jax.monitoring.register_event_duration_secs_listener(self._heard)

    def _heard(self, event: str, seconds: float, **_) -> None:
        if event == "/jax/core/compile/backend_compile_duration":
            self.count, self.seconds = self.count + 1, self.seconds + seconds


def pipeline_child(quick: bool, share: int) -> dict:
    """A child's share of part 2: ``share`` scenarios, global half then batched episodes,
    after a warm-up on ``share`` other scenarios (compiles the episode batch and most of the
    global half's shape buckets; the compiles still left in the timed part are counted)."""
    config = EpisodeConfig(dwa=DWAConfig(num_v=16, num_w=16)) if quick else EpisodeConfig()
    weights = pipeline_weights("gap", jnp.float32)
    compiles = _Compiles()
    t0 = time.perf_counter()
    warm = _prepared(share, 5, config)  # other scenarios
    run_in_batches(warm, weights, BATCH_PIPELINE)
    warm_s, warm_compiles = time.perf_counter() - t0, (compiles.count, compiles.seconds)
    offset = int(os.environ.get("GAPJAX_BENCH_SHARE", "0"))
    scenarios = narrow_gap_scenarios(4, 2 * share)[offset * share : (offset + 1) * share]
    compiles.count, compiles.seconds = 0, 0.0
    t0 = time.perf_counter()
    prepared = _prepare(scenarios, config)
    global_wall = time.perf_counter() - t0
    global_compiles = (compiles.count, compiles.seconds)
    t1 = time.perf_counter()
    episodes = run_in_batches(prepared, weights, BATCH_PIPELINE)
    local_s = time.perf_counter() - t1
    success = sum(int(e.metrics.success) for e in episodes)
    steps = [int(e.metrics.steps) for e in episodes]
    return {
        "episodes": share,
        "s": time.perf_counter() - t0,
        "global_wall_s": global_wall,
        "global_s": sum(p.global_s for p in prepared),
        "qp_s": sum(p.qp_s for p in prepared),
        "global_compiles": global_compiles[0],
        "global_compile_s": global_compiles[1],
        "local_s": local_s,
        "local_compiles": compiles.count - global_compiles[0],
        "warm_s": warm_s,
        "warm_compiles": warm_compiles[0],
        "warm_compile_s": warm_compiles[1],
        "success": success,
        "mean_steps": statistics.mean(steps),
        "max_steps": max(steps),
    }


def two_processes(mode: str, quick: bool, amount: int) -> dict:
    """Runs two children at once, each pinned to a core; episodes per second over both."""
    env = dict(os.environ)
    children = []
    t0 = time.perf_counter()
    for share in range(2):
        env_k = dict(env, GAPJAX_BENCH_SHARE=str(share))
        args = [sys.executable, __file__, f"--{mode}-child", str(amount)]
        args += ["--quick"] if quick else []
        children.append(subprocess.Popen(args, env=env_k, stdout=subprocess.PIPE, text=True))
    results = [json.loads(c.communicate()[0].splitlines()[-1]) for c in children]
    wall = time.perf_counter() - t0
    if any(c.returncode for c in children):
        raise RuntimeError(f"a {mode} child failed")
    episodes = sum(r["episodes"] for r in results)
    slowest = max(r["s"] for r in results)  # the timed parts ran at the same time
    return {
        "children": results,
        "episodes": episodes,
        "wall_s": wall,
        "timed_s": slowest,
        "episodes_per_s": episodes / slowest,
    }


def main(argv=None) -> dict:
    parser = script_parser(__doc__, ROOT / "sweeps" / "results", quick="smoke size")
    parser.add_argument("--loop-child", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--pipeline-child", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.loop_child:
        print(json.dumps(loop_child(args.quick, args.loop_child)))
        return {}
    if args.pipeline_child:
        print(json.dumps(pipeline_child(args.quick, args.pipeline_child)))
        return {}
    t0 = time.perf_counter()
    report = {"quick": args.quick, "machine": machine()}
    report["loop"] = loop_part(args.quick)
    report["loop_two_processes"] = two_processes("loop", args.quick, 1 if args.quick else 4)
    pipeline = two_processes("pipeline", args.quick, 2 if args.quick else PIPELINE_SHARE)
    per_min = 60 * pipeline["episodes_per_s"]
    pipeline["episodes_per_min"] = per_min
    report["pipeline_two_processes"] = pipeline
    hybrid = ROOT / "sweeps" / "results" / "paper_hybrid" / "summary.json"  # gapjax sweep's
    success = None
    if hybrid.exists():
        (gap,) = [g for g in json.loads(hybrid.read_text())["groups"] if g["pipeline"] == "gap"]
        success = {"rate": gap["success_rate"], "collisions": gap["collisions"]}
    loop_rate = report["loop_two_processes"]["episodes_per_s"]
    report["goals"] = {
        "loop_episodes_per_s": loop_rate,
        "loop_goal_met": loop_rate >= GOAL_LOOP_EPISODES_PER_S,
        "pipeline_episodes_per_min": per_min,
        "pipeline_goal_met": per_min >= GOAL_PIPELINE_EPISODES_PER_MIN,
        "success_from_paper_hybrid": success,
        "success_goal_met": None
        if success is None
        else success["rate"] >= GOAL_SUCCESS and success["collisions"] == 0,
    }
    report["wall_s"] = time.perf_counter() - t0
    print(json.dumps({k: report[k] for k in ("loop", "goals")}, indent=1))
    write_report(report, args.out, "bench_episode.json")
    return report


if __name__ == "__main__":
    main()
