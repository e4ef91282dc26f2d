"""sweeps/clutter_study.py: the narrow robot's radius and the summary (the study's episodes
are the closed loop's, tested in test_episode*.py; a quick run: make test-slow)."""

import importlib.util
import json
import pathlib

import numpy as np
import pytest
from helpers import run_script

from gapjax.maps import cluttered_scenarios, largest_radius_m

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _study():
    spec = importlib.util.spec_from_file_location(
        "clutter_study", ROOT / "sweeps" / "clutter_study.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_narrow_robot_is_3_cm_narrower_than_the_world_admits():
    study = _study()
    worlds = cluttered_scenarios(4, 2)
    radii = study.robot_radii(worlds, "narrow")
    for world, radius in zip(worlds, radii, strict=True):
        assert radius == pytest.approx(largest_radius_m(world) - 0.015, abs=1e-4)
    assert study.robot_radii(worlds, "0.25") == [0.25, 0.25]


def test_summary_counts_arrivals_and_the_speed_fraction():
    study = _study()
    rows = [
        {
            "success": True,
            "collision": False,
            "status": "OK",
            "speed_fraction": 0.6,
            "motion_time_s": 10.0,
            "min_clearance_m": 0.05,
            "recoveries": 0,
            "replans": 0,
        },
        {
            "success": True,
            "collision": False,
            "status": "OK",
            "speed_fraction": 0.8,
            "motion_time_s": 12.0,
            "min_clearance_m": 0.02,
            "recoveries": 1,
            "replans": 0,
        },
        {
            "success": False,
            "collision": True,
            "status": "COLLISION",
            "speed_fraction": 0.1,
            "motion_time_s": 3.0,
            "min_clearance_m": -0.01,
            "recoveries": 0,
            "replans": 1,
        },
    ]
    summary = study.summarize(rows, np.random.default_rng(0))
    assert summary["arrived"] == 2 and summary["worlds"] == 3 and summary["collisions"] == 1
    assert summary["speed_fraction"] == pytest.approx(0.7)  # over the arrivals only
    assert summary["median_motion_time_s"] == pytest.approx(11.0)
    assert summary["statuses"] == {"OK": 2, "COLLISION": 1}
    assert (summary["recoveries"], summary["replans"]) == (1, 1)


@pytest.mark.slow  # four child processes of closed-loop episodes (make test-slow)
def test_clutter_study_quick(tmp_path):
    run_script("clutter_study", "--quick", "--out", str(tmp_path))
    report = json.loads((tmp_path / "clutter_study.json").read_text())
    assert set(report["summary"]) == {
        "gap:0.25",
        "conventional:0.25",
        "gap:narrow",
        "conventional:narrow",
    }
    for rows in report["rows"].values():
        assert [r["world"] for r in rows] == [0, 1]
