# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Global planning on the paper's scenarios
#
# The global half of Wang et al. 2025 on the four reconstructed 30 x 30 scenarios
# (`gapjax.paper_scenario`): gap map -> A* -> pruning -> quintic trajectory, for the
# conventional pipeline (exact octile A*, line-of-sight pruning) and the gap pipeline
# (Eq 1-5 heuristic, gap-point pruning). The layouts are reconstructions from the paper's
# text, so the numbers are this library's, not the paper's Tables 1-4.
#
# A jupytext `py:percent` script: open it as a notebook, or run it as plain Python. The test
# suite runs it with `GAPJAX_NOTEBOOK_OUT` pointing at a temporary folder.

# %%
import os
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from tabulate import tabulate  # noqa: E402

import gapjax  # noqa: E402
from gapjax.app import global_plan_row  # noqa: E402
from gapjax.plot.gaps import plot_gap_map  # noqa: E402
from gapjax.plot.grid import cells_xy  # noqa: E402

OUT = pathlib.Path(os.environ.get("GAPJAX_NOTEBOOK_OUT", "notebooks/out"))
OUT.mkdir(parents=True, exist_ok=True)
ROBOT = gapjax.RobotConfig()  # 0.25 m radius: 0.75 cells at 1/3 m per cell

# %% [markdown]
# ## Plan every scenario with both pipelines

# %%
plans = {}
for number in (1, 2, 3, 4):
    scenario = gapjax.paper_scenario(number)
    for pipeline in ("conventional", "gap"):
        config = gapjax.PipelineConfig(pipeline=pipeline, robot=ROBOT, count_expanded=True)
        plans[number, pipeline] = gapjax.plan_global(
            scenario.grid, scenario.start_ij, scenario.goal_ij, config
        )

KEYS = (
    "status",
    "length",
    "expanded",
    "pruned_length",
    "turning_points",
    "traj_status",
    "traj_duration",
    "traj_max_curvature",
    "traj_min_clearance",
)
table = {key: global_plan_row(plan) for key, plan in plans.items()}
rows = [[n, p, *(row.get(k) for k in KEYS)] for (n, p), row in table.items()]
print(tabulate(rows, headers=["scenario", "pipeline", *KEYS], floatfmt=".3f"))

# %% [markdown]
# ## Cells expanded and path lengths, gap relative to conventional
#
# `expanded` follows one rule for both pipelines (`gapjax.search.best_first`): the cells a
# best-first A* with the pipeline's heuristic closes, ties to the highest g, then the lowest
# raster index. The gap pipeline's search is that best-first A*; the conventional one runs
# the relaxation engine and counts with a best-first run of the octile heuristic.

# %%
for number in (1, 2, 3, 4):
    conv, gap = table[number, "conventional"], table[number, "gap"]
    if "OK" not in (conv["status"], gap["status"]) or not conv["expanded"]:
        # scenario 1's reconstructed goal lies next to a block (1/6 m from it): the 0.25 m
        # robot does not fit there
        print(f"scenario {number}: no path for the robot ({conv['status']}, {gap['status']})")
        continue
    print(
        f"scenario {number}: expanded x{gap['expanded'] / conv['expanded']:.2f}, "
        f"grid length x{gap['length'] / conv['length']:.3f}, "
        f"pruned length x{gap['pruned_length'] / conv['pruned_length']:.3f}"
    )

# %% [markdown]
# ## Figure: gap regions, waypoints and trajectories

# %%
fig, axes = plt.subplots(2, 2, figsize=(10, 10))
for ax, number in zip(axes.ravel(), (1, 2, 3, 4), strict=True):
    scenario = gapjax.paper_scenario(number)
    grid = scenario.grid
    plot_gap_map(ax, grid, plans[number, "gap"].gapmap, annotate=False, arrows=False)
    for cell, marker, color in (
        (scenario.start_ij, "o", "tab:green"),
        (scenario.goal_ij, "*", "tab:red"),
    ):
        ax.plot(*cells_xy(grid, cell), marker, color=color, ms=9)
    ax.set_title(f"scenario {number}")
    for pipeline, color in (("conventional", "tab:blue"), ("gap", "tab:orange")):
        waypoints = cells_xy(grid, plans[number, pipeline].waypoints_ij())
        ax.plot(waypoints[:, 0], waypoints[:, 1], "o-", color=color, ms=3, label=pipeline)
    ax.legend(loc="best", fontsize=7)
fig.tight_layout()
figure = OUT / "global_planning_study.png"
fig.savefig(figure, dpi=100)
print(f"figure: {figure}")
