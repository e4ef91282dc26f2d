"""sweeps/trajectory_study.py: its choice rule on hand-made summaries, and a smoke run."""

import importlib.util
import json
import pathlib

import pytest
from helpers import run_script

SCRIPT = pathlib.Path(__file__).resolve().parents[1] / "sweeps" / "trajectory_study.py"


def _study():
    spec = importlib.util.spec_from_file_location("trajectory_study", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _summaries(study, medians: dict, unconverged=()) -> dict:
    """Summaries with the given median QP ms per variant name (others 100 ms)."""
    out = {}
    for name in study._variants():
        converged = 9 if name in unconverged else 10
        out[name] = {"queries": 10, "converged": converged, "median_qp_ms": medians.get(name, 100)}
    return out


def test_choice_rule_takes_the_largest_tau_that_meets_the_goal():
    study = _study()
    medians = {"tau_4.0": 6.0, "tau_2.0_all_rows": 4.0, "tau_2.0": 4.5, "tau_1.0": 1.0}
    assert study.choose(_summaries(study, medians)) == (2.0, False)
    medians["tau_8.0"] = 4.9
    assert study.choose(_summaries(study, medians)) == (8.0, True)
    # a mode with an unconverged QP does not count, whatever its time
    assert study.choose(_summaries(study, medians, unconverged=("tau_8.0",))) == (2.0, False)
    assert study.choose(_summaries(study, {"tau_None_all_rows": 3.0})) == (None, False)
    # none meets: the smallest tau, in its faster mode
    assert study.choose(_summaries(study, {"tau_1.0": 50.0})) == (1.0, True)


@pytest.mark.slow  # fits on three MovingAI maps and generated scenarios (make test-slow)
def test_trajectory_study_smoke(tmp_path):
    run_script(
        "trajectory_study", "--city", "2", "--mapf", "1", "--generated", "2", "--out", str(tmp_path)
    )
    report = json.loads((tmp_path / "trajectory_study.json").read_text())
    assert set(report["sets"]) >= {"choice", "report_boston", "report_generated_seed3"}
    for part in report["sets"].values():
        for name, rows in part["rows"].items():
            assert part["summaries"][name]["converged"] == sum(r["status"] == 0 for r in rows)
            for row in rows:
                if row["status"] == 0:  # inside the corridor, which holds the polyline's cells
                    assert row["deviation_cells"] >= 0 and row["jerk"] > 0
