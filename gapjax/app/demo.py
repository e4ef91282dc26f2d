"""``gapjax demo``: the embedded default scenario, conventional vs gap pipeline, end to end.

Prints one metrics table (a column per pipeline) and writes one figure: the map with its gap
regions, both pruned global paths and both quintic trajectories.
"""

from __future__ import annotations

import pathlib

import numpy as np
from tabulate import tabulate

from gapjax.app.rows import global_plan_row
from gapjax.episode import PIPELINES, GlobalPlan, PipelineConfig, plan_global
from gapjax.maps.scenarios import default_scenario

METRICS = (
    ("status", "status"),
    ("grid path length [cells]", "length"),
    ("cells expanded", "expanded"),
    ("pruned length [cells]", "pruned_length"),
    ("turning points", "turning_points"),
    ("planning time [ms]", "time_s"),
    ("trajectory status", "traj_status"),
    ("trajectory duration [s]", "traj_duration"),
    ("max curvature [1/m]", "traj_max_curvature"),
    ("min clearance [cells]", "traj_min_clearance"),
    ("QP time [ms]", "qp_time_s"),
)


def _cell(key: str, value):
    if value is None:
        return "-"
    if key.endswith("time_s"):
        return f"{1e3 * value:.2f}"
    return f"{value:.3f}" if isinstance(value, float) else value


def metrics_table(plans: dict[str, GlobalPlan]) -> str:
    plan_rows = [global_plan_row(plan) for plan in plans.values()]
    rows = [[label, *(_cell(key, row.get(key)) for row in plan_rows)] for label, key in METRICS]
    return tabulate(rows, headers=["metric", *plans])


def _trajectory_cells(grid, plan: GlobalPlan) -> np.ndarray | None:
    """Dense trajectory samples as (row, col) cell coordinates for plotting."""
    from gapjax.maps.grid import world_to_cell_float
    from gapjax.trajectory import evaluate, sample_times

    if plan.trajectory is None:
        return None
    traj = plan.trajectory.trajectory
    pos_world = evaluate(traj, sample_times(traj, 32))[0]
    return np.asarray(world_to_cell_float(grid, pos_world))


def write_figure(scenario, plans: dict[str, GlobalPlan], gapmap, path: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gapjax.plot.gaps import plot_gap_map
    from gapjax.plot.grid import plot_grid

    fig, ax = plt.subplots(figsize=(7, 7))
    title = "gapjax demo: paper scenario 4 (reconstruction)"
    plot_grid(ax, scenario.grid.occupied, scenario.start_ij, scenario.goal_ij, title=title)
    plot_gap_map(ax, scenario.grid.occupied, gapmap, annotate=False, arrows=False)
    for (name, plan), color in zip(plans.items(), ("tab:blue", "tab:orange"), strict=True):
        wp = plan.waypoints_ij()
        ax.plot(wp[:, 1], wp[:, 0], "o--", color=color, ms=4, lw=1, label=f"{name}: waypoints")
        dense = _trajectory_cells(scenario.grid, plan)
        if dense is not None:
            ax.plot(dense[:, 1], dense[:, 0], "-", color=color, lw=2, label=f"{name}: trajectory")
    ax.legend(loc="lower left", fontsize=7)
    fig.tight_layout()
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    tmp.replace(path)  # no partial figure on failure


def run_demo(out_dir: pathlib.Path) -> pathlib.Path:
    """Runs both pipelines on the embedded scenario; prints the table, returns the figure."""
    scenario = default_scenario()
    start, goal = scenario.start_ij, scenario.goal_ij
    plans = {
        name: plan_global(scenario.grid, start, goal, PipelineConfig(pipeline=name))
        for name in PIPELINES
    }
    print(metrics_table(plans))
    out_dir.mkdir(parents=True, exist_ok=True)
    figure = out_dir / "demo.png"
    write_figure(scenario, plans, plans["gap"].gapmap, figure)
    print(f"figure: {figure}")
    return figure
