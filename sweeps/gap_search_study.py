"""Does the gap-weighted search pay on maps it was not tuned on? (issue 16)

Every candidate heuristic (`CANDIDATES`: the paper's Eq 1-5, the `routed` default, the gap
route with a weighted octile metric, ...) plans every query with the best-first engine, and
``expanded`` is the one rule of `gapjax.search.best_first` (lowest f, ties to the highest g,
then the lowest raster index) for it and for the classical octile A* alike. Per query: the
ratio of the candidate's ``expanded`` to the classical one and of its grid length to the
optimum (the classical length). The gap map is the command line's (`default_guide`, robot
width 1 cell).

Query sets (`query_sets`):
* ``choice``: wall maps (`wall_map`) of 30 x 30 cells, 2-3 two-cell walls each pierced by 1-2
  gaps of 2-8 cells, 0-4 clutter squares; seeds from ``CHOICE_SEED``. The default is chosen
  here only.
* ``report_*``, never used for a choice: the same family with fresh seeds; sizes 40, 48 and
  64; other mixes (1 or 4 walls, one gap each, 6-12 clutter squares); gapjax's own
  `narrow_gap_scenarios` (seed 3); the paper scenarios 1-4; MovingAI maps (the longest
  queries of each scen file).

Rule (`gapjax.sweep.rules.fewest_within_goal`): among the candidates whose choice-set
lengths stay within the goal (median <= +2%, worst <= +6%), the lowest median ``expanded``
ratio. The goal (<= 0.5 at those
lengths) is then judged on every report set separately.
Writes ``sweeps/results/gap_search_study.json``.

Usage: python sweeps/gap_search_study.py [--count N] [--scen N] [--out DIR]
"""

from __future__ import annotations

import json
import pathlib
import time

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.maps import load_map, load_scen, paper_scenario
from gapjax.maps.generators import narrow_gap_scenarios
from gapjax.search import AStarConfig, AStarWeights, GapGuide, plan
from gapjax.search.config import ROUTED_MIX
from gapjax.search.defaults import default_guide
from gapjax.sweep.rules import fewest_within_goal
from gapjax.testing.bench import machine, script_parser
from gapjax.testing.data import WALL_FAMILY as FAMILY
from gapjax.testing.data import WALL_MIXES as MIXES
from gapjax.testing.data import wall_maps

ROOT = pathlib.Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "movingai"
CHOICE_SEED = 0
LANDMARK_SLOTS = 12  # gap-middle landmarks of the library's landmark bound (plus 4 corners)
GOAL = {"expanded_ratio_median": 0.5, "length_ratio_median": 1.02, "length_ratio_max": 1.06}
MOVINGAI = (
    ("mapf/room-32-32-4.map", "mapf/room-32-32-4-random-1.scen"),
    ("mapf/maze-32-32-2.map", "mapf/maze-32-32-2-random-1.scen"),
    ("mapf/random-32-32-20.map", "mapf/random-32-32-20-random-1.scen"),
    ("mapf/random-64-64-10.map", "mapf/random-64-64-10-random-1.scen"),
    ("mapf/den312d.map", "mapf/den312d-random-1.scen"),
)
BEST_FIRST = AStarConfig(mode="gap", engine="best_first", count_expanded=True)
BEST_FIRST_LANDMARKS = AStarConfig(
    mode="gap", engine="best_first", landmarks=LANDMARK_SLOTS, count_expanded=True
)
CLASSICAL = (AStarConfig(engine="best_first", count_expanded=True), AStarWeights.classical())


def _w(h_grid, h_euclid, h_cheb, gap_ratio=0.0, gap_route=0.0, landmark=0.0):
    return AStarWeights.make(h_grid, h_euclid, h_cheb, gap_ratio, 1.0, 0.0, gap_route, landmark)


