"""Smoke test of sweeps/bench_gapmap.py at its --quick size (make test-slow)."""

import json

import pytest
from helpers import run_script


@pytest.mark.slow  # a child process compiling the gap map and its peers (make test-slow)
def test_bench_gapmap_quick_writes_json(tmp_path):
    printed = run_script("bench_gapmap", "--quick", "--out", str(tmp_path))
    saved = json.loads((tmp_path / "bench_gapmap.json").read_text())
    assert "maps/s" in printed
    for key in ("gapjax", "peers", "ratios", "goals", "big_shape", "small_batch"):
        assert key in saved
    for key in ("big_s", "big_compile_s", "small_batch_s", "small_maps_per_s", "small_compile_s"):
        assert saved["gapjax"][key] > 0
    for key in ("scipy_big_s", "scipy_small_s_per_map", "oracle_small_s_per_map"):
        assert saved["peers"][key] > 0
    assert saved["big_shape"] == [256, 256] and saved["small_batch"] == 64
    assert saved["ratios"]["scipy_over_gapjax_small"] > 0
