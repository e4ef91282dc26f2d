"""Smoke run of sweeps/bench_local.py (quick size): JSON keys, exactness, the flag's child."""

import json

import pytest
from helpers import run_script


@pytest.mark.slow  # ~27 s: two processes, eight programs (make test-slow)
def test_bench_local_quick(tmp_path):
    run_script("bench_local", "--quick", "--out", str(tmp_path))
    report = json.loads((tmp_path / "bench_local.json").read_text())
    assert {"machine", "speed", "goals", "no_ynn", "wall_s"} <= set(report)
    assert report["machine"]["cpu"] and report["machine"]["cores"] >= 1
    for part in (report["speed"], report["no_ynn"]["speed"]):
        rows = {(r["dtype"], r["scorer"]): r for r in part["rows"]}
        assert set(rows) == {
            (d, s) for d in ("float32", "float64") for s in ("gap", "pythonrobotics")
        }
        for key in (("float64", "gap"), ("float64", "pythonrobotics")):
            assert rows[key]["exact"] and rows[key]["numpy_s"] > 0
        assert rows[("float64", "pythonrobotics")]["loop_s_per_sample"] > 0
        assert all(r["step_s"] > 0 and r["compile_s"] > 0 for r in part["rows"])
        assert part["sizes"] and all(r["sample_steps_per_s"] > 0 for r in part["sizes"])
        goal = part["goal"]
        assert goal["step_s"] >= goal["step_s_min"] > 0 and goal["numpy_s"] > 0
        assert goal["ratio_numpy"] == goal["numpy_s"] / goal["step_s"]
    assert report["goals"]["exact"] and report["no_ynn"]["goals"]["exact"]
    assert report["no_ynn"]["flag"] == "--xla_cpu_experimental_ynn_fusion_type="
