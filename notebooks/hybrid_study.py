# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # The hybrid pipeline in narrow gaps: the analog of the paper's Tables 3-4
#
# Sec 3.2 of Wang et al. 2025 runs the whole pipeline (gap map, A*, pruning, quintic
# trajectory, DWA) in closed loop on scenarios of continuous narrow gaps and compares it with
# the conventional pipeline (octile A*, line-of-sight pruning, Fox et al.'s DWA): path
# length, runtime, average curvature and tracking error, and whether the robot arrives
# (Tables 3-4). This study reads the committed
# sweep of that experiment (`sweeps/specs/paper_hybrid.yaml`, its rows in
# `sweeps/results/paper_hybrid/`: every pipeline and ablation on the reconstructed scenarios
# 3-4 and 200 generated narrow-gap scenarios of seed 2, a 0.25 m robot, 4,097 DWA samples),
# tabulates it with 95% bootstrap intervals, then runs both pipelines here to draw their
# trajectories and reruns the failures to show why they fail.
#
# A jupytext `py:percent` script: open it as a notebook, or run it as plain Python.
# `GAPJAX_NOTEBOOK_SMOKE=1` runs its episodes with 135 DWA samples and 300 steps (the tables
# of part 1 are the committed rows either way); `GAPJAX_NOTEBOOK_OUT` is the folder for the
# figures (`notebooks/out` by default); `GAPJAX_ROOT` the checkout (found from the working
# directory by default).

# %%
import collections
import os
import pathlib

import matplotlib

matplotlib.use("Agg")
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from tabulate import tabulate  # noqa: E402

import gapjax  # noqa: E402
from gapjax import sweep  # noqa: E402
from gapjax.episode import pipeline_weights  # noqa: E402
from gapjax.maps.generators import narrow_gap_scenarios  # noqa: E402
from gapjax.plot.episode import plot_episode  # noqa: E402
from gapjax.plot.sweeps import plot_intervals  # noqa: E402
from gapjax.sweep.spec import episode_config  # noqa: E402
from gapjax.sweep.summary import summarize  # noqa: E402
from gapjax.testing.data import checkout_root  # noqa: E402

SMOKE = os.environ.get("GAPJAX_NOTEBOOK_SMOKE") == "1"
OUT = pathlib.Path(os.environ.get("GAPJAX_NOTEBOOK_OUT", "notebooks/out"))
OUT.mkdir(parents=True, exist_ok=True)
ROOT = checkout_root()
SPEC = sweep.load_spec(ROOT / "sweeps" / "specs" / "paper_hybrid.yaml")
# the sweep ran in the spec's precision (float64, as `gapjax sweep` does): the reruns too
jax.config.update("jax_enable_x64", SPEC.dtype == "float64")
DTYPE = jnp.float64 if SPEC.dtype == "float64" else jnp.float32
STATIC = {"samples": 135, "max_steps": 300} if SMOKE else dict(sweep.static_points(SPEC)[0])
REPORT_SEED = 2  # the spec's generator seed: its narrow-gap scenarios are seed 2's
FAILURES_SHOWN = 1 if SMOKE else 3  # per pipeline

# %% [markdown]
# ## Part 1: the committed sweep, Tables 3-4 with intervals
#
# Per pipeline: success with its 95% bootstrap interval, the statuses, and over the episodes
# that arrived the medians of motion time (the paper's runtime), driven path length, average
# curvature and tracking error (distance to the reference), and the smallest clearance
# (`gapjax.sweep.summary.summarize` for the success intervals).

# %%
table = sweep.read_rows(ROOT / "sweeps" / "results" / "paper_hybrid")
rows = table.to_pylist()
summary = summarize(table)
by_pipeline = collections.defaultdict(list)
for row in rows:
    by_pipeline[row["pipeline"]].append(row)


def median(values) -> float:
    return float(np.median(values)) if len(values) else float("nan")