CANDIDATES = {
    "paper_static": _w(0, 1, 1, gap_ratio=1),  # Eq 1-5 as written
    # s (1.3 h1 + 0.6 h2), stretched by the gap route (s = 1: the default before this study)
    **{f"routed_x{s}": AStarWeights.routed(s) for s in (0.6, 0.7, 0.8, 0.9, 1.0)},
    "routed_x1.0_no_route": _w(0, *ROUTED_MIX),
    "routed_x0.7_no_route": _w(0, *(0.7 * c for c in ROUTED_MIX)),
    "route_h1_x1.2": _w(0, 1.2, 0, gap_route=1),
    "route_h1_x1.4": _w(0, 1.4, 0, gap_route=1),
    "route_octile_x1.0": _w(1.0, 0, 0, gap_route=1),  # admissible: exact lengths
    "route_octile_x1.2": _w(1.2, 0, 0, gap_route=1),
    "route_octile_x1.5": _w(1.5, 0, 0, gap_route=1),
    "octile_x1.2": _w(1.2, 0, 0),  # weighted A* without any gap term
    "octile_x1.5": _w(1.5, 0, 0),
    # The library's landmark bound (`gapjax.search.landmarks`: 4 corners + gap middles):
    "landmarks": _w(1.0, 0, 0, landmark=1),  # admissible: exact lengths
    "landmarks_routed_x0.7": _w(0, *(round(0.7 * c, 6) for c in ROUTED_MIX), 0, 1, 1),
    "landmarks_octile_x1.2": _w(1.2, 0, 0, landmark=1),
}


def candidate_config(weights) -> AStarConfig:
    """The search settings of a candidate: landmark planes when its weights use them."""
    return BEST_FIRST_LANDMARKS if float(weights.landmark) else BEST_FIRST


# ------------------------------------------------------------------------------ scenarios


def movingai_queries(n):
    """{map name: [(occ, start, goal)] * n}: the ``n`` longest queries of each scen file."""
    out = {}
    for map_rel, scen_rel in MOVINGAI:
        occ = np.asarray(load_map(DATA / map_rel).occupied)
        scen = load_scen(DATA / scen_rel)
        rows = np.argsort(scen.optimal, kind="stable")[::-1][:n]
        out[pathlib.Path(map_rel).stem] = [
            (occ, tuple(scen.start_xy[r, ::-1]), tuple(scen.goal_xy[r, ::-1])) for r in rows
        ]
    return out


def query_sets(count, scen):
    """{set name: [(occ, start, goal)]}: the choice set first (module docstring)."""
    sets = {"choice": wall_maps(CHOICE_SEED, count, 30, **FAMILY)}
    sets["report_fresh_seeds"] = wall_maps(10_000, count, 30, **FAMILY)
    for size in (40, 48, 64):
        sets[f"report_size_{size}"] = wall_maps(20_000 + size, count, size, **FAMILY)
    sets["report_mixes"] = wall_maps(30_000, count, 30, **MIXES)
    sets["report_generator"] = [
        (np.asarray(s.grid.occupied), tuple(np.asarray(s.start_ij)), tuple(np.asarray(s.goal_ij)))
        for s in narrow_gap_scenarios(3, count)
    ]
    sets["report_paper"] = [
        (np.asarray(s.grid.occupied), tuple(np.asarray(s.start_ij)), tuple(np.asarray(s.goal_ij)))
        for s in map(paper_scenario, (1, 2, 3, 4))
    ]
    for name, queries in movingai_queries(scen).items():
        sets[f"report_movingai_{name}"] = queries
    return sets


# ------------------------------------------------------------------------------ planning
@jax.jit
def _guides(occ):
    return GapGuide.from_gapmap(jax.vmap(default_guide)(occ))


@jax.jit
def _classical_batch(occ, starts, goals, weights):
    config = CLASSICAL[0]
    return jax.vmap(lambda o, s, g: plan(o, s, g, config, weights))(occ, starts, goals)


_gap_batch = jax.jit(jax.vmap(plan, in_axes=(0, 0, 0, None, None, 0)), static_argnums=3)


def run_set(queries, config, weights):
    """(status, length, expanded) numpy arrays of ``queries`` (one shape) in one batch."""
    occ = jnp.asarray(np.stack([q[0] for q in queries]))
    starts, goals = (jnp.asarray(np.array([q[k] for q in queries], np.int32)) for k in (1, 2))
    if config.mode == "gap":
        out = _gap_batch(occ, starts, goals, config, weights, _guides(occ))
    else:
        out = _classical_batch(occ, starts, goals, weights)
    return tuple(np.asarray(x) for x in (out.status, out.length, out.expanded))


