"""Gradient tuning against black-box tuners (sweeps/specs/tune_narrow_gaps.yaml).

1. Every tuner on the spec's training scenarios: Adam through soft windows at one fifth of
   the black-box budget, CMA-ES, TPE and random search at the whole budget; the gradient
   variants (longer windows at a higher temperature, a temperature schedule, no clipping)
   at Adam's budget, a larger step and the mixed first/zeroth-order estimate.
2. The gradient's roughness at the default weights: its norm and its agreement with a
   central difference at h = 1e-3 (unit-box coordinates, along a random direction) for
   window lengths K and temperatures.
3. Held-out evaluation with the hard planner of the default weights and every tuner's, on
   the sweep specs of sweeps/specs/tune_held_out/: generated narrow-gap scenarios (30 x 30
   and 45 x 45 cells with 3-6 walls) and clutter fields of seed 12, and the real-map queries
   of sweeps/specs/closed_loop_maps/ (MovingAI, ROS depot): success with 95% intervals, and
   the motion time of the episodes every weight set arrived in (paired), with a bootstrap
   interval of the mean difference to the defaults.

Writes sweeps/results/tune_narrow_gaps.json, its figure (.png), each tuner's weights file
under sweeps/results/tune_narrow_gaps/, and sweeps/results/tuned_weights.json (Adam's).
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import time

import jax
import jax.numpy as jnp
import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent
SPEC = ROOT / "specs" / "tune_narrow_gaps.yaml"
RESULTS = ROOT / "results"
# the held-out report sets, each a sweep spec: sweeps/specs/tune_held_out/<name>.yaml
HELD_OUT = ("narrow_gaps", "clutter", "narrow_gaps_45", "movingai")
VARIANTS = {  # the gradient tuner's variants (TuneSettings changes)
    "adam K=40 T=0.2": {
        "window_steps": 40,
        "choice_temperature": (0.2, 0.2),
        "gap_temperature": (0.2, 0.2),
    },
    "adam T=0.1": {"choice_temperature": (0.1, 0.1), "gap_temperature": (0.1, 0.1)},
    "adam T 0.2->0.05": {"choice_temperature": (0.2, 0.05), "gap_temperature": (0.2, 0.05)},
    "adam no clip": {"clip": 0.0},
    "adam lr=0.02": {"learning_rate": 0.02},
    "adam mixed first-zeroth order": {"zero_order_sigma": 0.05},
}


def _held_out_spec(name: str, smoke: bool):
    """The held-out set ``name``'s sweep spec (smoke: two scenarios of each generator)."""
    from gapjax.sweep.spec import load_spec, parse_spec, read_yaml

    path = ROOT / "specs" / "tune_held_out" / f"{name}.yaml"
    if not smoke:
        return load_spec(path)
    raw = read_yaml(path)
    for source in raw["scenarios"]:
        if "count" in source:
            source["count"] = 2
    return parse_spec(raw, path)


def _interval(values, rng) -> list[float]:
    from gapjax.sweep.stats import bootstrap_interval

    return bootstrap_interval(np.asarray(values, float), rng) if len(values) else [None, None]


def _evaluate_family(space, units: dict, batch, rng) -> dict:
    from gapjax.tuning import evaluate

    labels = list(units)
    metrics = jax.device_get(evaluate(space, np.stack([units[k] for k in labels]), batch))
    success = np.asarray(metrics.success, bool)
    times = np.asarray(metrics.motion_time_s, float)
    both = success.all(axis=0)  # episodes every weight set arrived in
    out = {"episodes": int(success.shape[1]), "all_arrived": int(both.sum()), "weights": {}}
    for k, label in enumerate(labels):
        paired = times[k, both] - times[0, both]
        out["weights"][label] = {
            "success": float(success[k].mean()),
            "success_ci95": _interval(success[k].astype(float), rng),
            "collisions": int(np.asarray(metrics.collision)[k].sum()),
            "motion_time_s": float(times[k, both].mean()) if both.any() else None,
            "time_vs_default_s": float(paired.mean()) if both.any() else None,
            "time_vs_default_ci95": _interval(paired, rng) if both.any() else [None, None],
        }
    return out


def _roughness(space, batch, unit, windows: list[int], temperatures: list[float]) -> list:
    from gapjax.local.weights import Temperatures
    from gapjax.tuning import LossWeights, WindowSettings, hard_starts, window_loss

    direction = np.random.default_rng(0).normal(size=space.size)
    direction /= np.linalg.norm(direction)
    rows = []
    for steps in windows:
        settings = WindowSettings(steps, 3)
        _, carries = hard_starts(space, unit, batch, settings)
        for t in temperatures:
            temps = Temperatures(jnp.asarray(t), jnp.asarray(t))
            args = (batch, carries, settings, temps, LossWeights.default())
            loss, grad, _ = window_loss(space, unit, *args)
            h = 1e-3
            up = float(window_loss(space, unit + h * direction, *args)[0])
            down = float(window_loss(space, unit - h * direction, *args)[0])
            rows.append(
                {
                    "window_steps": steps,
                    "temperature": t,
                    "gradient_norm": float(np.linalg.norm(grad)),
                    "directional": float(np.asarray(grad) @ direction),
                    "central_difference_h1e-3": (up - down) / (2 * h),
                }
            )
    return rows


