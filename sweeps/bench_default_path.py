"""Benchmark of the planning path as ``gapjax plan`` runs it (issue 33): both planners at
their defaults against scipy's Dijkstra, per-map work included, on the maps the defaults were
chosen on and on maps they were not.

Usage: python sweeps/bench_default_path.py [--quick] [--queries N] [--rounds R] [--out DIR]

For every map, N queries (the last N rows of its MovingAI ``.scen``: the longest buckets; or
N drawn free cells on the generated maps) go to three planners, timed in turn over R rounds
(medians; this machine's speed drifts between the phases of a run):
- scipy: `scipy.sparse.csgraph.dijkstra` from each start over the prebuilt grid graph (the
  graph build is not timed), one query after another;
- classical / gap: `gapjax.app.solve_queries` with the command line's settings (bucket
  padding, two threads, ``expanded`` not counted), its ``time_s`` per query: the whole
  call's wall time with the per-map work (inflation, the gap map, the gap route's room graph
  and landmark planes) counted once per call, compilation excluded. The per-map data is
  dropped before each timed call (``first call``: what a new map costs) and kept for a
  second call (``kept``: what a later call on the same map costs).

Map sets: ``choice`` holds the maps the planners' defaults (`gapjax.search.defaults`) were
chosen on; ``report`` maps were not used for any choice: other MovingAI maps, a 511 x 511
backtracker maze (long winding paths; 2 queries, one round: they take seconds), and generated
narrow-gap walls at 30 x 30 and 64 x 64.

Goals (issue 33; ratios in one run): classical <= 1x scipy on maps up to 64 x 64 and <= 2x
on 256-512 cities and mazes; the gap planner's time per query (per-map work included) <= the
classical planner's. Lengths: the classical planner's equal the optimum (the ``.scen`` value
or scipy's), the gap planner's are reported relative to it. ``expanded`` (one best-first rule
for both planners) comes from one more, counted call per planner, not timed.
"""

from __future__ import annotations

import math
import pathlib
import statistics
import time

import jax
import numpy as np

from gapjax.app import map_data
from gapjax.app.queries import solve_queries
from gapjax.maps import load_map, load_scen
from gapjax.maps.generators import narrow_gap_scenarios
from gapjax.search.defaults import default_config
from gapjax.sweep.provenance import git_commit
from gapjax.testing import grid_graph, scipy_distances
from gapjax.testing.bench import machine, script_parser, write_report

ROOT = pathlib.Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "movingai"
CHOICE = (
    "mapf/random-32-32-20",
    "mapf/room-32-32-4",
    "mapf/random-64-64-10",
    "mapf/den312d",
    "mapf/maze-128-128-2",
    "single/Boston_0_256",
)
REPORT = (
    "mapf/maze-32-32-2",
    "mapf/empty-32-32",
    "mapf/warehouse-10-20-10-2-1",
    "mapf/ht_chantry",
    "mapf/lak303d",
    "mapf/Berlin_1_256",
    "mapf/den520d",
    "single/random512-40-5",
    "single/64room_005",
)
QUICK_CHOICE = ("mapf/random-32-32-20",)
QUICK_REPORT = ("mapf/maze-32-32-2",)
GOAL_SMALL, GOAL_LARGE = 1.0, 2.0  # classical / scipy up to 64 x 64, and on 256-512 maps


def backtracker_maze(seed: int, cells: int) -> np.ndarray:
    """(2 cells + 1)^2 bool perfect maze by the recursive backtracker (depth-first, iterative):
    1-cell corridors and walls, long winding paths (unlike the binary-tree mazes of
    `gapjax.maps.generators.corridor_maze`)."""
    rng = np.random.default_rng(seed)
    side = 2 * cells + 1
    occ = np.ones((side, side), bool)
    seen = np.zeros((cells, cells), bool)
    stack = [(0, 0)]
    seen[0, 0] = True
    occ[1, 1] = False
    while stack:
        r, c = stack[-1]
        options = [
            (r + dr, c + dc)
            for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1))
            if 0 <= r + dr < cells and 0 <= c + dc < cells and not seen[r + dr, c + dc]
        ]
        if not options:
            stack.pop()
            continue
        nr, nc = options[rng.integers(len(options))]
        seen[nr, nc] = True
        occ[2 * nr + 1, 2 * nc + 1] = False
        occ[r + nr + 1, c + nc + 1] = False  # the wall cell between the two maze cells
        stack.append((nr, nc))
    return occ


