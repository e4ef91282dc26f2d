# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # The quintic trajectory QP: corridors, curvature, the solvers compared
#
# Sec 2.3 of Wang et al. 2025 fits a piecewise quintic through the pruned waypoints,
# minimising the squared jerk (Eq 19) under continuity constraints. gapjax solves it as a
# sparse QP with ProxQP (proxsuite), with each piece held inside a free box of the
# robot-inflated grid (a safe corridor) and a chord-tracking term (`TrajectoryConfig.
# tracking_time_s`); without a grid the corridor-free problem is a banded linear system.
#
# On the paper's four reconstructed scenarios and generated narrow-gap scenarios, for the
# gap pipeline's waypoints and a 0.25 m robot, this study fits the trajectory five ways and
# tabulates status, solve time, peak curvature (Eq 18), clearance and duration:
#
# - `corridor (hermite, proxsuite)`: the default (joint velocities and accelerations as the
#   QP's variables, proxsuite's own API);
# - `corridor (control points)`: every Bernstein control point a variable (same minimiser);
# - `corridor (through qpsolvers)`: the default QP handed to ProxQP through qpsolvers;
# - `corridor, Eq 19 alone`: no chord-tracking term;
# - `no corridor (banded)`: Eq 19 through the waypoints, no boxes (the fallback).
#
# The peers (OSQP, Clarabel, PIQP through qpsolvers) on the same corridor QPs come from the
# committed benchmark, `sweeps/results/bench_qp.json` (`python sweeps/bench_qp.py`).
#
# A jupytext `py:percent` script: open it as a notebook, or run it as plain Python.
# `GAPJAX_NOTEBOOK_SMOKE=1` keeps to two scenarios; `GAPJAX_NOTEBOOK_OUT` is the folder for
# the figure (`notebooks/out` by default); `GAPJAX_ROOT` the checkout (found from the working
# directory by default).

# %%
import dataclasses
import json
import os
import pathlib
import statistics

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from tabulate import tabulate  # noqa: E402

import gapjax  # noqa: E402
from gapjax.maps.generators import narrow_gap_scenarios  # noqa: E402
from gapjax.plot.trajectory import plot_trajectory  # noqa: E402
from gapjax.testing.data import checkout_root  # noqa: E402
from gapjax.trajectory import jerk_cost, sample_times  # noqa: E402

SMOKE = os.environ.get("GAPJAX_NOTEBOOK_SMOKE") == "1"
OUT = pathlib.Path(os.environ.get("GAPJAX_NOTEBOOK_OUT", "notebooks/out"))
OUT.mkdir(parents=True, exist_ok=True)
ROBOT = gapjax.RobotConfig()  # 0.25 m radius
PIPELINE = gapjax.PipelineConfig(pipeline="gap", robot=ROBOT)
DEFAULT = PIPELINE.trajectory_config()
VARIANTS = {
    "corridor (hermite, proxsuite)": DEFAULT,
    "corridor (control points)": dataclasses.replace(DEFAULT, qp_form="control_points"),
    "corridor (through qpsolvers)": dataclasses.replace(DEFAULT, qp_interface="qpsolvers"),
    "corridor, Eq 19 alone": dataclasses.replace(DEFAULT, tracking_time_s=None),
    "no corridor (banded)": dataclasses.replace(DEFAULT, corridor=False),
}

# %% [markdown]
# ## The scenarios and their waypoints
#
# The gap pipeline's global half (`gapjax.plan_global`) gives each scenario's pruned
# waypoints; scenario 1's goal has no room for the robot, so it is left out.

# %%
scenarios = {f"paper {n}": gapjax.paper_scenario(n) for n in (2, 3, 4)}
generated = narrow_gap_scenarios(seed=3, count=1 if SMOKE else 8)
scenarios.update({f"narrow gaps {k}": s for k, s in enumerate(generated)})
if SMOKE:
    scenarios = {name: scenarios[name] for name in ("paper 4", "narrow gaps 0")}
waypoints = {}
for name, scenario in scenarios.items():
    plan = gapjax.plan_global(scenario.grid, scenario.start_ij, scenario.goal_ij, PIPELINE)
    if gapjax.status_name(plan.path.search.status) == "OK":
        waypoints[name] = gapjax.cell_to_world(scenario.grid, plan.waypoints_ij())
print(
    tabulate(
        [[name, len(w) - 1] for name, w in waypoints.items()], headers=["scenario", "segments"]
    )
)

# %% [markdown]
# ## Five fits of every scenario
#
# One `gapjax.fit_trajectory` call a scenario and variant (eager: the corridor boxes are
# grown on the host, the QP is solved by proxsuite; each variant is called once before, so
# that imports and compiles are not timed). Where the banded solution already keeps inside
# the corridor, no QP is solved and every corridor variant returns it. `qp ms` is the
# solver's time (all rounds of row generation); `jerk` is Eq 19's integral of the fitted
# curve; clearance is in cells with the robot radius subtracted (> 0: the samples keep off
# every obstacle square).


