"""Benchmark of the global planner (issue 4): gapjax wavefront A* vs scipy, pyastar2d,
networkx and pathfinding on shared MovingAI maps, and gap vs classical mode on 30 x 30
paper-like scenarios.

Usage: python sweeps/bench_global.py [--quick] [--out DIR] [--part all|maps|gap]

Part 1 (MovingAI): for each map, the same scen queries go to every planner. gapjax runs one
query per jitted call ("single") and all queries in one vmapped call ("batch", time / query);
compilation is timed separately. scipy.sparse.csgraph.dijkstra gets the grid graph prebuilt
(not timed) and is exact; pyastar2d cuts corners (not exact, length reported); networkx A*
and pathfinding run a subset of the queries on big maps. Ratios are gapjax time / peer time
(> 1: gapjax slower), measured in the same run. Engines: "full" and "tiled" (best-first
wavefronts, band b), "relax" (every cell relaxed per iteration, exact integer costs) and
"relax_tiled" (the same relaxation on active tiles of t cells, c tiles per iteration,
``relax_tiled:band:t[:c]``, c = 8 unless given).

Speed goal (issue 4, JSON ``speed_goal`` per map): the classical planner's default engine
(`gapjax.search.default_config`: "relax" up to 64 x 64, "relax_tiled" above) as a
`lax.map` batch and
scipy's loop over the same queries are timed in turn over several rounds (medians), since
this machine's speed drifts between the phases of a run, on one thread and on two; the goal
is a ratio <= 1 up to 64 x 64 and <= 2 on 256 x 256 and 512 x 512.

Part 1b (planners): both planners through `gapjax.plan_queries` with its
defaults (the settings of ``gapjax plan``) on the same queries: time per query, cells closed
and lengths of the gap planner relative to the classical one.

Part 2 (paper-like): the paper's four reconstructed scenarios plus generated narrow-gap walls
and random fields (30 x 30): ``expanded`` (`gapjax.search.best_first`: the same rule for both
planners) and grid path length of each gap-mode preset run by the best-first engine, relative
to the classical octile A* on the same query, and whether the issue-4 target holds
(``goal_met``: expanded <= 50% of classical at <= 2% longer paths, on each paper scenario and
for the median over all queries). Presets with Eq 6 run the full-grid engine at band 0 and
report its own ``closed`` (ties closed together): Eq 6's weight changes while the search
runs, so no best-first count exists for them. The coefficients of these presets were chosen
on these queries; ``sweeps/gap_search_study.py`` reports on maps they never saw.

Part 1's timings are the search alone (``expanded`` not counted; the peers count nothing).
``--part gap|planners|maps --merge`` keeps the other parts of an existing results file.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import pathlib
import statistics
import subprocess
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.testing import grid_graph, heapq_astar, scipy_distances
from gapjax.testing.bench import (
    GOAL_EXPANDED_RATIO,
    GOAL_LENGTH_RATIO,
    machine,
    parse_variants,
    script_parser,
    speed_goal_ratio,
    variant_config,
    variant_key,
)

SQRT2 = math.sqrt(2.0)
ROOT = pathlib.Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "movingai"
FULL_MAPS = (
    ("mapf/random-32-32-20.map", "mapf/random-32-32-20-random-1.scen", 64),
    ("mapf/maze-32-32-2.map", "mapf/maze-32-32-2-random-1.scen", 64),
    ("mapf/random-64-64-10.map", "mapf/random-64-64-10-random-1.scen", 32),
    ("mapf/den312d.map", "mapf/den312d-random-1.scen", 32),
    ("mapf/maze-128-128-2.map", "mapf/maze-128-128-2-random-1.scen", 8),
    ("single/Boston_0_256.map", "single/Boston_0_256.map.scen", 8),
    ("single/random512-40-5.map", "single/random512-40-5.map.scen", 4),
)
QUICK_MAPS = (("mapf/random-32-32-20.map", "mapf/random-32-32-20-random-1.scen", 4),)
SLOW_PEER_QUERIES = 4  # networkx / pathfinding queries per map (pure Python)
FULL_ENGINE_MAX_CELLS = (10_000, 70_000)  # full-grid engine: band 0 / band > 0 map sizes


# ------------------------------------------------------------------------------ peers
def run_scipy(graph, occ, start, goal):
    """scipy's Dijkstra from ``start`` (the whole distance field), read at ``goal``."""
    return float(scipy_distances(graph, occ.shape, start)[tuple(goal)])


