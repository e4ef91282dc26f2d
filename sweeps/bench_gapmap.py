"""Benchmark of `gapjax.gap_map` against a numpy loop oracle and a scipy.ndimage peer.

Inputs: one 256 x 256 MovingAI map (Berlin_1_256) and a batch of 30 x 30 maps (crops of the MPD
"walls with gaps" maps). gapjax runs jitted (one map) and jitted + vmapped (the batch); the
peers run map by map on the same inputs. Compile time is reported separately; the table gives
medians and ratios; JSON goes to ``<out>/bench_gapmap.json``.

The peers are the reference implementations of `gapjax.testing`: `oracle_gap_map` (explicit
Python loops, the definition) and `scipy_gap_map` (vectorized numpy plus `scipy.ndimage`).
`reading_report` holds the measurements behind the default ``GapConfig.reading``
(``--readings``).

Run: ``flock /tmp/gapjax-bench.lock python sweeps/bench_gapmap.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import functools
import json
import pathlib
import time

import numpy as np
from scipy import ndimage

from gapjax.testing import oracle_gap_map, scipy_gap_map
from gapjax.testing.bench import machine, median_time_s, script_parser
from gapjax.testing.data import MPD_FILES, mpd_crops

ROOT = pathlib.Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"
BIG_MAP = DATA / "movingai" / "mapf" / "Berlin_1_256.map"


# --------------------------------------------------------------------------- inputs, timing


def load_inputs(n_small: int):
    """The 256 x 256 map and ``n_small`` 30 x 30 crops of MPD maps (bool arrays)."""
    from gapjax.maps import load_map

    big = np.asarray(load_map(BIG_MAP).occupied, dtype=bool)
    return big, mpd_crops(DATA / "mpd", n_small)


def _time_jax(fn, arg, repeats: int) -> tuple[float, float]:
    """(compile + first call, median steady call) seconds of a jitted function."""
    import jax

    start = time.perf_counter()
    jax.block_until_ready(fn(arg))
    first = time.perf_counter() - start
    return first, median_time_s(lambda: jax.block_until_ready(fn(arg)), repeats)


def run_benchmark(quick: bool) -> dict:
    """Times gapjax and the peers on the same inputs; returns the JSON-ready result."""
    import jax

    from gapjax.gaps import GapConfig, gap_map

    n_small = 64 if quick else 1024
    big, small = load_inputs(n_small)
    cfg_big = GapConfig.from_robot(big.shape, 1.0)
    cfg_small = GapConfig.from_robot(small.shape[1:], 1.0)
    single = jax.jit(functools.partial(gap_map, config=cfg_big))
    batched = jax.jit(jax.vmap(functools.partial(gap_map, config=cfg_small)))
    repeats = 3 if quick else 15
    compile_big, t_big = _time_jax(single, big, repeats)
    compile_small, t_small = _time_jax(batched, small, repeats)
    n_peer = 4 if quick else 64
    peers = {
        "scipy_big_s": median_time_s(lambda: scipy_gap_map(big, cfg_big), 1 if quick else 5),
        "scipy_small_s_per_map": median_time_s(
            lambda: [scipy_gap_map(m, cfg_small) for m in small[:n_peer]], 3
        )
        / n_peer,
        "oracle_small_s_per_map": median_time_s(
            lambda: [oracle_gap_map(m, cfg_small) for m in small[:n_peer]], 1
        )
        / n_peer,
    }
    peers["oracle_big_s"] = 0.0 if quick else median_time_s(lambda: oracle_gap_map(big, cfg_big), 1)
    gap_small = t_small / n_small
    return {
        "machine": machine(),
        "quick": quick,
        "big_shape": list(big.shape),
        "small_batch": n_small,
        "gapjax": {
            "big_s": t_big,
            "big_compile_s": compile_big,
            "small_batch_s": t_small,
            "small_s_per_map": gap_small,
            "small_maps_per_s": n_small / t_small,
            "small_compile_s": compile_small,
        },
        "peers": peers,
        "ratios": {
            "scipy_over_gapjax_big": peers["scipy_big_s"] / t_big,
            "scipy_over_gapjax_small": peers["scipy_small_s_per_map"] / gap_small,
            "oracle_over_gapjax_small": peers["oracle_small_s_per_map"] / gap_small,
            "oracle_over_gapjax_big": peers["oracle_big_s"] / t_big,
        },
        "goals": {
            "small_maps_per_s_goal": 20000.0,
            "big_ms_goal": 5.0,
            "small_goal_met": n_small / t_small >= 20000.0,
            "big_goal_met": t_big <= 5e-3,
        },
    }


def format_table(result: dict) -> str:
    """Plain-text table of medians and ratios."""
    g, p, r = result["gapjax"], result["peers"], result["ratios"]
    lines = [
        f"{'case':34s} {'gapjax':>12s} {'scipy':>12s} {'oracle':>12s} "
        f"{'scipy/g':>9s} {'orc/g':>9s}",
        f"{'256x256 map [ms]':34s} {g['big_s'] * 1e3:12.2f} {p['scipy_big_s'] * 1e3:12.2f} "
        f"{p['oracle_big_s'] * 1e3:12.1f} {r['scipy_over_gapjax_big']:9.1f} "
        f"{r['oracle_over_gapjax_big']:9.1f}",
        f"{'30x30, per map [us]':34s} {g['small_s_per_map'] * 1e6:12.2f} "
        f"{p['scipy_small_s_per_map'] * 1e6:12.1f} {p['oracle_small_s_per_map'] * 1e6:12.1f} "
        f"{r['scipy_over_gapjax_small']:9.1f} {r['oracle_over_gapjax_small']:9.1f}",
        f"gapjax batch of {result['small_batch']}: {g['small_maps_per_s']:.0f} maps/s "
        f"(goal 20000); compile {g['big_compile_s']:.2f} s (256) / {g['small_compile_s']:.2f} s "
        "(batch)",
    ]
    return "\n".join(lines)


def main(argv=None) -> dict:
    """Command line entry point; returns the result dict (also written as JSON)."""
    parser = script_parser(__doc__, ROOT / "sweeps" / "results", quick="smoke size (< 30 s)")
    parser.add_argument("--readings", action="store_true", help="also measure the readings")
    args = parser.parse_args(argv)
    result = run_benchmark(args.quick)
    print(format_table(result))
    if args.readings:
        result["readings"] = reading_report()
        print(json.dumps(result["readings"], indent=1))
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_gapmap.json").write_text(json.dumps(result, indent=2))
    return result


ROS_PASSAGES = {  # (row, col) a person sees as a passage: between shelves / between pillars
    "depot": [(219, 305), (197, 337), (219, 370), (240, 338)],
    "tb3_sandbox": [(161, 190), (172, 200), (183, 190), (205, 190)],
}
MOVINGAI_SAMPLE = ("room-32-32-4", "maze-32-32-2", "den312d", "random-64-64-10")


def _mpd_recall(config_for, reading: str) -> list[int]:
    """[found, total] MPD wall openings (width in range, closed on both sides) found exactly."""
    found = total = 0
    for name in MPD_FILES:
        with np.load(DATA / "mpd" / name) as data:
            maps = data["arr_8"] < 0.5
        for occ in maps[::4]:
            config = config_for(occ.shape, reading)
            labels = np.asarray(_gap(occ, config).region_label)
            wall = np.flatnonzero(occ.mean(axis=0) > 0.5)
            runs, n = ndimage.label(~occ[:, wall].any(axis=1))
            for r in range(1, n + 1):
                rows = np.flatnonzero(runs == r)
                closed = 0 < rows[0] and rows[-1] < occ.shape[0] - 1
                if closed and config.min_passable_cells <= len(rows) <= config.max_gap_cells:
                    total += 1
                    inside = labels[np.ix_(rows, wall)]
                    found += int((inside >= 0).all() and len(np.unique(inside)) == 1)
    return [found, total]


def _gap(occ, config):
    from gapjax.gaps import gap_map

    return gap_map(occ, config)


def reading_report() -> dict:
    """Measurements behind the default ``GapConfig.reading`` (see docs/decisions.md)."""
    from gapjax.gaps import GapConfig
    from gapjax.maps import load_map

    def config_for(shape, reading, width=1.0, **kw):
        return GapConfig.from_robot(shape, width, reading=reading, max_regions=256, **kw)

    report = {}
    for reading in ("literal", "passage"):
        row = {"mpd_openings_found_total": _mpd_recall(config_for, reading)}
        for name, cells in ROS_PASSAGES.items():
            grid = load_map(DATA / "ros" / f"{name}.yaml")
            occ = np.asarray(grid.occupied)
            res = float(grid.resolution)
            config = GapConfig.from_metres(occ.shape, res, 0.3, reading=reading, max_regions=256)
            g = _gap(occ, config)
            row[f"{name}_passages_found"] = sum(bool(g.gap_mask[c]) for c in cells)
            row[f"{name}_gap_fraction_of_free"] = float(np.asarray(g.gap_mask).sum() / (~occ).sum())
            row[f"{name}_regions"] = int(g.region_count)
        for name in MOVINGAI_SAMPLE:
            occ = np.asarray(load_map(DATA / "movingai" / "mapf" / f"{name}.map").occupied)
            g = _gap(occ, config_for(occ.shape, reading))
            row[f"{name}_gap_fraction_of_free"] = float(np.asarray(g.gap_mask).sum() / (~occ).sum())
            row[f"{name}_regions"] = int(g.region_count)
        report[reading] = row
    return report


if __name__ == "__main__":
    main()
