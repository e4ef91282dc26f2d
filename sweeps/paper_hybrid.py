"""The paper's hybrid experiments (Sec 3.2, Tables 3-6), reconstructed: closed-loop episodes of
the gap pipeline, the conventional one and each ablation on the reconstructed scenarios 3-4
and on generated continuous-narrow-gap scenarios.

Scenarios: paper 3 and 4 (`gapjax.maps.paper_scenario`), and ``--count`` generated ones
(`gapjax.maps.generators.narrow_gap_scenarios`: 30 x 30 cells at 1/3 m, walls 1-4, gap width
1.5-4 robot widths, gaps offset). ``--seed 2`` (the default) is the report set; seed 1 is
the set the episode defaults were chosen on (docs/decisions.md).

Every pipeline of `gapjax.episode.PIPELINES` runs every scenario with its default weights,
the default `EpisodeConfig`, float64 (``--float32`` for single precision), through 16
vmapped slots refilled as episodes end (`gapjax.episode.run_in_batches`). Reported per
pipeline: success rate with a 95% bootstrap interval (over scenarios), collisions,
statuses, and over the successful episodes motion time, driven length, average curvature
and tracking error; and the paired
difference of each pipeline to "conventional" on the scenarios both solve (mean, 95%
bootstrap interval, relative %). Writes
``sweeps/results/paper_hybrid.json``.

Each pipeline runs in a child process, ``--jobs`` (2) at a time.

Usage: python sweeps/paper_hybrid.py [--count N] [--seed S] [--pipelines A,B] [--name NAME]
       [--jobs J] [--float32] [--quick] [--out DIR]
"""

from __future__ import annotations

import argparse
import collections
import concurrent.futures
import json
import pathlib
import sys
import time

from gapjax.core.xla import NO_YNN_FUSION, add_xla_flag

add_xla_flag(NO_YNN_FUSION)  # before JAX starts its backend: the DWA's gathers fuse

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from gapjax.core.status import status_name  # noqa: E402
from gapjax.episode import (  # noqa: E402
    PIPELINES,
    EpisodeConfig,
    Metrics,
    pipeline_weights,
    prepare_episode,
    run_in_batches,
)
from gapjax.local import DWAConfig  # noqa: E402
from gapjax.maps.generators import narrow_gap_scenarios  # noqa: E402
from gapjax.maps.scenarios import paper_scenario  # noqa: E402
from gapjax.testing.bench import (  # noqa: E402
    bootstrap_interval,
    machine,
    run_json_child,
    write_report,
)

ROOT = pathlib.Path(__file__).resolve().parents[1]
METRICS = ("motion_time_s", "path_length_m", "avg_curvature", "tracking_error_m")
BATCH = 16


def scenarios(count: int, seed: int) -> dict[str, object]:
    """Named scenarios: paper3, paper4, then gen000...; all 30 x 30."""
    named = {"paper3": paper_scenario(3), "paper4": paper_scenario(4)}
    for k, scenario in enumerate(narrow_gap_scenarios(seed, count)):
        named[f"gen{k:03d}"] = scenario
    return named


def run_pipeline(named: dict, pipeline: str, config: EpisodeConfig) -> tuple[dict, dict]:
    """Per-scenario rows of one pipeline, and its timing split."""
    weights = pipeline_weights(pipeline, jnp.result_type(float))
    names = list(named)
    prepared = []
    for name in names:
        s = named[name]
        start, goal, yaw = np.asarray(s.start_ij), np.asarray(s.goal_ij), float(s.start_yaw)
        prepared.append(prepare_episode(s.grid, start, goal, yaw, pipeline, config))
    t0 = time.perf_counter()  # compiles, and runs one batch, outside the timing
    run_in_batches(prepared[:BATCH], weights, BATCH)
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    episodes = run_in_batches(prepared, weights, BATCH)
    local_s = time.perf_counter() - t0
    rows = {}
    for name, one, episode in zip(names, prepared, episodes, strict=True):
        row = {field: float(getattr(episode.metrics, field)) for field in Metrics._fields}
        row["status"] = status_name(episode.status)
        row["qp_s"] = one.qp_s
        rows[name] = row
    global_s = sum(one.global_s for one in prepared)
    timing = {"global_s": global_s, "local_s": local_s, "compile_s": compile_s}
    return rows, timing


def _child_args(args, pipeline: str) -> list[str]:
    argv = [sys.executable, __file__, "--child", pipeline, "--count", str(args.count)]
    argv += ["--seed", str(args.seed)]
    return argv + [
        flag for flag, on in (("--quick", args.quick), ("--float32", args.float32)) if on
    ]


def run_in_child(args, pipeline: str) -> tuple[dict, dict]:
    """`run_pipeline` in a fresh child process (each compiles its own programs: one process
    accumulating every pipeline's programs ran out of memory maps), its rows and timing."""
    result = run_json_child(_child_args(args, pipeline), pipeline)
    return result["rows"], result["timing"]