def path_length(path):
    steps = np.abs(np.diff(np.asarray(path), axis=0))
    return float(np.sum(np.where(steps.sum(1) == 2, SQRT2, 1.0)))


def run_pyastar(weights, start, goal):
    import pyastar2d

    path = pyastar2d.astar_path(weights, tuple(start), tuple(goal), allow_diagonal=True)
    return math.inf if path is None else path_length(path)


def nx_graph(occ):
    import networkx as nx

    coo = grid_graph(occ).tocoo()
    graph = nx.DiGraph()
    w = occ.shape[1]
    for s, d, c in zip(coo.row, coo.col, coo.data, strict=True):
        graph.add_edge(divmod(int(s), w), divmod(int(d), w), weight=float(c))
    return graph


def run_networkx(graph, start, goal):
    import networkx as nx

    def octile(a, b):
        dr, dc = abs(a[0] - b[0]), abs(a[1] - b[1])
        return max(dr, dc) + (SQRT2 - 1) * min(dr, dc)

    return float(nx.astar_path_length(graph, tuple(start), tuple(goal), octile, "weight"))


def run_pathfinding(occ, start, goal):
    from pathfinding.core.diagonal_movement import DiagonalMovement
    from pathfinding.core.grid import Grid
    from pathfinding.finder.a_star import AStarFinder

    grid = Grid(matrix=(~occ).astype(int).tolist())
    finder = AStarFinder(diagonal_movement=DiagonalMovement.only_when_no_obstacle)
    path, _ = finder.find_path(grid.node(start[1], start[0]), grid.node(goal[1], goal[0]), grid)
    return path_length([(n.y, n.x) for n in path]) if path else math.inf


def time_each(fn, queries, repeats):
    """Median seconds per query (each query timed ``repeats`` times) and the results."""
    times, values = [], []
    for start, goal in queries:
        best = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            value = fn(start, goal)
            best.append(time.perf_counter() - t0)
        times.append(statistics.median(best))
        values.append(value)
    return statistics.median(times), values


# ------------------------------------------------------------------------------ gapjax
def gapjax_single(occ, config, weights):
    from gapjax.search import plan

    occ = jnp.asarray(occ)

    def run(start, goal):
        out = plan(
            occ, jnp.asarray(start, jnp.int32), jnp.asarray(goal, jnp.int32), config, weights
        )
        return jax.block_until_ready(out)

    return run


def _compiled_batch(occ, starts, goals, config, weights, how):
    """(compile s, a no-argument call returning the PlanResult of all queries)."""
    from gapjax.search import plan

    def sequence(occ, starts, goals, config, weights):
        def query(ends):
            return plan(occ, ends[0], ends[1], config, weights)

        return jax.lax.map(query, (starts, goals))

    batch = jax.vmap(plan, in_axes=(None, 0, 0, None, None)) if how == "vmap" else sequence
    fn = jax.jit(batch, static_argnums=3)
    args = (jnp.asarray(occ), jnp.asarray(starts, jnp.int32), jnp.asarray(goals, jnp.int32))
    t0 = time.perf_counter()
    compiled = fn.lower(*args, config, weights).compile()
    compile_s = time.perf_counter() - t0
    return compile_s, lambda: jax.block_until_ready(compiled(*args, weights))


def gapjax_batch(occ, starts, goals, config, weights, repeats, how="vmap"):
    """(compile s, median s per query, PlanResult) for one call over all queries, batched
    with ``jax.vmap`` or run in sequence with ``jax.lax.map`` (``how="map"``)."""
    compile_s, call = _compiled_batch(occ, starts, goals, config, weights, how)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = call()
        times.append(time.perf_counter() - t0)
    return compile_s, statistics.median(times) / len(starts), out