def _figure(curves: dict, roughness: list, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gapjax.plot.grid import save_figure

    figure, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    for label, curve in curves.items():
        episodes = [p["episodes"] for p in curve]
        axes[0].plot(episodes, [p["validate_success"] for p in curve], marker=".", label=label)
        axes[1].plot(
            episodes, [p["validate_motion_time_s"] for p in curve], marker=".", label=label
        )
    for ax, name in ((axes[0], "validation success"), (axes[1], "validation motion time [s]")):
        ax.set_xscale("symlog", linthresh=10)
        ax.set_xlabel("training episodes simulated")
        ax.set_ylabel(name)
    axes[0].legend(fontsize=7)
    for t in sorted({r["temperature"] for r in roughness}):
        rows = [r for r in roughness if r["temperature"] == t]
        axes[2].plot(
            [r["window_steps"] for r in rows],
            [r["gradient_norm"] for r in rows],
            marker="o",
            label=f"T = {t:g}",
        )
    axes[2].set_xscale("log")
    axes[2].set_yscale("log")
    axes[2].set_xlabel("window length K [steps]")
    axes[2].set_ylabel("|gradient| of the window loss")
    axes[2].legend(fontsize=8)
    figure.tight_layout()
    save_figure(figure, path)


def main(argv=None) -> dict:
    from gapjax.testing.bench import script_parser

    parser = script_parser(__doc__, ROOT / "sweeps" / "results")
    parser.add_argument("--smoke", action="store_true", help="tiny budgets and sets")
    args = parser.parse_args(argv)
    jax.config.update("jax_enable_x64", True)
    from gapjax.episode.weights_file import write_weights
    from gapjax.sweep.provenance import provenance
    from gapjax.tuning import (
        load_tune_spec,
        make_batch,
        parameter_space,
        prepare_batches,
        tune,
    )
    from gapjax.tuning.run import prepared_episodes

    spec = load_tune_spec(SPEC)
    settings = spec.settings
    budget = 48 if args.smoke else settings.budget * 5  # the black-box budget
    if args.smoke:
        settings = dataclasses.replace(settings, budget=10, population=4, batch=2)
    train, validate = prepare_batches(spec)
    if args.smoke:
        train, validate = train.take(np.arange(4)), validate.take(np.arange(2))
    space = parameter_space(spec)
    default = space.base_unit()
    runs = {"adam": settings}
    for method in ("cma", "tpe", "random"):
        runs[method] = dataclasses.replace(settings, method=method, budget=budget)
    for label, change in VARIANTS.items():
        runs[label] = dataclasses.replace(settings, **change)
    results, units = {}, {"default": default}
    folder = args.out / "tune_narrow_gaps"
    folder.mkdir(parents=True, exist_ok=True)
    for label, run in runs.items():
        started = time.perf_counter()
        result = tune(space, train, validate, run)
        results[label] = {
            "settings": {k: v for k, v in vars(run).items()},
            "episodes": result.episodes,
            "wall_s": time.perf_counter() - started,
            "weights": {k: float(getattr(result.weights, k)) for k in space.names},
            "curve": [p._asdict() for p in result.curve],
        }
        units[label] = result.unit
        name = "".join(c if c.isalnum() else "_" for c in label)
        write_weights(folder / f"{name}.json", spec.pipeline, result.weights)
        print(
            f"{label}: {result.episodes:.0f} episodes, {results[label]['wall_s']:.0f} s", flush=True
        )
    write_weights(args.out / "tuned_weights.json", spec.pipeline, space.weights(units["adam"]))
    windows = [5, 10] if args.smoke else [5, 10, 20, 40, 80]
    temps = [0.05, 0.2] if args.smoke else [0.05, 0.1, 0.2, 0.5]
    roughness = _roughness(
        space, train.take(np.arange(min(8, train.size))), default, windows, temps
    )
    rng = np.random.default_rng(0)
    held_out = {}
    for name in HELD_OUT:
        if args.smoke and name == "movingai":
            continue
        batch = make_batch(prepared_episodes(_held_out_spec(name, args.smoke)))
        held_out[name] = _evaluate_family(space, units, batch, rng)
        print(
            name,
            json.dumps({k: round(v["success"], 3) for k, v in held_out[name]["weights"].items()}),
            flush=True,
        )
    document = {
        "spec": str(SPEC.relative_to(ROOT.parent)),
        "black_box_budget": budget,
        "gradient_budget": settings.budget,
        "parameters": {k: list(v) for k, v in spec.bounds.items()},
        "default_weights": {k: float(getattr(space.weights(default), k)) for k in space.names},
        "runs": results,
        "roughness": roughness,
        "held_out": held_out,
        **provenance(),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "tune_narrow_gaps.json"
    path.write_text(json.dumps(document, indent=1, default=float) + "\n")
    _figure({k: v["curve"] for k, v in results.items()}, roughness, path.with_suffix(".png"))
    print(f"wrote {path}")
    return document


if __name__ == "__main__":
    main()
