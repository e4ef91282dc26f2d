"""Tuning: the parameter space, the window loss and its gradients, the batched evaluation,
the tuners at smoke size (the tune spec and `gapjax tune`: tests/test_tuning_spec.py).

The tests share one episode config, one window setting and batches of one shape (two
scenarios, one disc slot), so that they share their compiled programs (one test process runs
a whole file: ``--dist loadfile`` in the Makefile).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import DEFAULT_EMITTERS

from gapjax.episode import EpisodeConfig, pipeline_weights, prepare_episode, run_episode
from gapjax.local import DWAConfig, DWAWeights, Temperatures, make_discs
from gapjax.maps.grid import cell_to_world, make_grid
from gapjax.maps.scenarios import paper_scenario
from gapjax.tuning import (
    LossWeights,
    ParameterSpace,
    TuneSettings,
    WindowSettings,
    evaluate,
    hard_starts,
    make_batch,
    tune,
    window_gradient,
    window_loss,
)
from gapjax.tuning import batch as batch_module

CONFIG = EpisodeConfig(
    dwa=DWAConfig(num_v=9, num_w=15, horizon_steps=10), max_steps=60, chunk_steps=20
)
BOUNDS = {"heading": (0.05, 5.0), "velocity": (0.05, 5.0), "gap": (0.05, 5.0)}
WARM = Temperatures(jnp.float64(0.3), jnp.float64(0.3))
WINDOWS = WindowSettings(6, 2)


def _corridor_grid():
    """A 9 x 30 corridor (walls included) in the top rows of a blocked 30 x 30 map: the paper
    scenarios' shape, so that both share the global half's compiled programs."""
    occupied = np.ones((30, 30), bool)
    occupied[1:8, 1:-1] = False
    return make_grid(occupied, 0.2)


def _disc_at(grid, cell, radius_m):
    xy = cell_to_world(grid, np.asarray(cell, float))
    return make_discs([(*xy, *xy, 0.0, radius_m)])


def _batch():
    """Paper scenario 4 and a corridor (a disc parked in its corner wall, off the path)."""
    scenario = paper_scenario(4)
    start, goal = np.asarray(scenario.start_ij), np.asarray(scenario.goal_ij)
    paper = prepare_episode(scenario.grid, start, goal, float(scenario.start_yaw), "gap", CONFIG)
    grid = _corridor_grid()
    parked = _disc_at(grid, (0, 0), 0.1)
    corridor = prepare_episode(grid, (4, 3), (4, 26), 0.3, "gap", CONFIG, discs=parked)
    return make_batch([paper, corridor])


def _space():
    return ParameterSpace.make(BOUNDS, pipeline_weights("gap", jnp.float64))


@pytest.fixture(scope="module")
def batch():
    return _batch()


@pytest.fixture(scope="module")
def space():
    return _space()


def _start(space):
    return space.base_unit()


def test_the_unit_box_maps_to_the_bounds_and_back(space):
    base = DWAWeights(**dict(space.base))
    np.testing.assert_allclose(float(space.weights(space.unit(base)).velocity), 1.0, rtol=1e-12)
    corners = space.population(np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]))
    np.testing.assert_allclose(np.asarray(corners.heading), [0.05, 5.0], rtol=1e-12)
    assert float(space.weights([0.3, 0.3, 0.3]).clearance) == float(base.clearance)  # untuned
    u = np.random.default_rng(0).uniform(size=3)
    np.testing.assert_allclose(space.unit(space.weights(u)), u, rtol=1e-10)
    with pytest.raises(ValueError, match="0 < low < high"):
        ParameterSpace.make({"gap": (0.0, 1.0)}, base)


def test_population_evaluation_equals_each_point_alone_with_distinct_weights(batch, space):
    units = np.array([[0.2, 0.5, 0.1], [0.7, 0.8, 0.9]])
    metrics = evaluate(space, units, batch)
    assert metrics.steps.shape == (2, 2)
    for p in range(2):  # each point alone (the validation's call)
        alone = evaluate(space, units[p : p + 1], batch)
        np.testing.assert_array_equal(np.asarray(alone.steps[0]), np.asarray(metrics.steps[p]))
        np.testing.assert_allclose(alone.path_length_m[0], metrics.path_length_m[p], rtol=1e-12)
    assert not np.allclose(np.asarray(metrics.path_length_m[0]), metrics.path_length_m[1])


def _window_gradient_check(batch, space, compiler_options, rel):
    """Float64, two 6-step windows from the hard rollout's states, three random directions:
    the window loss's gradient against central differences of the same compiled program."""
    unit = _start(space)
    _, carries = hard_starts(space, unit, batch, WINDOWS)
    args = (batch.worlds, batch.references, carries, WARM, LossWeights.default())
    static = (batch.config, WINDOWS)
    if compiler_options is None:  # the program `window_loss` runs, compiled as the suite does

        def compiled(point, *rest):
            return batch_module._window_loss(space, point, *rest, *static)

    else:
        lowered = batch_module._window_loss.lower(space, jnp.asarray(unit), *args, *static)
        compiled = lowered.compile(compiler_options)
    loss, gradient, ran = compiled(jnp.asarray(unit), *args)
    assert int(ran) > 0 and np.all(np.isfinite(np.asarray(gradient)))
    rng = np.random.default_rng(1)
    for _ in range(3):
        direction = rng.normal(size=space.size)
        h = 1e-6
        up = float(compiled(jnp.asarray(unit + h * direction), *args)[0])
        down = float(compiled(jnp.asarray(unit - h * direction), *args)[0])
        fd = (up - down) / (2 * h)
        assert float(np.asarray(gradient) @ direction) == pytest.approx(fd, rel=rel, abs=1e-9)
    assert np.abs(np.asarray(gradient)).max() > 1e-4  # the weights move the loss


