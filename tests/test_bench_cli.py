"""Smoke run of sweeps/bench_cli.py (quick size): JSON keys, padding leaves results alone."""

import json

import pytest
from helpers import run_script


@pytest.mark.slow  # a dozen gapjax processes, two demos (make test-slow)
def test_bench_cli_quick(tmp_path):
    run_script("bench_cli", "--quick", "--out", str(tmp_path))
    report = json.loads((tmp_path / "bench_cli_quick.json").read_text())
    assert report["machine"]["cpu"] and report["import_jax_s"] > 0
    plan = report["plan"]["classical"]
    for mode in ("cache", "no_cache"):
        assert set(plan[mode]) == {
            "first_plan",
            "second_plan",
            "other_map_same_bucket",
            "other_map_other_bucket",
        }
        assert all(t > report["import_jax_s"] / 2 for t in plan[mode].values())
    assert report["demo"]["first_demo"] > 0 and report["demo"]["second_demo"] > 0
    assert report["padding"] and all(row["same_results"] for row in report["padding"])
    assert set(report["goals"]) == {"second_plan", "other_map_same_bucket", "second_demo"}