lines = []
for group in summary["groups"]:
    arrived = [r for r in by_pipeline[group["pipeline"]] if r["success"]]
    low, high = group["success_ci95"]
    lines.append(
        [
            group["pipeline"],
            group["episodes"],
            f"{group['success_rate']:.3f} [{low:.3f}, {high:.3f}]",
            ", ".join(f"{k} {v}" for k, v in sorted(group["statuses"].items())),
            median([r["motion_time_s"] for r in arrived]),
            median([r["path_length_m"] for r in arrived]),
            median([r["avg_curvature"] for r in arrived]),
            median([r["tracking_error_m"] for r in arrived]),
            min((r["min_clearance_m"] for r in arrived), default=float("nan")),
        ]
    )
headers = ["pipeline", "episodes", "success [95%]", "statuses", "motion s", "path m"]
headers += ["mean curvature 1/m", "tracking error m", "min clearance m"]
print(tabulate(lines, headers=headers, floatfmt=".3g"))
fig, ax = plt.subplots(figsize=(7, 0.5 + 0.35 * len(summary["groups"])))
plot_intervals(
    ax,
    [g["pipeline"] for g in summary["groups"]],
    [g["success_rate"] for g in summary["groups"]],
    [g["success_ci95"] for g in summary["groups"]],
    "success (95% bootstrap interval)",
)
fig.tight_layout()
fig.savefig(OUT / "hybrid_study_success.png", dpi=90)
plt.close(fig)
print(f"rows written by gapjax {summary['provenance']['gapjax_version']} on")
print(f"{summary['provenance']['cpu']} at commit {summary['provenance']['git_commit']}")

# %% [markdown]
# ## Paired differences against the conventional pipeline
#
# The same episodes (source, seed, case) run by two pipelines: the success difference, and
# over the episodes both finished, the mean motion-time difference, each with its 95%
# bootstrap interval (negative time: faster than the conventional pipeline).

# %%
paired = []
for pair in summary["paired"]:
    s_low, s_high = pair["success_diff_ci95"]
    time_ci = pair["motion_time_diff_ci95"]
    paired.append(
        [
            pair["pipeline"],
            pair["pairs"],
            f"{pair['success_diff']:+.3f} [{s_low:+.3f}, {s_high:+.3f}]",
            pair["both_arrived"],
            f"{pair['motion_time_diff_s']:+.2f} [{time_ci[0]:+.2f}, {time_ci[1]:+.2f}]"
            if pair["motion_time_diff_s"] is not None
            else "-",
        ]
    )
print(tabulate(paired, headers=["pipeline", "pairs", "success diff", "both", "motion s diff"]))

# %% [markdown]
# ## Part 2: both pipelines' trajectories, run here
#
# The reconstructed scenarios 3 and 4, each with the gap and the conventional pipeline
# (`gapjax.prepare_episode`, then `gapjax.run_in_batches`: recovery behaviours and replanning
# as in the sweep), drawn over the map with the global reference.

# %%
config = episode_config(SPEC, STATIC)
scenarios = {f"paper {n}": gapjax.paper_scenario(n) for n in (3, 4)}


def run(named_scenarios: dict, pipeline: str) -> dict:
    """{name: (prepared episode, its result)} of one pipeline on ``named_scenarios``, through
    two slots refilled as episodes end (every call of a pipeline runs one compiled program)."""
    prepared = [
        gapjax.prepare_episode(s.grid, s.start_ij, s.goal_ij, float(s.start_yaw), pipeline, config)
        for s in named_scenarios.values()
    ]
    options = {"batch_size": 2, "full_batch": True, "bucketed": True}  # one program a pipeline
    ended = gapjax.run_in_batches(prepared, pipeline_weights(pipeline, DTYPE), **options)
    return dict(zip(named_scenarios, zip(prepared, ended, strict=True), strict=True))


runs = {}
for pipeline in ("gap", "conventional"):
    for name, result in run(scenarios, pipeline).items():
        runs[name, pipeline] = result
print(
    tabulate(
        [
            [name, pipeline, gapjax.status_name(e.status), float(e.metrics.motion_time_s)]
            for (name, pipeline), (_, e) in runs.items()
        ],
        headers=["scenario", "pipeline", "status", "motion s"],
        floatfmt=".2f",
    )
)
fig, axes = plt.subplots(1, len(scenarios), figsize=(6 * len(scenarios), 6), squeeze=False)
for ax, (name, scenario) in zip(axes[0], scenarios.items(), strict=True):
    for k, (pipeline, color) in enumerate((("gap", "tab:orange"), ("conventional", "tab:blue"))):
        prepared, episode = runs[name, pipeline]
        plot_episode(ax, scenario.grid, prepared, episode, pipeline, color, draw_map=k == 0)
    ax.set_title(name)
    ax.legend(loc="lower left", fontsize=7)