def interleaved_vs_scipy(occ, graph, starts, goals, config, weights, rounds, two_threads=True):
    """Classical throughput against scipy, timed in turn: each round runs scipy's loop over
    all queries twice, then gapjax's `lax.map` batch twice, and times the second run of
    each; medians over the rounds. (This machine's speed drifts between the phases of a
    run by up to 1.7x; alternating cancels that.) Each is also run on two threads, each
    thread on every other query (for gapjax two compiled calls side by side, as
    `gapjax.plan_queries` does); the two-thread ratio is against the faster scipy.
    ``two_threads=False`` times the one-thread pair only.
    """
    from concurrent.futures import ThreadPoolExecutor

    queries = list(zip(starts.tolist(), goals.tolist(), strict=True))
    halves = [slice(0, None, 2), slice(1, None, 2)]
    _, call = _compiled_batch(occ, starts, goals, config, weights, "map")
    shares = []
    if two_threads:
        shares = [
            _compiled_batch(occ, starts[h], goals[h], config, weights, "map")[1] for h in halves
        ]
    pool = ThreadPoolExecutor(2) if two_threads else None

    def scipy_loop(part=queries):
        for start, goal in part:
            run_scipy(graph, occ, start, goal)

    runs = {"scipy_s": scipy_loop, "gapjax_s": call}
    if two_threads:
        runs["scipy_2threads_s"] = lambda: list(pool.map(scipy_loop, [queries[h] for h in halves]))
        runs["gapjax_2threads_s"] = lambda: list(pool.map(lambda f: f(), shares))
    times = {key: [] for key in runs}
    for _ in range(rounds):
        for key, run in runs.items():
            run()  # warm-up: right after the other's turn scipy ran slower (ad hoc check)
            t0 = time.perf_counter()
            run()
            times[key].append((time.perf_counter() - t0) / len(queries))
    if pool is not None:
        pool.shutdown()
    out = {"engine": variant_key(config), "rounds": rounds}
    out.update({key: statistics.median(t) for key, t in times.items()})
    out["ratio"] = out["gapjax_s"] / out["scipy_s"]
    goal = speed_goal_ratio(occ.shape)
    out["goal_ratio"] = goal
    out["goal_met"] = None if goal is None else bool(out["ratio"] <= goal)
    if two_threads:
        best_scipy = min(out["scipy_s"], out["scipy_2threads_s"])
        out["ratio_2threads"] = out["gapjax_2threads_s"] / best_scipy
        out["goal_met_2threads"] = None if goal is None else bool(out["ratio_2threads"] <= goal)
    return out


def _speed_goal_config(shape):
    from gapjax.search import default_config

    config = default_config("classical", shape)
    return dataclasses.replace(config, path_capacity=4 * sum(shape))


def one_xla_thread_goal(map_rel, scen_rel, n, rounds) -> dict:
    """The one-thread timing of `interleaved_vs_scipy` again, in a child process whose XLA
    CPU client runs one thread (``PJRT_NPROC=1``, read when the client starts). On this
    2-core machine XLA's default client spreads the small operations of one compiled call
    over both cores, and the tiled engine measured up to 2x slower per query that way."""
    env = {**os.environ, "PJRT_NPROC": "1"}
    args = [sys.executable, __file__, "--speed-goal-child", map_rel, scen_rel, str(n), str(rounds)]
    child = subprocess.run(args, env=env, capture_output=True, text=True, check=True)
    return json.loads(child.stdout.splitlines()[-1])


def _speed_goal_child(map_rel, scen_rel, n, rounds):
    """Entry of `one_xla_thread_goal`'s child: prints the timing as one JSON line."""
    from gapjax.search import AStarWeights

    occ, starts, goals, _ = load_queries(map_rel, scen_rel, int(n))
    config = _speed_goal_config(occ.shape)
    weights = AStarWeights.classical()
    out = interleaved_vs_scipy(
        occ, grid_graph(occ), starts, goals, config, weights, int(rounds), two_threads=False
    )
    print(json.dumps(out))


# ------------------------------------------------------------------------------ part 1
def load_queries(map_rel, scen_rel, n):
    from gapjax.maps import load_map, load_scen

    occ = np.asarray(load_map(DATA / map_rel).occupied)
    scen = load_scen(DATA / scen_rel)
    rows = np.linspace(0, len(scen.optimal) - 1, n).round().astype(int)
    return occ, scen.start_xy[rows, ::-1], scen.goal_xy[rows, ::-1], scen.optimal[rows]


