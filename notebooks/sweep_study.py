# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # A sweep study: gap width against the DWA's gap weight
#
# The gap pipeline in closed loop on generated narrow-gap scenarios (`narrow_gaps`: walls
# across a 30 x 30 map, each pierced by one gap), binned by the gap's width in robot
# diameters, against the DWA's gap weight (the paper's eta, Eq 10-11). One sweep spec, run by
# `gapjax.sweep.run_sweep` (what `gapjax sweep SPEC --out DIR` runs): the weight axis is
# traced, so every weight runs through one compiled program; the rows are read back as a
# pyarrow table and pivoted into heatmaps of success and motion time.
#
# A jupytext `py:percent` script: open it as a notebook, or run it as plain Python.
# `GAPJAX_NOTEBOOK_SMOKE=1` runs a smoke size (what the test suite runs);
# `GAPJAX_NOTEBOOK_OUT` names the output folder (default `notebooks/out`).

# %%
import os
import pathlib
import shutil

import jax
import matplotlib

jax.config.update("jax_enable_x64", True)  # float64 episodes, the specs' default dtype
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402
from tabulate import tabulate  # noqa: E402

from gapjax import sweep  # noqa: E402
from gapjax.plot.sweeps import plot_heatmap  # noqa: E402

OUT = pathlib.Path(os.environ.get("GAPJAX_NOTEBOOK_OUT", "notebooks/out"))
OUT.mkdir(parents=True, exist_ok=True)
SMOKE = os.environ.get("GAPJAX_NOTEBOOK_SMOKE") == "1"

# %% [markdown]
# ## The spec
#
# The spec is written to `OUT/sweep_study.yaml` (run it with `gapjax sweep` too). One
# scenario source per width bin (`params.gap_multiples`: the gap's width is drawn
# uniformly in the bin, in robot diameters of the 0.25 m robot), a fresh seed (7) that no
# default was chosen on, and the gap weight as a traced axis.

# %%
if SMOKE:
    BINS, COUNT, GAP_WEIGHTS = [(1.4, 2.0), (2.5, 4.0)], 1, [0.0, 1.0]
    STATIC = {"samples": 135, "max_steps": 400, "horizon_steps": 10}
else:
    BINS, COUNT = [(1.3, 1.6), (1.6, 2.0), (2.0, 2.5), (2.5, 3.2), (3.2, 4.0)], 20
    GAP_WEIGHTS = [0.0, 0.25, 0.5, 1.0, 2.0]
    STATIC = {"samples": 4097, "max_steps": 1000}
raw = {
    "scenarios": [
        {"generator": "narrow_gaps", "count": COUNT, "seed": 7}
        | {"params": {"gap_multiples": list(b)}}
        for b in BINS
    ],
    "pipelines": ["gap"],
    "weights": {"gap": GAP_WEIGHTS},
    "static": STATIC,
}
spec_file = OUT / "sweep_study.yaml"
spec_file.write_text(yaml.safe_dump(raw, sort_keys=False))
spec = sweep.load_spec(spec_file)
rows_dir = OUT / "sweep_study_rows"
shutil.rmtree(rows_dir, ignore_errors=True)  # a fresh run (the same folder would resume)
result = sweep.run_sweep(spec, rows_dir, quiet=True)
rows = sweep.read_rows(rows_dir).to_pydict()
print(f"{len(rows['row_id'])} episodes")

# %% [markdown]
# ## Success and motion time per (width bin, gap weight)
#
# Success is the fraction of arrivals (no collision, no time-out); the motion time is the
# median over the arrivals (blank where none arrived).

# %%
source = np.asarray(rows["source"])
weight = np.asarray(rows["w_gap"])
success = np.asarray(rows["success"], bool)
motion = np.asarray(rows["motion_time_s"], float)
shape = (len(BINS), len(GAP_WEIGHTS))
success_rate, median_time = np.full(shape, np.nan), np.full(shape, np.nan)
for b in range(len(BINS)):
    for k, w in enumerate(GAP_WEIGHTS):
        cell = (source == b) & np.isclose(weight, w)
        success_rate[b, k] = success[cell].mean()
        if (cell & success).any():
            median_time[b, k] = np.median(motion[cell & success])
bin_labels = [f"{low:g}-{high:g} d" for low, high in BINS]
table = [[label, *success_rate[b]] for b, label in enumerate(bin_labels)]
print(tabulate(table, headers=["gap width", *(f"eta={w:g}" for w in GAP_WEIGHTS)], floatfmt=".2f"))

# %%
fig, (left, right) = plt.subplots(1, 2, figsize=(11, 0.7 * len(BINS) + 2))
columns = [f"{w:g}" for w in GAP_WEIGHTS]
image = plot_heatmap(left, success_rate, bin_labels, columns, "success rate")
fig.colorbar(image, ax=left)
image = plot_heatmap(right, median_time, bin_labels, columns, "median motion time [s]", "{:.1f}")
fig.colorbar(image, ax=right)
for ax in (left, right):
    ax.set_xlabel("DWA gap weight (eta)")
left.set_ylabel("gap width [robot diameters]")
fig.tight_layout()
figure = OUT / "sweep_study.png"
fig.savefig(figure, dpi=100)
print(f"figure: {figure}")
