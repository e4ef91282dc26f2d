"""What a finished sweep says: success with 95% bootstrap intervals per (pipeline, point of the
axes), and paired differences between pipelines on the same episodes.

A point is the values of the columns that vary over the sweep among the weights (``w_*``),
the static settings (``s_*``) and the robot radius. Pairs are rows of two pipelines with the
same source, seed, case and point.
"""

from __future__ import annotations

import collections

import numpy as np
import pyarrow as pa
from tabulate import tabulate

from gapjax.sweep.stats import bootstrap_interval

KEY_COLUMNS = ("source", "seed", "case")
PROVENANCE = ("gapjax_version", "jax_version", "git_commit", "cpu")


def axis_columns(rows: list[dict]) -> list[str]:
    """The weight, static and radius columns whose value varies among the rows of one
    pipeline (the spec's axes; pipelines' own defaults differ but are no axis)."""
    names = [n for n in rows[0] if n.startswith(("w_", "s_")) or n == "radius_m"]
    values = collections.defaultdict(set)
    for row in rows:
        for name in names:
            values[(row["pipeline"], name)].add(row[name])
    return [n for n in names if any(len(v) > 1 for (_, name), v in values.items() if name == n)]


def summarize(table: pa.Table, seed: int = 0, by: tuple[str, ...] = ()) -> dict:
    """The summary of a sweep's rows (`gapjax.sweep.read_rows`): per group and paired
    (module docstring); ``by``: more columns that split the groups (``source_kind``,
    ``label``, ...); intervals drawn with ``numpy.random.default_rng(seed)``."""
    rng = np.random.default_rng(seed)
    rows = table.to_pylist()
    unknown = [name for name in by if name not in table.column_names]
    if unknown:
        raise ValueError(f'no column {unknown[0]!r} to group by (docs/sweeps.md, "The rows")')
    axes = list(dict.fromkeys([*by, *axis_columns(rows)]))
    by_group = collections.defaultdict(list)
    for row in rows:
        by_group[(row["pipeline"], tuple(row[a] for a in axes))].append(row)
    groups = [
        _group(pipeline, dict(zip(axes, point, strict=True)), members, rng)
        for (pipeline, point), members in sorted(by_group.items(), key=lambda item: item[0])
    ]
    pipelines = list(dict.fromkeys(row["pipeline"] for row in rows))
    return {
        "episodes": len(rows),
        "axes": axes,
        "groups": groups,
        "paired": _paired(rows, axes, pipelines, rng),
        "provenance": {name: sorted({str(row[name]) for row in rows}) for name in PROVENANCE},
    }


def _group(pipeline: str, point: dict, members: list[dict], rng) -> dict:
    success = np.array([m["success"] for m in members], float)
    arrived = [m for m in members if m["success"]]
    return {
        "pipeline": pipeline,
        "point": point,
        "episodes": len(members),
        "success_rate": float(success.mean()),
        "success_ci95": bootstrap_interval(success, rng),
        "collisions": int(sum(m["collision"] or m["disc_collision"] for m in members)),
        "statuses": dict(collections.Counter(m["status"] for m in members)),
        "median_motion_time_s": _median([m["motion_time_s"] for m in arrived]),
        "median_min_clearance_m": _median([m["min_clearance_m"] for m in arrived]),
    }


def _median(values) -> float | None:
    return float(np.median(values)) if values else None


def baseline_pipeline(pipelines: list[str]) -> str:
    """The pipeline the others are paired with: "conventional" when there, else the first."""
    return "conventional" if "conventional" in pipelines else pipelines[0]


