"""The tuners: gradient descent through soft windows (Adam), and three black-box baselines
(random search, CMA-ES, TPE) on the same parameters, scenarios and episode budget.

Each tuner proposes points of the unit box of a `ParameterSpace` round after round and is
charged in simulated episodes (`gapjax.tuning.batch.episode_equivalents` for the gradient
estimate; one per hard episode for the black-box evaluations). Every tenth of the budget and
at the end, its incumbent (the gradient tuner's current point, a black-box tuner's best point
on the training scenarios) runs on the validation scenarios with the hard planner; the
incumbent with the best validation objective is the result. Validation episodes are not
charged (every tuner runs the same number of them).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from gapjax.local.weights import DWAWeights, Temperatures
from gapjax.tuning.batch import (
    Estimate,
    TuningBatch,
    WindowSettings,
    episode_equivalents,
    evaluate,
    hard_objective,
    hard_starts,
    mixed_window_loss,
    window_gradient,
)
from gapjax.tuning.loss import LossWeights
from gapjax.tuning.space import ParameterSpace

METHODS = ("adam", "cma", "tpe", "random")
CHECKPOINTS = 10  # validations per run (every tenth of the budget), plus the start


@dataclasses.dataclass(frozen=True)
class TuneSettings:
    """How a tuner runs (the ``tune:`` block of a tune spec).

    Attributes:
      method: one of `METHODS`.
      budget: simulated episodes the tuner may spend.
      population: points per round of the black-box tuners.
      batch: training scenarios per gradient step (a random minibatch; all when fewer).
      window_steps, windows: the gradient's soft windows (`WindowSettings`).
      learning_rate: Adam's step size (in unit-box coordinates).
      clip: the gradient's global-norm clip (optax.clip_by_global_norm; 0 = none).
      choice_temperature, gap_temperature: (start, end) of the soft choice's temperatures,
        geometric over the budget (equal ends: fixed).
      zero_order_sigma: > 0 mixes the gradient with a zeroth-order (Gaussian smoothing)
        estimate of this width in unit-box coordinates (`mixed_window_loss`); 0: first
        order only.
      seed: of minibatches, of the zeroth-order noise and of the black-box samplers.
    """

    method: str = "adam"
    budget: int = 2000
    population: int = 8
    batch: int = 8
    window_steps: int = 40
    windows: int = 3
    learning_rate: float = 0.05
    clip: float = 1.0
    choice_temperature: tuple[float, float] = (0.2, 0.2)
    gap_temperature: tuple[float, float] = (0.2, 0.2)
    zero_order_sigma: float = 0.0
    seed: int = 0

    def __post_init__(self):
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        for name in ("budget", "population", "batch", "window_steps", "windows"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        if not self.learning_rate > 0 or not self.clip >= 0 or not self.zero_order_sigma >= 0:
            raise ValueError("learning_rate must be > 0, clip and zero_order_sigma >= 0")
        for name in ("choice_temperature", "gap_temperature"):
            ends = getattr(self, name)
            if len(ends) != 2 or not all(np.isfinite(ends)) or min(ends) <= 0:
                raise ValueError(f"{name} must be two positive numbers (start, end)")


class CurvePoint(NamedTuple):
    """One validation of a tuner's incumbent."""

    episodes: float  # simulated training episodes so far
    wall_s: float  # wall time so far [s] (compiles included)
    # the hard objective on training scenarios: a black-box tuner's incumbent's; the gradient
    # tuner's minibatch at the start point of its last step
    train_objective: float
    validate_objective: float
    validate_success: float  # success rate on the validation scenarios
    validate_motion_time_s: float  # mean motion time of the validation arrivals [s]
    unit: tuple  # the incumbent


class TuneResult(NamedTuple):
    """A finished tuning run: the method, the chosen point and weights, the learning curve
    and the episodes it simulated."""

    method: str
    unit: np.ndarray
    weights: DWAWeights
    curve: list
    episodes: float


