"""Smoke test of sweeps/bench_default_path.py at its --quick size (make test-slow)."""

import json

import pytest
from helpers import run_script


@pytest.mark.slow  # a child process compiling both planners on four maps
def test_bench_default_path_quick_writes_json(tmp_path):
    printed = run_script(
        "bench_default_path", "--quick", "--rounds", "1", "--queries", "2", "--out", str(tmp_path)
    )
    saved = json.loads((tmp_path / "bench_default_path_quick.json").read_text())
    assert "g/c kept" in printed  # the printed tables' header
    assert saved["machine"]["cpu"] and saved["commit"]
    for label in ("choice", "report"):
        rows = saved[label]["rows"]
        assert rows and saved[label]["summary"]["maps"] == len(rows)
        for row in rows:
            assert row["classical_max_error"] < 1e-3  # exact up to float32 lengths
            assert row["gap_length_ratio_median"] >= 1 - 1e-6  # float32 lengths
            for key in ("scipy_s", "classical_s", "gap_s", "classical_kept_s", "gap_kept_s"):
                assert row[key] > 0