def test_window_loss_gradient_matches_central_differences(batch, space):
    """At the suite's compiler settings, to 2%: XLA's older CPU fusion emitters (conftest.py)
    compile this gradient 0.05-0.5% off its central differences; the exact check (1e-4,
    the default emitters, which match to 1e-8) is the slow test below."""
    _window_gradient_check(batch, space, None, rel=2e-2)


@pytest.mark.slow  # ~40 s from a cold cache: the default emitters compile the gradient slowly
def test_window_loss_gradient_matches_central_differences_exactly(batch, space):
    _window_gradient_check(batch, space, DEFAULT_EMITTERS, rel=1e-4)


def test_a_soft_episode_gives_finite_gradients_at_the_temperature_floor(batch):
    """A whole soft episode (60 steps) runs; its progress has finite gradients at a zero
    temperature (floored) and at rest at the start."""
    world, reference = jax.tree.map(lambda x: x[0], (batch.worlds, batch.references))
    soft = batch.config.__class__(**{**vars(batch.config), "soft": True})
    cold = Temperatures(jnp.float64(0.0), jnp.float64(0.0))

    def progress(weights, temperatures):
        episode = run_episode(world, reference, soft, weights, temperatures)
        return episode.metrics.progress_m

    weights = pipeline_weights("gap", jnp.float64)
    for temperatures in (WARM, cold):
        value, grads = jax.value_and_grad(progress)(weights, temperatures)
        assert float(value) > 0
        assert all(np.isfinite(float(g)) for g in grads)


def test_loss_is_finite_at_the_goal_and_after_a_collision_at_step_zero(space):
    """A start on the goal (the episode arrives at once: every window row done-masked) and a
    start in collision (ends at step 0): the loss and its gradient are finite."""
    scenario = paper_scenario(4)
    goal = np.asarray(scenario.goal_ij)
    at_goal = prepare_episode(scenario.grid, goal, goal, 0.0, "gap", CONFIG)
    grid = _corridor_grid()
    parked = _disc_at(grid, (4, 3), 0.3)  # on the start
    crashed = prepare_episode(grid, (4, 3), (4, 26), 0.0, "gap", CONFIG, discs=parked)
    degenerate = make_batch([at_goal, crashed])
    estimate = window_gradient(
        space, _start(space), degenerate, WINDOWS, WARM, LossWeights.default()
    )
    assert np.all(np.isfinite(np.asarray(estimate.gradient)))
    assert np.isfinite(float(estimate.loss))
    assert int(estimate.metrics.steps[0]) <= 1 and bool(estimate.metrics.success[0])
    assert int(estimate.metrics.steps[1]) == 0 and bool(estimate.metrics.collision[1])