def bench_map(map_rel, scen_rel, n, variants, repeats):
    from gapjax.search import AStarWeights

    occ, starts, goals, optimal = load_queries(map_rel, scen_rel, n)
    queries = list(zip(starts.tolist(), goals.tolist(), strict=True))
    slow = queries[:SLOW_PEER_QUERIES]
    graph = grid_graph(occ)
    weights_py = np.where(occ, np.inf, 1.0).astype(np.float32)
    nxg = nx_graph(occ)
    row = {"map": pathlib.Path(map_rel).stem, "shape": list(occ.shape), "queries": n}
    scipy_s, scipy_len = time_each(lambda s, g: run_scipy(graph, occ, s, g), queries, repeats)
    scipy_slow_s, _ = time_each(lambda s, g: run_scipy(graph, occ, s, g), slow, repeats)
    pya_s, pya_len = time_each(lambda s, g: run_pyastar(weights_py, s, g), queries, repeats)
    nx_s, _ = time_each(lambda s, g: run_networkx(nxg, s, g), slow, 1)
    pf_s, _ = time_each(lambda s, g: run_pathfinding(occ, s, g), slow, 1)
    row["scipy_s"], row["pyastar2d_s"] = scipy_s, pya_s
    row["networkx_s"], row["pathfinding_s"] = nx_s, pf_s
    row["scipy_max_err"] = float(np.max(np.abs(np.asarray(scipy_len) - optimal)))
    row["pyastar2d_len_ratio"] = float(np.median(np.asarray(pya_len) / optimal))
    row["heapq_expanded"] = float(np.median([heapq_astar(occ, s, g)[1] for s, g in slow]))
    for engine, band, tile, capacity in variants:
        if engine == "full" and occ.size > FULL_ENGINE_MAX_CELLS[band > 0]:
            continue
        config = variant_config(engine, band, tile, capacity, occ.shape)
        weights = AStarWeights.classical()
        single = gapjax_single(occ, config, weights)
        t0 = time.perf_counter()
        single(*queries[0])
        compile_single = time.perf_counter() - t0
        single_s, outs = time_each(single, slow, repeats)
        compile_s, batch_s, out = gapjax_batch(occ, starts, goals, config, weights, repeats)
        compile_map_s, map_s, out_map = gapjax_batch(
            occ, starts, goals, config, weights, repeats, "map"
        )
        assert np.array_equal(np.asarray(out.length), np.asarray(out_map.length))
        row[variant_key(config)] = {
            "compile_single_s": compile_single,
            "compile_batch_s": compile_s,
            "single_s": single_s,
            "batch_s_per_query": batch_s,
            "max_err": float(np.max(np.abs(np.asarray(out.length) - optimal))),
            "all_ok": bool(np.all(np.asarray(out.status) == 0)),
            "closed_median": float(np.median(np.asarray(out.closed))),
            "closed_median_slow": float(np.median([int(o.closed) for o in outs])),
            "iterations_median": float(np.median(np.asarray(out.iterations))),
            "ratio_single_vs_scipy": single_s / scipy_slow_s,
            "ratio_batch_vs_scipy": batch_s / scipy_s,
            "ratio_batch_vs_pyastar2d": batch_s / pya_s,
            "compile_map_s": compile_map_s,
            "map_s_per_query": map_s,
            "ratio_map_vs_scipy": map_s / scipy_s,
        }
    row["speed_goal"] = interleaved_vs_scipy(
        occ,
        graph,
        starts,
        goals,
        _speed_goal_config(occ.shape),
        AStarWeights.classical(),
        3 * repeats,
    )
    row["speed_goal"]["one_xla_thread"] = one_xla_thread_goal(map_rel, scen_rel, n, 3 * repeats)
    return row