def scen_queries(name: str, n: int):
    """(occupied, starts_xy, goals_xy, optimal) of a MovingAI map's last ``n`` scen rows."""
    stem = name.split("/")[-1]
    suffix = "-random-1.scen" if name.startswith("mapf/") else ".map.scen"
    grid = load_map(DATA / f"{name}.map")
    scen = load_scen(DATA / f"{name}{suffix}", grid.shape)
    rows = slice(len(scen.optimal) - n, len(scen.optimal))
    occ = np.asarray(grid.occupied)
    return stem, occ, scen.start_xy[rows], scen.goal_xy[rows], scen.optimal[rows]


def drawn_queries(name: str, occ: np.ndarray, n: int, seed: int):
    """``n`` start/goal pairs of free cells in one connected part (scipy checks), with the
    optimum from scipy."""
    rng = np.random.default_rng(seed)
    graph = grid_graph(occ)
    free = np.argwhere(~occ)
    starts, goals, optimal = [], [], []
    while len(starts) < n:
        start, goal = free[rng.integers(len(free))], free[rng.integers(len(free))]
        length = scipy_distances(graph, occ.shape, start)[tuple(goal)]
        if np.isfinite(length) and length > 0:
            starts.append(start[::-1])
            goals.append(goal[::-1])
            optimal.append(length)
    return name, occ, np.array(starts), np.array(goals), np.array(optimal)


MAZE_QUERIES, MAZE_ROUNDS = 2, 1  # its queries take seconds each


def generated_maps(n: int, quick: bool):
    """The generated report maps: a backtracker maze (`MAZE_QUERIES` queries) and narrow-gap
    walls (``n`` each)."""
    cells = 31 if quick else 255
    maze = backtracker_maze(7, cells)
    out = [drawn_queries(f"backtracker-{2 * cells + 1}", maze, MAZE_QUERIES, 1)]
    sizes = (30,) if quick else (30, 64)
    for size in sizes:
        for k, sc in enumerate(narrow_gap_scenarios(5, 1 if quick else 3, height=size, width=size)):
            occ = np.asarray(sc.grid.occupied)
            out.append(drawn_queries(f"narrow-gaps-{size}-{k}", occ, n, 10 + k))
    return out


def time_planner(occ, starts, goals, planner: str, kept: bool) -> tuple[float, object]:
    """``time_s`` per query of one `solve_queries` call at the command line's settings."""
    if not kept:
        map_data.clear_cache()
    paths, per_query = solve_queries(occ, starts, goals, planner, bucket=True)
    return per_query, paths


def time_scipy(graph, occ, starts_xy) -> float:
    t0 = time.perf_counter()
    for start in starts_xy:
        scipy_distances(graph, occ.shape, start[::-1])
    return (time.perf_counter() - t0) / len(starts_xy)


def bench_map(name, occ, starts, goals, optimal, rounds: int) -> dict:
    graph = grid_graph(occ)
    for planner in ("classical", "gap"):  # compile, and the first look at every program
        time_planner(occ, starts, goals, planner, kept=False)
    samples = {key: [] for key in ("scipy", "classical", "gap", "classical_kept", "gap_kept")}
    paths = {}
    for _ in range(rounds):
        samples["scipy"].append(time_scipy(graph, occ, starts))
        for planner in ("classical", "gap"):
            seconds, paths[planner] = time_planner(occ, starts, goals, planner, kept=False)
            samples[planner].append(seconds)
            samples[f"{planner}_kept"].append(time_planner(occ, starts, goals, planner, True)[0])
    medians = {f"{key}_s": statistics.median(values) for key, values in samples.items()}
    expanded = {  # a counted call, not timed: the cells beside the time
        planner: np.asarray(
            solve_queries(occ, starts, goals, planner, bucket=True, count_expanded=True)[
                0
            ].search.expanded
        )
        for planner in ("classical", "gap")
    }
    classical_len = np.asarray(paths["classical"].search.length)
    gap_len = np.asarray(paths["gap"].search.length)
    row = {
        "map": name,
        "shape": list(occ.shape),
        "queries": len(starts),
        "classical_engine": default_config("classical", occ.shape).engine,
        "gap_engine": default_config("gap", occ.shape).engine,
        **medians,
        "classical_vs_scipy": medians["classical_s"] / medians["scipy_s"],
        "gap_vs_classical": medians["gap_s"] / medians["classical_s"],
        "gap_kept_vs_classical_kept": medians["gap_kept_s"] / medians["classical_kept_s"],
        "classical_max_error": float(np.max(np.abs(classical_len - optimal))),
        "gap_length_ratio_median": float(np.median(gap_len / np.maximum(optimal, 1e-12))),
        "gap_length_ratio_max": float(np.max(gap_len / np.maximum(optimal, 1e-12))),
        "classical_expanded_median": float(np.median(expanded["classical"])),
        "gap_expanded_median": float(np.median(expanded["gap"])),
        "gap_expanded_ratio_median": float(
            np.median(expanded["gap"] / np.maximum(expanded["classical"], 1))
        ),
    }
    cells = occ.size
    if cells <= 64 * 64:
        row["classical_goal"] = GOAL_SMALL
    elif 256 * 256 <= cells:
        row["classical_goal"] = GOAL_LARGE
    return row


