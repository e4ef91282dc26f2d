# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Gap maps on real maps, under both readings
#
# Sec 2.1 of Wang et al. 2025 marks a free cell as a gap cell when a straight run of free
# cells through it, between two "adjacent obstacles", is between the narrowest passable
# width (1.5 x the robot width) and the widest gap (1/6 of the map size) long. The paper does
# not say what makes two obstacles adjacent; `gapjax.GapConfig` offers two readings:
#
# - `"literal"`: the run's two ends lie on different 8-connected obstacles;
# - `"passage"` (the default): the free space continues on both sides of the run for at
#   least its width, so a door in one wall or a corridor between two parts of one obstacle
#   counts too.
#
# This study extracts both readings on the real maps the project ships (MovingAI game and
# city maps, a maze, the ROS navigation maps, the "walls with gaps" planning datasets) for a
# 0.25 m robot, tabulates what each finds and draws them side by side.
#
# A jupytext `py:percent` script: open it as a notebook, or run it as plain Python.
# `GAPJAX_NOTEBOOK_SMOKE=1` keeps to three small maps; `GAPJAX_NOTEBOOK_OUT` is the folder
# for the figure (`notebooks/out` by default); `GAPJAX_ROOT` the checkout (found from the
# working directory by default), whose `tests/data/` holds the maps.

# %%
import dataclasses
import os
import pathlib
import time

import matplotlib

matplotlib.use("Agg")
import jax  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from tabulate import tabulate  # noqa: E402

import gapjax  # noqa: E402
from gapjax.episode import gap_config_for  # noqa: E402
from gapjax.plot.gaps import plot_gap_map  # noqa: E402
from gapjax.testing.data import checkout_root  # noqa: E402

SMOKE = os.environ.get("GAPJAX_NOTEBOOK_SMOKE") == "1"
OUT = pathlib.Path(os.environ.get("GAPJAX_NOTEBOOK_OUT", "notebooks/out"))
OUT.mkdir(parents=True, exist_ok=True)
DATA = checkout_root() / "tests" / "data"
ROBOT = gapjax.RobotConfig()  # 0.25 m radius
READINGS = ("literal", "passage")

# %% [markdown]
# ## The maps
#
# MovingAI maps have no scale; they are read at 1 m a cell (`gapjax.load_map`), so the
# robot is one cell wide there. The ROS maps are at 0.05 m a cell (the robot is 10 cells
# wide); the planning-datasets maps are 32 x 32 at 1 m a cell.

# %%
mpd = {
    name: gapjax.load_mpd(DATA / "mpd" / f"{name}_032_moore_c8.npz", "test")
    for name in ("alternating_gaps", "shifting_gaps")
}
MAP_FILES = {
    "room-32-32-4": DATA / "movingai" / "mapf" / "room-32-32-4.map",
    "maze-32-32-2": DATA / "movingai" / "mapf" / "maze-32-32-2.map",
    "den312d": DATA / "movingai" / "mapf" / "den312d.map",
    "Berlin_1_256": DATA / "movingai" / "mapf" / "Berlin_1_256.map",
    "tb3_sandbox": DATA / "ros" / "tb3_sandbox.yaml",
    "depot": DATA / "ros" / "depot.yaml",
}
SMOKE_MAPS = ("room-32-32-4", "alternating_gaps[0]", "shifting_gaps[0]")
grids = {name: gapjax.load_map(path) for name, path in MAP_FILES.items()}
for name, maps in mpd.items():
    grids[f"{name}[0]"] = gapjax.make_grid(maps.occupied[0], 1.0)
if SMOKE:
    grids = {name: grids[name] for name in SMOKE_MAPS}
print(
    tabulate(
        [[n, f"{g.shape[0]} x {g.shape[1]}", float(g.resolution)] for n, g in grids.items()],
        headers=["map", "cells", "m / cell"],
    )
)

# %% [markdown]
# ## Both readings on every map
#
# One `gapjax.gap_map` call a map and reading, with the planner's settings
# (`gapjax.episode.gap_config_for`: the widest gap 1/6 of the map size, the narrowest 1.5 x
# the robot width, at least one cell). Times are of the compiled call (the first call of a
# shape compiles; it is run once before timing).


# %%
def extract(grid, reading):
    """The gap map of ``grid`` under ``reading`` and its compiled time [s]."""
    config = gap_config_for(grid, ROBOT)
    config = dataclasses.replace(config, reading=reading, max_regions=256)
    occupied = jax.numpy.asarray(grid.occupied)
    jax.block_until_ready(gapjax.gap_map(occupied, config))  # compile
    start = time.perf_counter()
    result = jax.block_until_ready(gapjax.gap_map(occupied, config))
    return result, config, time.perf_counter() - start


gapmaps, rows = {}, []
for name, grid in grids.items():
    for reading in READINGS:
        result, config, seconds = extract(grid, reading)
        gapmaps[name, reading] = result
        valid = np.asarray(result.region_valid)
        widths_m = np.asarray(result.region_width)[valid] * float(grid.resolution)
        rows.append(
            {
                "map": name,
                "reading": reading,
                "gap cells": int(np.asarray(result.gap_mask).sum()),
                "regions": int(result.region_count),
                "overflow": bool(result.overflow),
                "min width [m]": float(widths_m.min()) if len(widths_m) else float("nan"),
                "median width [m]": float(np.median(widths_m)) if len(widths_m) else float("nan"),
                "widest allowed [m]": config.max_gap_cells * float(grid.resolution),
                "ms": 1e3 * seconds,
            }
        )
print(tabulate(rows, headers="keys", floatfmt=".3g"))

# %% [markdown]
# ## What each reading finds that the other does not
#
# Cells marked by one reading only. The literal reading marks every run that ends on two
# different obstacles, so among scattered obstacles (room-32-32-4, the city, the ROS maps)
# whole room interiors become gap cells, merged into a few large regions. The passage
# reading asks for free depth on both sides of the run, which keeps it to doors and
# corridors (many small regions), and it also marks doors cut into one wall (both ends on
# one obstacle: the passage-only cells of the maze and den312d). On the walls-with-gaps
# maps, one door in one wall of two obstacles, the two readings agree.

# %%
differences = []
for name in grids:
    literal = np.asarray(gapmaps[name, "literal"].gap_mask)
    passage = np.asarray(gapmaps[name, "passage"].gap_mask)
    both = int((literal & passage).sum())
    differences.append(
        [name, both, int((literal & ~passage).sum()), int((passage & ~literal).sum())]
    )
print(tabulate(differences, headers=["map", "both", "literal only", "passage only"]))

# %% [markdown]
# ## Figure: both readings side by side
#
# Obstacles dark, gap cells orange, one blue marker at each region's middle point (Eq 4's
# r), its orientation across the gap drawn as a segment of the region's width.

# %%
names = list(grids)
fig, axes = plt.subplots(len(names), 2, figsize=(9, 4.5 * len(names)), squeeze=False)
for row, name in enumerate(names):
    for column, reading in enumerate(READINGS):
        ax = axes[row, column]
        plot_gap_map(ax, grids[name], gapmaps[name, reading], annotate=False)
        count = int(gapmaps[name, reading].region_count)
        ax.set_title(f"{name}: {reading} ({count} regions)", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
fig.tight_layout()
figure = OUT / "gap_maps_study.png"
fig.savefig(figure, dpi=80)
plt.close(fig)
print(f"figure: {figure}")