# ------------------------------------------------------------------------------ part 1b
def bench_planners(map_rel, scen_rel, n):
    """Both planners of `plan_queries` with their defaults (the CLI's settings) on one map.

    The gap planner's time includes its gap map and its per-map route data, once per call;
    ``expanded`` comes from a second, counted call. Lengths are relative to the `.scen`
    optimum, cells closed to the classical planner's.
    """
    from gapjax.app import plan_queries
    from gapjax.search import default_config

    occ, starts, goals, optimal = load_queries(map_rel, scen_rel, n)
    starts_xy, goals_xy = starts[:, ::-1], goals[:, ::-1]
    row = {"map": pathlib.Path(map_rel).stem, "queries": n}
    for planner in ("classical", "gap"):
        plan_queries(occ, starts_xy, goals_xy, planner)  # compile
        t0 = time.perf_counter()
        rows = plan_queries(occ, starts_xy, goals_xy, planner)
        seconds = (time.perf_counter() - t0) / n
        counted = plan_queries(occ, starts_xy, goals_xy, planner, count_expanded=True)
        row[planner] = {
            "engine": default_config(planner, occ.shape).engine,
            "s_per_query": seconds,  # the default call: ``expanded`` not counted
            "length": [r["length"] for r in rows],
            "expanded": [r["expanded"] for r in counted],
        }
    classical, gap = row["classical"], row["gap"]
    row["classical_max_err"] = float(np.max(np.abs(np.asarray(classical["length"]) - optimal)))
    length_ratio = np.asarray(gap["length"]) / np.maximum(optimal, 1e-12)
    row["gap_length_ratio_median"] = float(np.median(length_ratio))
    row["gap_length_ratio_max"] = float(np.max(length_ratio))
    ratio = np.asarray(gap["expanded"]) / np.maximum(np.asarray(classical["expanded"]), 1)
    row["gap_expanded_ratio_median"] = float(np.median(ratio))
    row["gap_time_ratio"] = gap["s_per_query"] / classical["s_per_query"]
    return row


def print_planner_table(rows):
    print("\nPlanners via plan_queries defaults (s/query incl. the gap map; ratios gap/classical)")
    print(
        f"{'map':<22}{'classical':>11}{'gap':>11}{'time':>7}{'cells':>7}{'len med':>9}"
        f"{'len max':>9}"
    )
    for r in rows:
        print(
            f"{r['map']:<22}{r['classical']['s_per_query']:>11.2e}{r['gap']['s_per_query']:>11.2e}"
            f"{r['gap_time_ratio']:>7.2f}{r['gap_expanded_ratio_median']:>7.2f}"
            f"{r['gap_length_ratio_median']:>9.4f}{r['gap_length_ratio_max']:>9.4f}"
        )


# ------------------------------------------------------------------------------ part 2
def paper_like(n_generated):
    """(occupied (N, 30, 30), starts (N, 2), goals (N, 2), names) of paper-like queries."""
    from gapjax import maps as scenarios

    occ, starts, goals, names = [], [], [], []
    for k in range(1, 5):
        sc = scenarios.paper_scenario(k)
        occ.append(np.asarray(sc.grid.occupied))
        starts.append(np.asarray(sc.start_ij))
        goals.append(np.asarray(sc.goal_ij))
        names.append(f"paper{k}")
    keys = jax.random.split(jax.random.PRNGKey(0), max(n_generated, 1))
    generators = (
        ()
        if n_generated == 0
        else (
            ("walls", scenarios.narrow_gap_walls, scenarios.NarrowGapConfig()),
            ("field", scenarios.random_field, scenarios.RandomFieldConfig()),
        )
    )
    for kind, fn, cfg in generators:
        batch, ok = jax.vmap(lambda k, fn=fn, cfg=cfg: fn(k, cfg))(keys)
        for i in np.flatnonzero(np.asarray(ok)):
            occ.append(np.asarray(batch.grid.occupied[i]))
            starts.append(np.asarray(batch.start_ij[i]))
            goals.append(np.asarray(batch.goal_ij[i]))
            names.append(kind)
    return np.stack(occ), np.stack(starts), np.stack(goals), names