# %%
def fit(name, config):
    """One fit and its readings."""
    grid = scenarios[name].grid
    result = gapjax.fit_trajectory(waypoints[name], config, grid, ROBOT.radius_m)
    return result, {
        "scenario": name,
        "status": gapjax.status_name(result.status),
        "qp ms": 1e3 * result.qp_time_s,
        "max curvature [1/m]": result.max_curvature,
        "min clearance [cells]": result.min_clearance,
        "duration [s]": result.duration,
        "jerk [m^2/s^5]": float(jerk_cost(result.trajectory)),
    }


results, rows = {}, {}
for variant, config in VARIANTS.items():
    fit(next(iter(waypoints)), config)  # the first call of a variant imports and builds
    for name in waypoints:
        results[name, variant], rows[name, variant] = fit(name, config)
for variant in VARIANTS:
    print(f"\n{variant}")
    print(tabulate([rows[n, variant] for n in waypoints], headers="keys", floatfmt=".3g"))

# %% [markdown]
# ## Summary over the scenarios
#
# The two QP forms and the two interfaces solve the same problem: where all of them return
# OK, their jerk integrals agree to the solver's tolerance. A fit that is not OK returns
# the corridor-free banded curve (`TrajectoryResult`), whose clearance shows it. On the
# full-size set, ProxQP calls one generated scenario's QP primal infeasible once qpsolvers
# has split its two-sided rows; `gapjax.trajectory.solve_qp` checks such a claim with
# ProxQP's closest-feasible solve, so both interfaces solve it. The tracking term trades
# a little jerk for a curve that keeps near the pruned path; dropping the corridor lets the
# curve cut corners (clearance below 0 on some scenarios).


# %%
def summary(variant):
    readings = [rows[n, variant] for n in waypoints]
    ok = [r for r in readings if r["status"] == "OK"]
    return [
        variant,
        f"{len(ok)}/{len(readings)}",
        statistics.median(r["qp ms"] for r in readings),
        max(r["max curvature [1/m]"] for r in readings),
        min(r["min clearance [cells]"] for r in readings),
        statistics.median(r["duration [s]"] for r in readings),
    ]


headers = ["variant", "OK", "median qp ms", "max curvature", "min clearance", "median duration"]
print(tabulate([summary(v) for v in VARIANTS], headers=headers, floatfmt=".3g"))
COMPARED = ("corridor (control points)", "corridor (hermite, proxsuite)")
COMPARED += ("corridor (through qpsolvers)",)
solved_by_all = [n for n in waypoints if all(rows[n, v]["status"] == "OK" for v in COMPARED)]
jerks = {n: [rows[n, v]["jerk [m^2/s^5]"] for v in COMPARED] for n in solved_by_all}
agreement = max(((max(j) - min(j)) / max(max(j), 1e-12) for j in jerks.values()), default=np.nan)
print(f"scenarios every form and interface solved: {len(solved_by_all)} of {len(waypoints)}")
print(f"\nlargest relative jerk difference between the forms and interfaces: {agreement:.2e}")

# %% [markdown]
# ## The peers on the same corridor QPs (committed benchmark)
#
# `sweeps/bench_qp.py` builds corridor QPs of 10, 50 and 200 segments and solves each with
# ProxQP and with OSQP, Clarabel and PIQP through qpsolvers, interleaved; `max_diff` is the
# solution's distance from the reference ProxQP solution.

# %%
bench = json.loads((checkout_root() / "sweeps" / "results" / "bench_qp.json").read_text())
peer_rows = [
    [r["n_segments"], r["method"], r["median_ms"], r["max_diff"]]
    for r in bench["rows"]
    if r["problem"] == "corridor" and "hermite" in r["method"] and "assembly" not in r["method"]
]
print(f"machine: {bench['machine']['cpu']}")
print(tabulate(peer_rows, headers=["segments", "solver", "median ms", "max diff"], floatfmt=".3g"))

# %% [markdown]
# ## Figure: corridors, trajectories and curvature
#
# Left: the default fit of one scenario, coloured by speed, with its corridor boxes. Right:
# the curvature along time of the default fit and of the corridor-free one (left out below
# 5% of the speed limit, where a rest-to-rest curve's curvature is unbounded, as in
# `max_curvature`).

# %%
name = "paper 4" if "paper 4" in waypoints else next(iter(waypoints))
grid = scenarios[name].grid
cut_mps = DEFAULT.curvature_min_speed * DEFAULT.v_max
fig, (left, right) = plt.subplots(1, 2, figsize=(12, 5))
plot_trajectory(left, results[name, "corridor (hermite, proxsuite)"], grid, waypoints[name])
left.set_title(f"{name}: default fit and its corridor")
for variant in ("corridor (hermite, proxsuite)", "no corridor (banded)"):
    trajectory = results[name, variant].trajectory
    times = sample_times(trajectory, 64)
    _, velocity, _ = gapjax.evaluate(trajectory, times)
    moving = np.linalg.norm(np.asarray(velocity), axis=-1) >= cut_mps  # as max_curvature
    kappa = np.where(moving, np.asarray(gapjax.curvature(trajectory, times)), np.nan)
    right.plot(np.asarray(times), kappa, label=variant)
right.set_xlabel("time [s]")
right.set_ylabel("curvature [1/m]")
right.legend()
fig.tight_layout()
figure = OUT / "trajectory_qp_study.png"
fig.savefig(figure, dpi=90)
plt.close(fig)
print(f"figure: {figure}")
