"""Smoke test of sweeps/bench_qp.py at its --quick size (make test-slow)."""

import json

import numpy as np
import pytest
from helpers import run_script


@pytest.mark.slow  # a child process fitting corridors with every solver (make test-slow)
def test_bench_qp_quick(tmp_path):
    for peer in ("osqp", "clarabel", "piqp"):  # the [bench] extras
        pytest.importorskip(peer)
    run_script("bench_qp", "--quick", "--no-city", "--out", str(tmp_path))
    payload = json.loads((tmp_path / "bench_qp.json").read_text())
    assert {"sizes", "batch", "repeats", "compile_s", "rows"} <= set(payload)
    rows = payload["rows"]
    keys = {"n_segments", "problem", "method", "median_ms", "ratio", "max_diff", "note"}
    assert all(keys <= set(r) for r in rows)
    methods = {(r["problem"], r["method"]) for r in rows}
    for needed in [
        ("eq", "gapjax banded jit"),
        ("eq", "LAPACK solve_banded"),
        ("corridor", "gapjax.qp proxqp proxsuite hermite"),
        ("corridor", "gapjax.qp proxqp proxsuite hermite all rows"),
        ("corridor", "gapjax.qp proxqp proxsuite hermite Eq 19 alone"),
        ("corridor", "gapjax.qp WarmQP re-solve hermite"),
        ("corridor", "qpsolvers piqp hermite"),
    ]:
        assert needed in methods
    for r in rows:
        assert r["median_ms"] > 0 and np.isfinite(r["median_ms"])
        if r["method"].startswith(("gapjax", "LAPACK", "qpsolvers piqp", "qpsolvers clarabel")):
            assert r["max_diff"] < 1e-6, r


@pytest.mark.slow  # plans on a 256 x 256 city map and fits its corridor trajectory
def test_bench_qp_city_part(tmp_path):
    pytest.importorskip("piqp")
    run_script("bench_qp", "--quick", "--out", str(tmp_path))
    city = json.loads((tmp_path / "bench_qp.json").read_text())["city"]
    (row,) = city["rows"]
    assert row["status"] == 0 and row["variables"] > 100  # the longest query converges
    assert row["gapjax_excess"] is not None and row["gapjax_excess"] < 1e-6
    assert city["summary"]["converged"] == 1 and city["summary"]["median_piqp_ms"] > 0