def _schedule(ends: tuple[float, float], fraction: float) -> float:
    """The geometric interpolation of ``ends`` at ``fraction`` in [0, 1]."""
    start, end = ends
    return float(start * (end / start) ** min(max(fraction, 0.0), 1.0))


class _Recorder:
    """Validates incumbents at the checkpoints and keeps the best."""

    def __init__(self, space, validate: TuningBatch, budget: int, progress: Callable | None):
        self.space, self.validate, self.budget = space, validate, budget
        self.progress = progress or (lambda episodes: None)
        self.curve: list[CurvePoint] = []
        self.next_checkpoint = 0.0
        self.started = time.perf_counter()

    def record(self, episodes: float, unit, train_objective: float, force: bool = False):
        self.progress(episodes)
        if not force and episodes < self.next_checkpoint:
            return
        self.next_checkpoint = episodes + self.budget / CHECKPOINTS
        metrics = evaluate(self.space, np.asarray(unit)[None], self.validate)
        config = self.validate.config
        success = np.asarray(metrics.success[0])
        times = np.asarray(metrics.motion_time_s[0])
        point = CurvePoint(
            float(episodes),
            time.perf_counter() - self.started,
            float(train_objective),
            float(hard_objective(metrics, config)[0]),
            float(success.mean()),
            float(times[success].mean()) if success.any() else float("nan"),
            tuple(float(x) for x in np.asarray(unit)),
        )
        self.curve.append(point)

    def result(self, method: str, episodes: float) -> TuneResult:
        best = min(self.curve, key=lambda p: (p.validate_objective, p.episodes))
        unit = np.asarray(best.unit)
        weights = self.space.weights(unit, jnp.float64)
        return TuneResult(method, unit, weights, self.curve, float(episodes))


def tune(
    space: ParameterSpace,
    train: TuningBatch,
    validate: TuningBatch,
    settings: TuneSettings,
    progress: Callable | None = None,
    loss_weights: LossWeights | None = None,
) -> TuneResult:
    """Runs ``settings.method`` from the space's base weights until ``settings.budget``
    episodes are spent (module docstring). ``progress(episodes)`` is called after every
    round."""
    recorder = _Recorder(space, validate, settings.budget, progress)
    start = space.base_unit()
    runner = _gradient if settings.method == "adam" else _black_box
    episodes = runner(space, train, settings, recorder, start, loss_weights)
    return recorder.result(settings.method, episodes)


def _minibatch(rng, size: int, batch: int) -> np.ndarray:
    if batch >= size:
        return np.arange(size)
    return np.sort(rng.choice(size, batch, replace=False))


def _gradient(space, train, settings: TuneSettings, recorder, start, loss_weights) -> float:
    rng = np.random.default_rng(settings.seed)
    windows = WindowSettings(settings.window_steps, settings.windows)
    loss_weights = LossWeights.default() if loss_weights is None else loss_weights
    parts = [optax.clip_by_global_norm(settings.clip)] if settings.clip > 0 else []
    optimizer = optax.chain(*parts, optax.adam(settings.learning_rate))
    unit = jnp.asarray(start)
    state = optimizer.init(unit)
    episodes, first = 0.0, True
    while episodes < settings.budget:
        fraction = episodes / settings.budget
        temperatures = Temperatures(
            jnp.asarray(_schedule(settings.choice_temperature, fraction)),
            jnp.asarray(_schedule(settings.gap_temperature, fraction)),
        )
        batch = train.take(_minibatch(rng, train.size, settings.batch))
        estimate = _estimate(space, unit, batch, windows, temperatures, loss_weights, settings, rng)
        objective = float(hard_objective(estimate.metrics, batch.config))
        if first:  # the start point's validation
            recorder.record(episodes, unit, objective, force=True)
            first = False
        episodes += episode_equivalents(estimate)
        gradient = jnp.nan_to_num(estimate.gradient)  # a non-finite estimate: no step
        updates, state = optimizer.update(gradient, state, unit)
        unit = jnp.clip(optax.apply_updates(unit, updates), 0.0, 1.0)
        recorder.record(episodes, unit, objective)
    recorder.record(episodes, unit, objective, force=True)
    return episodes


