"""Smoke run of sweeps/bench_global.py (quick size) and its JSON keys."""

from __future__ import annotations

import json

import pytest
from helpers import run_script

from gapjax.testing.bench import parse_variants, speed_goal_ratio, variant_config, variant_key


@pytest.mark.slow  # ~45 s: peers, three engines, a child process (make test-slow)
def test_bench_global_quick_maps_part(tmp_path):
    variants = "full:2,relax:0,relax_tiled:4:8"
    args = ("--quick", "--out", str(tmp_path), "--variants", variants, "--part", "maps")
    run_script("bench_global", *args)
    report = json.loads((tmp_path / "bench_global.json").read_text())
    assert {"maps", "planners", "gap", "variants", "wall_s"} <= set(report)
    assert report["part"] == "maps" and report["gap"] == {}
    for row in report["maps"]:
        for key in ("scipy_s", "pyastar2d_s", "networkx_s", "pathfinding_s", "heapq_expanded"):
            assert row[key] > 0
        result = row["full_b2"]
        assert result["all_ok"] and result["max_err"] < 1e-6
        assert {"compile_batch_s", "batch_s_per_query", "ratio_batch_vs_scipy"} <= set(result)
        for key in ("relax_b0", "relax_tiled_b4_t8_c8"):
            assert row[key]["all_ok"] and row[key]["max_err"] < 1e-6
        goal = row["speed_goal"]
        assert goal["engine"] == "relax_b0" and goal["goal_ratio"] == 1.0  # 32 x 32: default
        assert abs(goal["ratio"] - goal["gapjax_s"] / goal["scipy_s"]) < 1e-12
        assert goal["goal_met"] == (goal["ratio"] <= 1.0)
        best_scipy = min(goal["scipy_s"], goal["scipy_2threads_s"])
        assert abs(goal["ratio_2threads"] - goal["gapjax_2threads_s"] / best_scipy) < 1e-12
        child = goal["one_xla_thread"]  # the same timing with PJRT_NPROC=1, in a child process
        assert child["engine"] == "relax_b0" and "gapjax_2threads_s" not in child
        assert abs(child["ratio"] - child["gapjax_s"] / child["scipy_s"]) < 1e-12
    for row in report["planners"]:
        assert row["classical_max_err"] < 1e-6  # the CLI's classical settings are exact
        assert 1.0 - 1e-9 <= row["gap_length_ratio_median"] <= row["gap_length_ratio_max"]
        assert row["gap"]["s_per_query"] > 0 and row["classical"]["s_per_query"] > 0


@pytest.mark.slow  # ~12 s (make test-slow)
def test_bench_global_quick_gap_part(tmp_path):
    run_script("bench_global", "--quick", "--out", str(tmp_path), "--part", "gap")
    report = json.loads((tmp_path / "bench_global.json").read_text())
    assert report["part"] == "gap" and report["maps"] == []
    # issue 4's target per paper scenario: met by scale 1.0 (the old default), not by the
    # default on scenario 1 (0.57, sweeps/gap_search_study.py chose the weaker stretch)
    assert report["gap"]["routed_x1.0"]["goal_paper"] == {f"paper{k}": True for k in range(1, 5)}
    assert report["gap"]["routed"]["goal_paper"]["paper2"]
    gap = report["gap"]
    assert gap["classical"]["expanded_median"] > 0
    assert gap["default"] == "landmarked" and gap["landmarked"]["goal_met_median"]
    for name in ("routed", "routed_x1.0", "paper_normalized"):
        assert 0 < gap[name]["expanded_ratio_median"]
        assert gap[name]["length_ratio_median"] >= 1 - 1e-9
        assert {"goal_met", "goal_met_paper", "goal_met_median", "goal_paper"} <= set(gap[name])
    # Quick size: the four paper scenarios only.
    assert gap["routed_x1.0"]["goal_met_paper"] and gap["routed_x1.0"]["goal_met"]
    assert gap["routed"]["count"] == "expanded" and gap["paper_normalized"]["count"] != "expanded"
    assert len(gap["paper_scenarios"]["routed"]) == 4


def test_variants_parse_and_name():
    variants = parse_variants("full:2,relax_tiled:32:16,relax_tiled:16:8:4")
    assert variants == [
        ("full", 2.0, None, None),
        ("relax_tiled", 32.0, 16, None),
        ("relax_tiled", 16.0, 8, 4),
    ]
    config = variant_config(*variants[1], (64, 64))
    assert (config.tile, config.local_steps, config.tile_capacity) == (16, 16, 8)
    assert variant_key(config) == "relax_tiled_b32_t16_c8"
    config = variant_config(*variants[2], (64, 64))
    assert (config.tile, config.local_steps, config.tile_capacity) == (8, 8, 4)
    assert variant_key(variant_config(*variants[0], (64, 64))) == "full_b2"


def test_speed_goal_ratio_by_size():
    ratio = speed_goal_ratio
    assert ratio((32, 32)) == ratio((64, 64)) == 1.0
    assert ratio((256, 256)) == ratio((512, 512)) == 2.0
    assert ratio((81, 65)) is None and ratio((128, 128)) is None
