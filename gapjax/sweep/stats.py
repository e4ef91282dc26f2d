"""Statistics of sweep rows: bootstrap intervals of means."""

from __future__ import annotations

import numpy as np

BOOTSTRAP_DRAWS = 2000


def bootstrap_interval(values, rng, draws: int = BOOTSTRAP_DRAWS) -> list[float]:
    """95% percentile bootstrap interval of the mean of ``values`` (NaNs when empty);
    ``rng``: a `numpy.random.Generator`."""
    values = np.asarray(values, float)
    if len(values) == 0:
        return [float("nan"), float("nan")]
    means = rng.choice(values, (draws, len(values))).mean(axis=1)
    return [float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))]