def test_adam_steps_lower_the_window_loss_without_retracing(batch, space):
    import optax

    unit = jnp.asarray(_start(space))
    _, carries = hard_starts(space, unit, batch, WINDOWS)
    args = (batch, carries, WINDOWS, WARM, LossWeights.default())
    optimizer = optax.adam(0.05)
    state = optimizer.init(unit)
    first, _, _ = window_loss(space, unit, *args)
    sizes = []
    for _ in range(6):
        loss, gradient, _ = window_loss(space, unit, *args)
        updates, state = optimizer.update(gradient, state, unit)
        unit = jnp.clip(optax.apply_updates(unit, updates), 0.0, 1.0)
        sizes.append(batch_module._window_loss._cache_size())
    assert float(window_loss(space, unit, *args)[0]) < float(first)
    assert sizes[0] == sizes[-1]  # the optax steps do not retrace


@pytest.mark.parametrize("method", ["adam", "cma", "tpe", "random"])
def test_every_tuner_runs_at_smoke_size_within_its_budget(batch, space, method):
    """Adam with the mixed first/zeroth-order estimate (plain Adam steps: the test above and
    `gapjax tune` in tests/test_notebooks.py)."""
    sigma = 0.05 if method == "adam" else 0.0
    settings = TuneSettings(
        method=method,
        budget=8,
        population=2,
        batch=2,
        window_steps=6,
        windows=2,
        zero_order_sigma=sigma,
    )
    result = tune(space, batch, batch, settings)
    assert result.episodes >= 8 and result.method == method
    assert len(result.curve) >= 2 and result.curve[0].episodes == 0
    chosen = min(result.curve, key=lambda p: (p.validate_objective, p.episodes))
    np.testing.assert_allclose(result.unit, chosen.unit)
    for name, (low, high) in BOUNDS.items():
        assert low * (1 - 1e-9) <= float(getattr(result.weights, name)) <= high * (1 + 1e-9)


def test_the_mixed_estimate_keeps_the_loss_and_a_weight_in_0_1(batch, space):
    """One draw of the program the Adam smoke test above compiled (the averaging: below);
    the tuner's temperatures (weakly typed arrays: the same program)."""
    from gapjax.tuning import mixed_window_loss

    unit = _start(space)
    _, carries = hard_starts(space, unit, batch, WINDOWS)
    tuners = Temperatures(jnp.asarray(0.2), jnp.asarray(0.2))  # TuneSettings' default
    strong = Temperatures(jnp.float64(0.2), jnp.float64(0.2))  # WARM's types: its program
    args = (batch, carries, WINDOWS)
    loss, _, _ = window_loss(space, unit, *args, strong, LossWeights.default())
    extra = (LossWeights.default(), 0.05, jax.random.key(0))
    mixed, gradient, _, alpha = mixed_window_loss(space, unit, *args, tuners, *extra)
    assert float(mixed) == pytest.approx(float(loss), rel=1e-12)
    assert 0.0 <= float(alpha) <= 1.0 and np.all(np.isfinite(np.asarray(gradient)))


@pytest.mark.slow  # its program runs in make test through the Adam tuner's smoke test
def test_the_mixed_estimate_averages_to_the_first_order_gradient(batch, space):
    """Mixed first/zeroth order (Suh et al.): alpha in [0, 1], the same loss, and over many
    noise draws the mean estimate points where the first-order gradient does (the smoothing
    estimate is unbiased for a smooth loss at a small sigma)."""
    from gapjax.tuning import mixed_window_loss

    unit = _start(space)
    _, carries = hard_starts(space, unit, batch, WINDOWS)
    args = (batch, carries, WINDOWS, WARM, LossWeights.default())
    loss, first, _ = window_loss(space, unit, *args)
    draws = []
    for seed in range(24):
        mixed, gradient, _, alpha = mixed_window_loss(
            space, unit, *args, 1e-3, jax.random.key(seed)
        )
        assert float(mixed) == pytest.approx(float(loss), rel=1e-12)
        assert 0.0 <= float(alpha) <= 1.0
        draws.append(np.asarray(gradient))
    mean, first = np.mean(draws, axis=0), np.asarray(first)
    assert mean @ first / (np.linalg.norm(mean) * np.linalg.norm(first)) > 0.9