def summary(rows: list[dict]) -> dict:
    def geo(values):
        return math.exp(statistics.mean(math.log(v) for v in values))

    goal_rows = [r for r in rows if "classical_goal" in r]
    return {
        "maps": len(rows),
        "classical_goal_met": sum(
            r["classical_vs_scipy"] <= r["classical_goal"] for r in goal_rows
        ),
        "classical_goal_maps": len(goal_rows),
        "gap_goal_met": sum(r["gap_vs_classical"] <= 1.0 for r in rows),
        "gap_kept_goal_met": sum(r["gap_kept_vs_classical_kept"] <= 1.0 for r in rows),
        "classical_vs_scipy_geomean": geo([r["classical_vs_scipy"] for r in rows]),
        "gap_vs_classical_geomean": geo([r["gap_vs_classical"] for r in rows]),
        "gap_kept_vs_classical_kept_geomean": geo([r["gap_kept_vs_classical_kept"] for r in rows]),
    }


def print_rows(title: str, rows: list[dict]) -> None:
    print(f"\n{title}: ms per query (first call on the map / kept), ratios")
    print(
        f"{'map':<28}{'scipy':>8}{'class':>8}{'kept':>8}{'gap':>9}{'kept':>8}"
        f"{'c/scipy':>9}{'g/c':>7}{'g/c kept':>9}{'g len':>7}"
    )
    for r in rows:
        print(
            f"{r['map']:<28}{1e3 * r['scipy_s']:>8.2f}{1e3 * r['classical_s']:>8.2f}"
            f"{1e3 * r['classical_kept_s']:>8.2f}{1e3 * r['gap_s']:>9.2f}"
            f"{1e3 * r['gap_kept_s']:>8.2f}{r['classical_vs_scipy']:>9.2f}"
            f"{r['gap_vs_classical']:>7.2f}{r['gap_kept_vs_classical_kept']:>9.2f}"
            f"{r['gap_length_ratio_median']:>7.3f}"
        )


def main(argv=None) -> dict:
    parser = script_parser(
        __doc__, ROOT / "sweeps" / "results", quick="one map per set, a small maze"
    )
    parser.add_argument("--queries", type=int, default=8)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args(argv)
    started = time.perf_counter()
    choice_maps = QUICK_CHOICE if args.quick else CHOICE
    report_maps = QUICK_REPORT if args.quick else REPORT
    sets = {
        "choice": [scen_queries(name, args.queries) for name in choice_maps],
        "report": [scen_queries(name, args.queries) for name in report_maps]
        + generated_maps(args.queries, args.quick),
    }
    report = {"quick": args.quick, "machine": machine(), "commit": git_commit()}
    report["queries"] = args.queries
    report["rounds"] = args.rounds
    for label, maps in sets.items():
        rows = []
        for name, occ, starts, goals, optimal in maps:
            rounds = MAZE_ROUNDS if name.startswith("backtracker") else args.rounds
            rows.append(bench_map(name, occ, starts, goals, optimal, rounds))
            jax.clear_caches()  # one map's programs at a time in memory
        report[label] = {"rows": rows, "summary": summary(rows)}
        print_rows(label, rows)
        print(report[label]["summary"])
    report["wall_s"] = time.perf_counter() - started
    name = "bench_default_path_quick.json" if args.quick else "bench_default_path.json"
    print("wrote", write_report(report, args.out, name))
    return report


if __name__ == "__main__":
    main()