def gap_presets(quick=False):
    from gapjax.search import AStarConfig, AStarWeights

    gap_mode = AStarConfig(mode="gap", engine="best_first", count_expanded=True)
    eq6 = AStarConfig(mode="gap")  # the full engine at band 0: ``closed``, not ``expanded``
    landmarks = AStarConfig(mode="gap", engine="best_first", landmarks=12, count_expanded=True)
    presets = {
        "landmarked": (landmarks, AStarWeights.landmarked()),  # the default up to 128 x 128
        "routed": (gap_mode, AStarWeights.routed()),  # the default above
        "paper_literal": (AStarConfig(mode="gap", eq6="literal"), AStarWeights.paper()),
        "paper_normalized": (eq6, AStarWeights.paper()),
        "paper_static": (gap_mode, AStarWeights.paper_static()),
        "paper_static_pruned": (
            AStarConfig(
                mode="gap", engine="best_first", direction_pruning=True, count_expanded=True
            ),
            AStarWeights.make(0, 1, 1, 1, 1, 0),
        ),
        "paper_static_k2_cap3": (gap_mode, AStarWeights.make(0, 1, 1, 2, 3, 0)),
        "octile_gap_ratio": (gap_mode, AStarWeights.make(1, 0, 0, 1, 1, 0)),
        "weighted_octile_x2": (gap_mode, AStarWeights.make(2, 0, 0, 0, 1, 0)),
        # The default before gap_search_study (1.3 h1 + 0.6 h2 with the route); ablations of
        # the default: without the gap route, the paper's h1 + h2 with the route.
        "routed_x1.0": (gap_mode, AStarWeights.routed(1.0)),
        "routed_no_route": (gap_mode, AStarWeights.make(0, 0.91, 0.42, 0, 1, 0, 0)),
        "route_paper_h": (gap_mode, AStarWeights.make(0, 1, 1, 0, 1, 0, 1)),
        "route_paper_h_x0.9": (gap_mode, AStarWeights.make(0, 0.9, 0.9, 0, 1, 0, 1)),
    }
    if quick:
        names = ("landmarked", "routed", "routed_x1.0", "paper_normalized")
        return {name: presets[name] for name in names}
    return presets


def goal_check(exp_ratio, len_ratio, names) -> dict:
    """The issue-4 target per paper scenario and for the medians over all / generated queries."""
    paper = [k for k, name in enumerate(names) if name.startswith("paper")]
    generated = [k for k, name in enumerate(names) if not name.startswith("paper")]

    def met(e, length):
        return bool(e <= GOAL_EXPANDED_RATIO and length <= GOAL_LENGTH_RATIO + 1e-9)

    per_paper = {names[k]: met(exp_ratio[k], len_ratio[k]) for k in paper}
    out = {
        "goal_paper": per_paper,
        "goal_met_paper": all(per_paper.values()),
        "goal_met_median": met(np.median(exp_ratio), np.nanmedian(len_ratio)),
    }
    if generated:
        gen_exp, gen_len = exp_ratio[generated], len_ratio[generated]
        out["expanded_ratio_median_generated"] = float(np.median(gen_exp))
        out["length_ratio_median_generated"] = float(np.nanmedian(gen_len))
        out["goal_met_median_generated"] = met(np.median(gen_exp), np.nanmedian(gen_len))
        for kind in sorted({names[k] for k in generated}):
            rows = [k for k in generated if names[k] == kind]
            out[f"expanded_ratio_median_{kind}"] = float(np.median(exp_ratio[rows]))
    out["goal_met"] = out["goal_met_paper"] and out["goal_met_median"]
    return out