fig.tight_layout()
fig.savefig(OUT / "hybrid_study_trajectories.png", dpi=90)
plt.close(fig)

# %% [markdown]
# ## Part 3: the failures, rerun and explained
#
# The generated scenarios where a pipeline did not arrive in the committed sweep (the gap
# pipeline, the conventional one and the conventional pipeline with PythonRobotics' DWA
# weights), drawn again from their seed (`narrow_gap_scenarios(2, 200)[case]`, as the spec
# draws them; a shorter list starts with the same scenarios) and rerun here. The
# explanation reads the committed row: TIMEOUT means the step budget ran out (with the
# distance gained toward the goal and the recovery behaviours started on the way); STUCK
# that the recoveries and replans found no way on from where the robot stood; a collision
# names what it hit. The figure shows where each one was driven. The reruns use the spec's
# float64, as the sweep did, and end as the committed rows do; in float32 three of the five
# shown end otherwise (a closed loop near a decision is sensitive to rounding).


# %%
def explain(row) -> str:
    if row["collision"]:
        return "hit a wall"
    if row["disc_collision"]:
        return "hit a moving disc"
    if row["status"] == "STUCK":
        return f"stuck after {row['recoveries']} recoveries and {row['replans']} replans"
    if row["status"] == "TIMEOUT":
        made = row["progress_m"]  # straight-line distance gained toward the goal
        return f"out of steps, {made:.2f} m nearer the goal ({row['recoveries']} recoveries)"
    return f"reference {row['reference_status']}"


SHOWN_PIPELINES = ("gap", "conventional", "conventional_pythonrobotics")
if SMOKE:  # the two pipelines part 2 compiled
    SHOWN_PIPELINES = SHOWN_PIPELINES[:2]
failures = {
    pipeline: sorted(
        (r for r in by_pipeline[pipeline] if not r["success"] and r["source_kind"] == "generator"),
        key=lambda r: r["case"],
    )
    for pipeline in SHOWN_PIPELINES
}
print(
    tabulate(
        [[p, len(failures[p]), len(by_pipeline[p])] for p in SHOWN_PIPELINES],
        headers=["pipeline", "did not arrive", "episodes"],
    )
)
last = max((r["case"] for p in SHOWN_PIPELINES for r in failures[p][:FAILURES_SHOWN]), default=-1)
drawn = narrow_gap_scenarios(REPORT_SEED, last + 1)  # the spec's 200 start with these
shown = []  # (pipeline, committed row, scenario, prepared, episode)
for pipeline in SHOWN_PIPELINES:
    rows_shown = failures[pipeline][:FAILURES_SHOWN]
    cases = {row["label"]: drawn[row["case"]] for row in rows_shown}
    if cases:
        rerun = run(cases, pipeline)
        shown += [(pipeline, row, cases[row["label"]], *rerun[row["label"]]) for row in rows_shown]
print(
    tabulate(
        [
            [p, r["label"], r["status"], explain(r), gapjax.status_name(e.status)]
            for p, r, _, _, e in shown
        ],
        headers=["pipeline", "case", "committed status", "why", "rerun here"],
    )
)
if shown:
    fig, axes = plt.subplots(1, len(shown), figsize=(5 * len(shown), 5), squeeze=False)
    for ax, (pipeline, row, scenario, prepared, episode) in zip(axes[0], shown, strict=True):
        plot_episode(ax, scenario.grid, prepared, episode, pipeline, "tab:orange")
        ax.set_title(f"{pipeline}, {row['label']}:\n{explain(row)}", fontsize=8)
    fig.tight_layout()
    fig.savefig(OUT / "hybrid_study_failures.png", dpi=90)
    plt.close(fig)
print(f"figures: {OUT / 'hybrid_study_trajectories.png'}, {OUT / 'hybrid_study_failures.png'}")