def summarize(rows: dict, baseline: dict | None, rng) -> dict:
    """Success rate and interval, statuses, metric means over successes, paired differences."""
    names = [n for n in rows if n.startswith("gen")]
    success = np.array([rows[n]["success"] for n in names], float)
    out = {
        "scenarios": len(names),
        "success_rate": float(success.mean()) if len(names) else float("nan"),
        "success_ci95": bootstrap_interval(success, rng),
        "collisions": int(sum(rows[n]["collision"] for n in names)),
        "statuses": dict(collections.Counter(rows[n]["status"] for n in names)),
    }
    solved = [n for n in names if rows[n]["success"]]
    for metric in METRICS:
        values = np.array([rows[n][metric] for n in solved])
        out[metric] = float(values.mean()) if len(values) else float("nan")
    if baseline is not None:
        both = [n for n in solved if baseline[n]["success"]]
        out["paired_scenarios"] = len(both)
        for metric in METRICS:
            ours = np.array([rows[n][metric] for n in both])
            theirs = np.array([baseline[n][metric] for n in both])
            diff = ours - theirs
            out[f"{metric}_diff"] = float(diff.mean()) if len(both) else float("nan")
            out[f"{metric}_diff_ci95"] = bootstrap_interval(diff, rng)
            out[f"{metric}_diff_pct"] = (
                float(100 * diff.sum() / theirs.sum()) if len(both) else float("nan")
            )
    return out


def print_table(report: dict) -> None:
    print(f"\n{report['scenarios']} generated scenarios (seed {report['seed']})")
    head = f"{'pipeline':<28}{'success':>8}{'95% CI':>15}{'coll':>6}{'time s':>8}{'len m':>7}"
    print(head + f"{'curv':>7}{'err m':>7}{'d time %':>10}{'d len %':>9}")
    for name, s in report["summary"].items():
        ci = "[{:.2f}, {:.2f}]".format(*s["success_ci95"])
        cells = (
            f"{name:<28}{s['success_rate']:>8.2f}{ci:>15}{s['collisions']:>6}"
            f"{s['motion_time_s']:>8.1f}{s['path_length_m']:>7.2f}{s['avg_curvature']:>7.2f}"
            f"{s['tracking_error_m']:>7.3f}"
        )
        dt, dl = s.get("motion_time_s_diff_pct"), s.get("path_length_m_diff_pct")
        print(cells + (f"{dt:>10.1f}{dl:>9.1f}" if dt is not None else f"{'-':>10}{'-':>9}"))
    print("\npaper scenarios (status, motion time s, driven length m)")
    for name, rows in report["paper"].items():
        cells = [f"{r['status']} {r['motion_time_s']:.1f} {r['path_length_m']:.2f}" for r in rows]
        print(f"{name:<28}" + "   ".join(f"{c:<24}" for c in cells))


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=200, help="generated scenarios")
    parser.add_argument("--seed", type=int, default=2, help="generator seed (2: report set)")
    parser.add_argument("--quick", action="store_true", help="smoke size (4 scenarios)")
    parser.add_argument("--float32", action="store_true", help="single precision")
    parser.add_argument(
        "--pipelines", default=",".join(PIPELINES), help="comma-separated (conventional first)"
    )
    parser.add_argument("--name", default="paper_hybrid", help="results file name (no .json)")
    parser.add_argument("--out", default=str(ROOT / "sweeps" / "results"))
    parser.add_argument("--jobs", type=int, default=2, help="pipelines run at once (processes)")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    jax.config.update("jax_enable_x64", not args.float32)
    config = EpisodeConfig()
    if args.quick:
        args.count = 2
        config = EpisodeConfig(dwa=DWAConfig(num_v=9, num_w=15, horizon_steps=10))
    count = args.count
    if args.child:
        rows, timing = run_pipeline(scenarios(count, args.seed), args.child, config)
        print(json.dumps({"rows": rows, "timing": timing}))
        return {}
    t0 = time.perf_counter()
    pipelines = args.pipelines.split(",")
    if "conventional" not in pipelines:
        raise SystemExit("--pipelines must include conventional (the paired baseline)")
    order = ["conventional"] + [p for p in pipelines if p != "conventional"]
    with concurrent.futures.ThreadPoolExecutor(max(1, args.jobs)) as pool:
        results = dict(zip(order, pool.map(lambda p: run_in_child(args, p), order), strict=True))
    rows = {name: result[0] for name, result in results.items()}
    timing = {name: result[1] for name, result in results.items()}
    rng = np.random.default_rng(0)
    summary = {
        name: summarize(r, None if name == "conventional" else rows["conventional"], rng)
        for name, r in rows.items()
    }
    paper = {name: [rows[name][s] for s in ("paper3", "paper4")] for name in rows}
    report = {
        "quick": args.quick,
        "machine": machine(),
        "seed": args.seed,
        "scenarios": count,
        "config": {"samples": config.dwa.num_samples, "max_steps": config.max_steps},
        "dtype": jnp.dtype(jnp.result_type(float)).name,
        "summary": summary,
        "paper": paper,
        "timing": timing,
        "rows": rows,
        "wall_s": time.perf_counter() - t0,
    }
    print_table(report)
    write_report(report, args.out, f"{args.name}.json")
    return report


if __name__ == "__main__":
    main()