def bench_gap(n_generated, repeats, quick=False):
    from gapjax.gaps import GapConfig, gap_map
    from gapjax.maps import PAPER_RESOLUTION_M
    from gapjax.search import AStarConfig, AStarWeights, GapGuide, plan

    occ, starts, goals, names = paper_like(n_generated)
    gap_config = GapConfig.from_robot((30, 30), 0.5 / PAPER_RESOLUTION_M)
    guides = GapGuide.from_gapmap(jax.vmap(lambda o: gap_map(o, gap_config))(jnp.asarray(occ)))
    fn = jax.jit(jax.vmap(plan, in_axes=(0, 0, 0, None, None, 0)), static_argnums=3)
    args = (jnp.asarray(occ), jnp.asarray(starts), jnp.asarray(goals))

    def run(config, weights):
        compiled = fn.lower(*args, config, weights, guides).compile()
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            out = jax.block_until_ready(compiled(*args, weights, guides))
            times.append(time.perf_counter() - t0)
        return out, statistics.median(times) / len(names)

    counted = AStarConfig(engine="best_first", count_expanded=True)
    base, base_s = run(counted, AStarWeights.classical())
    base_len, base_exp = np.asarray(base.length), np.asarray(base.expanded)
    result = {
        "queries": len(names),
        "default": "landmarked",
        "goal": {"expanded_ratio_max": GOAL_EXPANDED_RATIO, "length_ratio_max": GOAL_LENGTH_RATIO},
        "regions_median": float(np.median(guides.region_valid.sum(1))),
        "classical": {"expanded_median": float(np.median(base_exp)), "s_per_query": base_s},
        "paper_scenarios": {},
    }
    for name, (config, weights) in gap_presets(quick).items():
        out, secs = run(config, weights)
        ok = np.asarray(out.status) == 0
        counted = np.asarray(out.expanded if config.engine == "best_first" else out.closed)
        exp_ratio = counted / base_exp
        len_ratio = np.where(ok, np.asarray(out.length) / base_len, np.nan)
        result[name] = {
            "count": "expanded" if config.engine == "best_first" else "closed (Eq 6, band 0)",
            "success": float(np.mean(ok)),
            "expanded_ratio_median": float(np.median(exp_ratio)),
            "expanded_ratio_mean": float(np.mean(exp_ratio)),
            "length_ratio_median": float(np.nanmedian(len_ratio)),
            "length_ratio_max": float(np.nanmax(len_ratio)),
            "s_per_query": secs,
            **goal_check(exp_ratio, len_ratio, names),
        }
        result["paper_scenarios"][name] = [
            {
                "expanded": int(counted[k]),
                "classical_expanded": int(base_exp[k]),
                "length": float(out.length[k]),
                "classical_length": float(base_len[k]),
            }
            for k in range(4)
        ]
    return result


# ------------------------------------------------------------------------------ report
def print_tables(maps, gap, quick=False):
    if maps:
        print_map_table(maps)
        print_speed_goal_table(maps)
    if gap:
        print_gap_table(gap, quick)


def print_map_table(maps):
    print("\nMovingAI (median s/query; ratio = gapjax / peer, >1 = gapjax slower)")
    head = f"{'map':<22}{'scipy':>10}{'pyastar':>10}{'nx':>10}{'pathf':>10}"
    print(
        head + f"{'gapjax':>10}{'single':>10}{'s/scipy':>8}{'vmap':>10}{'v/scipy':>8}"
        f"{'lax.map':>10}{'m/scipy':>8}{'exp':>8}{'heapq':>8}"
    )
    for row in maps:
        for key in [k for k in row if k.startswith(("full_", "tiled_", "relax_"))]:
            b = row[key]
            print(
                f"{row['map']:<22}{row['scipy_s']:>10.2e}{row['pyastar2d_s']:>10.2e}"
                f"{row['networkx_s']:>10.2e}{row['pathfinding_s']:>10.2e}{key:>10}"
                f"{b['single_s']:>10.2e}{b['ratio_single_vs_scipy']:>8.2f}"
                f"{b['batch_s_per_query']:>10.2e}{b['ratio_batch_vs_scipy']:>8.2f}"
                f"{b['map_s_per_query']:>10.2e}{b['ratio_map_vs_scipy']:>8.2f}"
                f"{b['closed_median_slow']:>8.0f}{row['heapq_expanded']:>8.0f}"
            )


def print_speed_goal_table(maps):
    print("\nClassical throughput vs scipy, interleaved (s/query; goal: ratio <= goal)")
    print(
        f"{'map':<22}{'engine':>10}{'scipy':>10}{'gapjax':>10}{'ratio':>8}"
        f"{'scipy 2t':>10}{'gapjax 2t':>10}{'ratio 2t':>9}{'ratio 1x':>9}{'goal':>6}{'met':>5}"
        f"{'met 2t':>7}{'met 1x':>7}"
    )
    print("(1x: one-thread pair again in a child process with PJRT_NPROC=1)")

    def yes(flag):
        return "-" if flag is None else ("yes" if flag else "no")

    for row in maps:
        g = row["speed_goal"]
        goal = "-" if g["goal_ratio"] is None else f"{g['goal_ratio']:g}"
        print(
            f"{row['map']:<22}{g['engine']:>10}{g['scipy_s']:>10.2e}{g['gapjax_s']:>10.2e}"
            f"{g['ratio']:>8.2f}{g['scipy_2threads_s']:>10.2e}{g['gapjax_2threads_s']:>10.2e}"
            f"{g['ratio_2threads']:>9.2f}{g['one_xla_thread']['ratio']:>9.2f}{goal:>6}"
            f"{yes(g['goal_met']):>5}{yes(g['goal_met_2threads']):>7}"
            f"{yes(g['one_xla_thread']['goal_met']):>7}"
        )


