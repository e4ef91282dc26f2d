# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Gradient tuning of the DWA weights against black-box tuners
#
# `gapjax tune` tunes the gap pipeline's DWA weights on a tune spec's `train` scenarios and
# picks its result on the `validate` ones: Adam on the gradient of short soft windows started
# from states of the hard (deployed) rollouts, against CMA-ES, TPE and random search, each
# charged in simulated episodes (docs/tuning.md).
#
# Part 1 reads the committed study (`sweeps/results/tune_narrow_gaps.json`, written by
# `sweeps/tune_study.py` on `sweeps/specs/tune_narrow_gaps.yaml`): its learning curves and
# its held-out comparison. Part 2 runs tuners here through the public API
# (`gapjax.tuning.load_tune_spec`, `run_tune`, `evaluate`).
#
# A jupytext `py:percent` script: open it as a notebook, or run it as plain Python.
# `GAPJAX_NOTEBOOK_SMOKE=1` runs a smoke size (what the test suite runs);
# `GAPJAX_NOTEBOOK_OUT` names the output folder (default `notebooks/out`).

# %%
import dataclasses
import json
import os
import pathlib

import jax
import numpy as np
import yaml
from tabulate import tabulate

from gapjax import tuning
from gapjax.plot.tuning import learning_curves
from gapjax.testing.data import checkout_root

jax.config.update("jax_enable_x64", True)  # float64 episodes, the specs' default dtype

ROOT = checkout_root()
OUT = pathlib.Path(os.environ.get("GAPJAX_NOTEBOOK_OUT", "notebooks/out"))
OUT.mkdir(parents=True, exist_ok=True)
SMOKE = os.environ.get("GAPJAX_NOTEBOOK_SMOKE") == "1"
STUDY = ROOT / "sweeps" / "results" / "tune_narrow_gaps.json"

# %% [markdown]
# ## 1. The committed study: learning curves
#
# Validation success and the mean motion time of the validation arrivals against the
# training episodes each tuner simulated (Adam: 600; the black-box tuners: 3,000).

# %%
study = json.loads(STUDY.read_text())
runs = {name: study["runs"][name]["curve"] for name in ("adam", "cma", "tpe", "random")}
learning_curves(runs, OUT / "tuning_study_committed.png", "tune_narrow_gaps (committed)")
rows = [
    [name, f"{run['episodes']:.0f}", *(f"{v:.2f}" for v in run["weights"].values())]
    for name, run in study["runs"].items()
]
print(tabulate(rows, headers=["run", "episodes", *study["parameters"]]))

# %% [markdown]
# ## 1b. Held out: tuned against the defaults
#
# Each held-out set was used for no choice (fresh seeds, a larger map size, MovingAI and ROS
# depot queries). `time_vs_default_s` is the paired difference of the motion times over the
# episodes every weight set arrived on, with its 95% bootstrap interval.

# %%
rows = []
for family, result in study["held_out"].items():
    for name, metrics in result["weights"].items():
        low, high = metrics["time_vs_default_ci95"]
        rows.append(
            [family, name, f"{metrics['success']:.3f}", metrics["collisions"],
             f"{metrics['time_vs_default_s']:+.2f} [{low:+.2f}, {high:+.2f}]"]
        )  # fmt: skip
print(
    tabulate(
        rows, headers=["held-out set", "weights", "success", "collisions", "time vs default [s]"]
    )
)

# %% [markdown]
# ## 2. Tuning here
#
# The shipped spec with a smaller budget per tuner; at smoke size a two-scenario spec of
# the same families with a small DWA sample set.

# %%
spec_path = ROOT / "sweeps" / "specs" / "tune_narrow_gaps.yaml"
if SMOKE:
    raw = yaml.safe_load(spec_path.read_text())
    raw["train"] = [{"generator": "narrow_gaps", "count": 2, "seed": 10}]
    raw["validate"] = [{"generator": "narrow_gaps", "count": 2, "seed": 11}]
    raw["static"] = {"samples": 135, "max_steps": 400, "horizon_steps": 10}
    raw["tune"].update(budget=6, population=1, batch=2)
    spec_path = OUT / "tuning_study_smoke.yaml"
    spec_path.write_text(yaml.safe_dump(raw, sort_keys=False))
spec = tuning.load_tune_spec(spec_path)
budget = spec.settings.budget if SMOKE else 150
batches = tuning.prepare_batches(spec)  # planned once, shared by every tuner
results = {}
for method in ("adam", "random") if SMOKE else ("adam", "cma", "tpe", "random"):
    settings = dataclasses.replace(spec.settings, method=method, budget=budget)
    results[method] = tuning.run_tune(dataclasses.replace(spec, settings=settings), batches=batches)
    print(f"{method}: {results[method].episodes:.0f} episodes")
figure = learning_curves(
    {m: r.curve for m, r in results.items()}, OUT / "tuning_study.png", f"budget {budget}"
)
print(f"figure: {figure}")

# %% [markdown]
# ## 2b. The results on the validation set, against the defaults
#
# `gapjax.tuning.evaluate` runs a population of weight sets on every validation scenario in
# one compiled call (a population x scenarios batch of hard episodes); here one weight set
# per call, the call the tuners' validation makes.

# %%
space = tuning.parameter_space(spec)
chosen = {"default": space.base_unit(), **{m: r.unit for m, r in results.items()}}
rows = []
for name, unit in chosen.items():
    metrics = tuning.evaluate(space, np.asarray(unit)[None], batches[1])
    objective = float(tuning.hard_objective(metrics, batches[1].config)[0])
    rows.append([name, f"{float(np.mean(metrics.success)):.2f}", f"{objective:.3f}"])
print(tabulate(rows, headers=["weights", "validation success", "objective (lower is better)"]))
