"""``gapjax demo``: the embedded default scenario end to end, a table and a figure."""

from __future__ import annotations

import pathlib

import numpy as np
from tabulate import tabulate

from gapjax.scenarios import default_scenario


def scenario_rows(scenario) -> list[list]:
    occupied = np.asarray(scenario.grid.occupied)
    start, goal = np.asarray(scenario.start_ij), np.asarray(scenario.goal_ij)
    return [
        ["map [cells]", f"{occupied.shape[1]} x {occupied.shape[0]}"],
        ["resolution [m/cell]", f"{float(scenario.grid.resolution):.3f}"],
        ["free fraction", f"{1 - occupied.mean():.3f}"],
        ["start (x, y)", f"({start[1]}, {start[0]})"],
        ["goal (x, y)", f"({goal[1]}, {goal[0]})"],
    ]


def write_figure(scenario, path: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gapjax.plot.grid import plot_grid

    fig, ax = plt.subplots(figsize=(6, 6))
    plot_grid(
        ax,
        scenario.grid.occupied,
        scenario.start_ij,
        scenario.goal_ij,
        title="gapjax demo: paper scenario 4 (reconstruction)",
    )
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    tmp.replace(path)  # no partial figure on failure


def run_demo(out_dir: pathlib.Path) -> pathlib.Path:
    """Runs the demo on the embedded scenario; returns the figure path."""
    scenario = default_scenario()
    out_dir.mkdir(parents=True, exist_ok=True)
    print(tabulate(scenario_rows(scenario), headers=["scenario", "value"]))
    figure = out_dir / "demo.png"
    write_figure(scenario, figure)
    print(f"figure: {figure}")
    return figure