def _paired(rows: list[dict], axes: list[str], pipelines: list[str], rng) -> list[dict]:
    if len(pipelines) < 2:
        return []
    base = baseline_pipeline(pipelines)
    key = lambda r: tuple(r[c] for c in KEY_COLUMNS) + tuple(r[a] for a in axes)  # noqa: E731
    theirs = {key(r): r for r in rows if r["pipeline"] == base}
    out = []
    for pipeline in sorted(pipelines):
        if pipeline == base:
            continue
        by_point = collections.defaultdict(list)
        for row in rows:
            if row["pipeline"] == pipeline and key(row) in theirs:
                by_point[tuple(row[a] for a in axes)].append((row, theirs[key(row)]))
        for point, pairs in by_point.items():
            success = [float(a["success"]) - float(b["success"]) for a, b in pairs]
            both = [(a, b) for a, b in pairs if a["success"] and b["success"]]
            time = [a["motion_time_s"] - b["motion_time_s"] for a, b in both]
            base_time = sum(b["motion_time_s"] for _, b in both)
            out.append(
                {
                    "pipeline": pipeline,
                    "baseline": base,
                    "point": dict(zip(axes, point, strict=True)),
                    "pairs": len(pairs),
                    "success_diff": float(np.mean(success)),
                    "success_diff_ci95": bootstrap_interval(success, rng),
                    "both_arrived": len(both),
                    "motion_time_diff_s": float(np.mean(time)) if time else None,
                    "motion_time_diff_ci95": bootstrap_interval(time, rng),
                    "motion_time_diff_pct": 100 * sum(time) / base_time if both else None,
                }
            )
    return out


def _point_text(point: dict) -> str:
    return " ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in point.items())


def _interval(values) -> str:
    low, high = values
    return "" if low != low else f"[{low:.2f}, {high:.2f}]"


def format_summary(summary: dict) -> str:
    """The summary as text tables: groups, then paired differences."""
    rows = [
        [
            g["pipeline"],
            _point_text(g["point"]),
            g["episodes"],
            f"{g['success_rate']:.3f}",
            _interval(g["success_ci95"]),
            g["collisions"],
            "" if g["median_motion_time_s"] is None else f"{g['median_motion_time_s']:.1f}",
        ]
        for g in summary["groups"]
    ]
    head = ["pipeline", "point", "episodes", "success", "95% CI", "collisions", "median time s"]
    text = tabulate(rows, head, tablefmt="github")
    if summary["paired"]:
        paired = [
            [
                f"{p['pipeline']} - {p['baseline']}",
                _point_text(p["point"]),
                p["pairs"],
                f"{p['success_diff']:+.3f}",
                _interval(p["success_diff_ci95"]),
                p["both_arrived"],
                "" if p["motion_time_diff_s"] is None else f"{p['motion_time_diff_s']:+.2f}",
                _interval(p["motion_time_diff_ci95"]),
                "" if p["motion_time_diff_pct"] is None else f"{p['motion_time_diff_pct']:+.1f}",
            ]
            for p in summary["paired"]
        ]
        head = ["paired", "point", "pairs", "d success", "95% CI", "both", "d time s", "95% CI"]
        head.append("d time %")
        text += "\n\n" + tabulate(paired, head, tablefmt="github")
    cpus = ", ".join(summary["provenance"]["cpu"])
    return text + f"\n\n{summary['episodes']} episodes; CPU: {cpus}"


def arrival_summary(rows: list[dict], rng) -> dict:
    """Arrivals of a list of episode rows (`gapjax.sweep` rows or a study's, with success,
    collision, status, motion_time_s, min_clearance_m, recoveries, replans and a
    ``speed_fraction``: average speed over the reference's length / the speed limit): the
    arrival rate with its 95% bootstrap interval (``rng``), the statuses, and over the
    arrivals the mean speed fraction (with its interval), the median motion time and the
    10th percentile of the smallest clearance."""
    success = np.array([r["success"] for r in rows], float)
    arrived = [r for r in rows if r["success"]]
    speed = np.array([r["speed_fraction"] for r in arrived])
    clearance = np.array([r["min_clearance_m"] for r in arrived])
    return {
        "worlds": len(rows),
        "arrived": len(arrived),
        "arrival_rate": float(success.mean()),
        "arrival_ci95": bootstrap_interval(success, rng),
        "collisions": int(sum(r["collision"] for r in rows)),
        "statuses": dict(collections.Counter(r["status"] for r in rows)),
        "speed_fraction": float(speed.mean()) if len(speed) else None,
        "speed_fraction_ci95": bootstrap_interval(speed, rng) if len(speed) else None,
        "median_motion_time_s": float(np.median([r["motion_time_s"] for r in arrived]))
        if arrived
        else None,
        "min_clearance_m_p10": float(np.percentile(clearance, 10)) if len(clearance) else None,
        "recoveries": int(sum(r["recoveries"] for r in rows)),
        "replans": int(sum(r["replans"] for r in rows)),
    }