def _estimate(space, unit, batch, windows, temperatures, loss_weights, settings, rng):
    """One gradient `Estimate`: first order, or mixed with zeroth order (whose two extra
    windows per window are charged as simulated steps too)."""
    if settings.zero_order_sigma <= 0:
        return window_gradient(space, unit, batch, windows, temperatures, loss_weights)
    metrics, carries = hard_starts(space, unit, batch, windows)
    key = jax.random.key(int(rng.integers(2**31)))
    args = (temperatures, loss_weights, settings.zero_order_sigma, key)
    loss, gradient, ran, _ = mixed_window_loss(space, unit, batch, carries, windows, *args)
    return Estimate(loss, gradient, metrics, 3 * ran)


# The black-box tuners: ask() -> (P, n) points of the unit box; tell(points, objectives).
# Each starts from the base weights (the first point asked, or the search's mean).


class _Random:
    def __init__(self, start, settings: TuneSettings):
        self.rng = np.random.default_rng(settings.seed)
        self.start, self.size, self.n = np.asarray(start), settings.population, len(start)

    def ask(self):
        points = self.rng.uniform(size=(self.size, self.n))
        if self.start is not None:
            points[0], self.start = self.start, None
        return points

    def tell(self, points, objectives):
        pass


class _CMA:
    def __init__(self, start, settings: TuneSettings):
        import cma

        options = {"bounds": [0.0, 1.0], "popsize": settings.population, "verbose": -9}
        options["seed"] = settings.seed + 1  # cma reads 0 as "from the clock"
        self.es = cma.CMAEvolutionStrategy(np.asarray(start), 0.2, options)

    def ask(self):
        self.asked = self.es.ask()
        return np.asarray(self.asked)

    def tell(self, points, objectives):
        self.es.tell(self.asked, list(map(float, objectives)))


class _TPE:
    def __init__(self, start, settings: TuneSettings):
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        sampler = optuna.samplers.TPESampler(seed=settings.seed)
        self.study = optuna.create_study(sampler=sampler)
        self.names = [f"u{k}" for k in range(len(start))]
        self.study.enqueue_trial(dict(zip(self.names, map(float, start), strict=True)))
        self.size = settings.population
        self.optuna = optuna

    def ask(self):
        distribution = self.optuna.distributions.FloatDistribution(0.0, 1.0)
        self.trials = [
            self.study.ask({name: distribution for name in self.names}) for _ in range(self.size)
        ]
        return np.array([[t.params[name] for name in self.names] for t in self.trials])

    def tell(self, points, objectives):
        for trial, value in zip(self.trials, objectives, strict=True):
            self.study.tell(trial, float(value))


PROPOSERS = {"random": _Random, "cma": _CMA, "tpe": _TPE}


def _black_box(space, train, settings: TuneSettings, recorder, start, loss_weights) -> float:
    proposer = PROPOSERS[settings.method](start, settings)
    episodes, best, best_unit = 0.0, np.inf, np.asarray(start)
    recorder.record(0.0, best_unit, np.nan, force=True)
    while episodes < settings.budget:
        points = np.clip(proposer.ask(), 0.0, 1.0)
        metrics = evaluate(space, points, train)
        objectives = np.asarray(hard_objective(metrics, train.config))
        proposer.tell(points, objectives)
        episodes += points.shape[0] * train.size
        k = int(np.argmin(objectives))
        if objectives[k] < best:
            best, best_unit = float(objectives[k]), points[k]
        recorder.record(episodes, best_unit, best)
    recorder.record(episodes, best_unit, best, force=True)
    return episodes