def print_gap_table(gap, quick=False):
    print(f"\nPaper-like 30x30 ({gap['queries']} queries; ratios vs exact classical)")
    print(
        f"{'preset':<22}{'success':>8}{'exp med':>9}{'exp mean':>9}{'len med':>9}{'len max':>9}"
        f"  {'paper 1-4 expanded ratio @ length ratio':<48}{'goal':>5}"
    )
    for name in gap_presets(quick):
        r = gap[name]
        paper = " ".join(
            f"{p['expanded'] / p['classical_expanded']:.2f}"
            f"@{p['length'] / p['classical_length']:.3f}"
            for p in gap["paper_scenarios"][name]
        )
        print(
            f"{name:<22}{r['success']:>8.2f}{r['expanded_ratio_median']:>9.3f}"
            f"{r['expanded_ratio_mean']:>9.3f}{r['length_ratio_median']:>9.4f}"
            f"{r['length_ratio_max']:>9.4f}  {paper:<48}{'yes' if r['goal_met'] else 'no':>5}"
        )


def main(argv=None):
    parser = script_parser(__doc__, ROOT / "sweeps" / "results", quick="smoke size (< 30 s)")
    parser.add_argument(
        "--variants",
        default="full:0,full:2,tiled:6,relax:0,relax_tiled:32:8,relax_tiled:32:16:16",
        help="comma-separated engine:band[:tile[:capacity]]",
    )
    parser.add_argument(
        "--part",
        choices=("all", "maps", "planners", "gap"),
        default="all",
        help="run both parts (default), only part 1 (MovingAI), only part 1b (planners) or "
        "only part 2 (gap mode)",
    )
    parser.add_argument(
        "--merge", action="store_true", help="keep the other part of an existing results file"
    )
    parser.add_argument("--speed-goal-child", nargs=4, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    jax.config.update("jax_enable_x64", True)  # exact lengths (the benchmark's own process)
    if args.speed_goal_child:
        return _speed_goal_child(*args.speed_goal_child)
    variants = parse_variants(args.variants)
    maps_spec = QUICK_MAPS if args.quick else FULL_MAPS
    repeats = 1 if args.quick else 3
    t0 = time.perf_counter()
    maps, gap = [], {}
    planners = []
    if args.part in ("all", "maps"):
        maps = [bench_map(m, s, n, variants, repeats) for m, s, n in maps_spec]
    if args.part in ("all", "maps", "planners"):
        planners = [bench_planners(m, s, n) for m, s, n in maps_spec]
    if args.part in ("all", "gap"):
        gap = bench_gap(0 if args.quick else 60, repeats, args.quick)
    print_tables(maps, gap, args.quick)
    if planners:
        print_planner_table(planners)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    old = out / "bench_global.json"
    kept = None
    if args.merge and args.part != "all" and old.exists():
        kept = json.loads(old.read_text())
        if args.part != "maps":
            maps = kept.get("maps", [])
        if args.part == "gap":
            planners = kept.get("planners", [])
        else:
            gap = kept.get("gap", {})
    report = {
        "quick": args.quick,
        "variants": args.variants.split(","),
        "machine": machine(),
        "other_part_machine": None if kept is None else kept.get("machine"),
        "part": args.part,
        "maps": maps,
        "planners": planners,
        "gap": gap,
        "wall_s": time.perf_counter() - t0,
    }
    (out / "bench_global.json").write_text(json.dumps(report, indent=1))
    return report


if __name__ == "__main__":
    main()
