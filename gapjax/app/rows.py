"""JSON-ready rows (plain dicts) from the array results of the global half (eager)."""

from __future__ import annotations

import math

import numpy as np

from gapjax.core.status import Status, status_name
from gapjax.episode import GlobalPlan
from gapjax.trajectory import TrajectoryResult, trajectory_summary


def finite_or_none(value) -> float | None:
    """``float(value)``, or None where it is not finite (JSON has no inf / NaN)."""
    value = float(value)
    return value if math.isfinite(value) else None


def path_row(path, time_s: float) -> dict:
    """The CLI contract's fields of one query's `gapjax.episode.GlobalPath` (no query axis).

    Returns:
      dict with status, length, expanded (`gapjax.search.PlanResult.expanded`; None when not
      counted), iterations, closed (the engine's own count), pruned_length, pruned_status,
      turning_points, time_s and pruned_xy (waypoints as [x, y] cells; empty without a path).
      Lengths and turning points are None without a path.
    """
    result, pruned, turns = path
    ok = int(result.status) == Status.OK
    waypoints = np.asarray(pruned.waypoints_ij)[: int(pruned.count)]
    return {
        "status": status_name(result.status),
        "length": finite_or_none(result.length),
        "expanded": int(result.expanded) if int(result.expanded) >= 0 else None,
        "iterations": int(result.iterations),
        "closed": int(result.closed),
        "pruned_length": finite_or_none(pruned.length) if ok else None,
        "pruned_status": status_name(pruned.status),
        "turning_points": int(turns) if ok else None,
        "time_s": time_s,
        "pruned_xy": waypoints[:, ::-1].tolist() if ok else [],
    }


def trajectory_row(result: TrajectoryResult) -> dict:
    """`gapjax.trajectory.trajectory_summary` with the status as a name (CLI contract)."""
    row = trajectory_summary(result)
    row["traj_status"] = status_name(row["traj_status"])
    return row


def global_plan_row(plan: GlobalPlan) -> dict:
    """`path_row` of a `GlobalPlan` plus its trajectory's `trajectory_row` when it has one."""
    row = path_row(plan.path, plan.time_s)
    if plan.trajectory is not None:
        row.update(trajectory_row(plan.trajectory))
    return row
