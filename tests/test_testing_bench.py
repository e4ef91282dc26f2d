"""The studies' shared helpers (gapjax.testing.bench)."""

import math
import sys

import numpy as np
import pytest

from gapjax.testing.bench import bootstrap_interval, run_json_child


def test_bootstrap_interval_brackets_the_mean_and_narrows_with_more_data():
    rng = np.random.default_rng(0)
    assert bootstrap_interval([0.7] * 5, rng) == [pytest.approx(0.7), pytest.approx(0.7)]
    assert all(math.isnan(x) for x in bootstrap_interval([], rng))
    small = rng.random(20) < 0.5
    low, high = bootstrap_interval(small, rng)
    assert low <= small.mean() <= high
    wide = high - low
    low, high = bootstrap_interval(np.tile(small, 25), rng)
    assert high - low < wide / 2  # 25x the data: about a fifth of the width


def test_run_json_child_returns_the_last_line_and_names_a_failure():
    ok = [sys.executable, "-c", "print('noise'); print('{\"a\": 1}')"]
    assert run_json_child(ok, "ok") == {"a": 1}
    bad = [sys.executable, "-c", "import sys; sys.stderr.write('boom'); sys.exit(3)"]
    with pytest.raises(RuntimeError, match="child failed:\nboom"):
        run_json_child(bad, "child")