def by_shape(queries):
    """Queries grouped by grid shape, with their positions: [(indices, queries)]."""
    groups = {}
    for k, q in enumerate(queries):
        groups.setdefault(q[0].shape, []).append(k)
    return [(idx, [queries[k] for k in idx]) for idx in groups.values()]


def run_all(queries, config, weights):
    """`run_set` over queries of any shapes, in the queries' order."""
    status, length, expanded = (np.zeros(len(queries), t) for t in (int, float, int))
    for idx, part in by_shape(queries):
        status[idx], length[idx], expanded[idx] = run_set(part, config, weights)
    return status, length, expanded


def summarize(base, cand) -> dict:
    """Ratios of a candidate to the classical planner over one set."""
    ok = (cand[0] == 0) & (base[0] == 0)
    exp_ratio = cand[2][ok] / base[2][ok]
    len_ratio = cand[1][ok] / base[1][ok]
    row = {
        "queries": int(len(base[0])),
        "success": float(np.mean(cand[0] == 0)),
        "expanded_ratio_median": float(np.median(exp_ratio)),
        "expanded_ratio_mean": float(np.mean(exp_ratio)),
        "expanded_ratio_p90": float(np.quantile(exp_ratio, 0.9)),
        "length_ratio_median": float(np.median(len_ratio)),
        "length_ratio_max": float(np.max(len_ratio)),
        "expanded_median": float(np.median(cand[2][ok])),
    }
    row["lengths_within_goal"] = bool(
        row["length_ratio_median"] <= GOAL["length_ratio_median"] + 1e-9
        and row["length_ratio_max"] <= GOAL["length_ratio_max"] + 1e-9
    )
    row["goal_met"] = row["lengths_within_goal"] and (
        row["expanded_ratio_median"] <= GOAL["expanded_ratio_median"]
    )
    return row


def main(argv=None):
    parser = script_parser(__doc__, ROOT / "sweeps" / "results")
    parser.add_argument("--count", type=int, default=100, help="maps per generated set")
    parser.add_argument("--scen", type=int, default=20, help="longest queries per MovingAI map")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    sets = query_sets(args.count, args.scen)
    rows = {}
    for set_name, queries in sets.items():
        base = run_all(queries, *CLASSICAL)
        rows[set_name] = {
            "classical_expanded_median": float(np.median(base[2])),
            "candidates": {
                name: summarize(base, run_all(queries, candidate_config(weights), weights))
                for name, weights in CANDIDATES.items()
            },
        }
        print(f"{set_name}: {len(queries)} queries ({time.perf_counter() - t0:.0f} s)")
    chosen = fewest_within_goal(rows["choice"]["candidates"])
    report = {k: v for k, v in rows.items() if k != "choice"}
    result = {
        "machine": machine(),
        "goal": GOAL,
        "rule": "lowest median expanded ratio on the choice set, lengths within the goal",
        "expanded": "gapjax.search.best_first: lowest f, then highest g, then lowest raster index",
        "candidates": {k: list(map(float, v)) for k, v in CANDIDATES.items()},
        "chosen": chosen,
        "choice": rows["choice"],
        "report": report,
        "chosen_on_report": {k: v["candidates"][chosen] for k, v in report.items()}
        if chosen
        else {},
        "seconds": time.perf_counter() - t0,
    }
    print_table(rows, chosen)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "gap_search_study.json").write_text(json.dumps(result, indent=1) + "\n")


def print_table(rows, chosen):
    names = list(CANDIDATES)
    print(f"\nexpanded ratio median / length ratio median, max (chosen: {chosen})")
    print(f"{'set':<34}" + "".join(f"{n[:17]:>19}" for n in names))
    for set_name, row in rows.items():
        cells = []
        for n in names:
            c = row["candidates"][n]
            ratios = (c["expanded_ratio_median"], c["length_ratio_median"], c["length_ratio_max"])
            cells.append("{:.2f} {:.3f} {:.2f}".format(*ratios))
        print(f"{set_name:<34}" + "".join(f"{c:>19}" for c in cells))


if __name__ == "__main__":
    main()
