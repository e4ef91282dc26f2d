"""The gap search study: its maps (`gapjax.testing.data.wall_maps`), its choice rule
(`gapjax.sweep.rules.fewest_within_goal`), the default it chose, a smoke run of
sweeps/gap_search_study.py."""

import json
import pathlib

import jax
import numpy as np
import pytest
import scipy.ndimage
from helpers import run_script

from gapjax.search import default_weights
from gapjax.sweep.rules import fewest_within_goal
from gapjax.testing.data import WALL_FAMILY, wall_maps

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_wall_maps_are_bordered_connected_and_reproducible():
    maps = wall_maps(5, 6, 40, **WALL_FAMILY)
    again = wall_maps(5, 6, 40, **WALL_FAMILY)
    for (occ, start, goal), (occ2, start2, goal2) in zip(maps, again, strict=True):
        assert occ.shape == (40, 40) and np.array_equal(occ, occ2)
        assert (start, goal) == (start2, goal2)
        assert occ[0].all() and occ[-1].all() and occ[:, 0].all() and occ[:, -1].all()
        assert not occ[start] and not occ[goal] and start[1] < goal[1]
        labels, _ = scipy.ndimage.label(~occ)
        assert labels[start] == labels[goal]
        walls = np.flatnonzero(occ[1:-1].mean(axis=0) > 0.5)  # mostly blocked columns
        assert len(walls) >= 2 * WALL_FAMILY["walls"][0]  # two-cell walls


def _row(expanded, length_median, length_max):
    row = {
        "expanded_ratio_median": expanded,
        "length_ratio_median": length_median,
        "length_ratio_max": length_max,
    }
    row["lengths_within_goal"] = length_median <= 1.02 and length_max <= 1.06
    return row


def test_choice_rule_takes_the_fewest_cells_within_the_length_goal():
    rows = {"a": _row(0.4, 1.0, 1.07), "b": _row(0.7, 1.0, 1.05), "c": _row(0.9, 1.0, 1.0)}
    assert fewest_within_goal(rows) == "b"  # a has fewer cells but a worst case above +6%
    rows["d"] = _row(0.6, 1.021, 1.03)  # median above +2%
    assert fewest_within_goal(rows) == "b"
    assert fewest_within_goal({"a": _row(0.4, 1.0, 1.2)}) is None


def test_default_weights_are_the_committed_choice():
    """The gap planner's default weights on the study's map sizes are the candidate the
    committed study chose."""
    result = json.loads((ROOT / "sweeps" / "results" / "gap_search_study.json").read_text())
    chosen = result["candidates"][result["chosen"]]
    weights = default_weights("gap", (30, 30))
    np.testing.assert_allclose([float(x) for x in weights][: len(chosen)], chosen, atol=1e-6)
    assert float(weights.clearance) == 0.0  # the study ran without the clearance cost
    assert default_weights("gap", (30, 30)) is weights  # built once
    assert result["choice"]["candidates"][result["chosen"]]["lengths_within_goal"]


def test_default_weights_follow_the_float_dtype():
    """The kept presets are per float dtype: float32 weights where x64 is off."""
    from gapjax.search import AStarWeights

    with jax.enable_x64(False):
        single = default_weights("classical", (30, 30))
    double = default_weights("classical", (30, 30))
    assert single.h_grid.dtype == np.float32 and double.h_grid.dtype == np.float64
    for got, want in zip(double, AStarWeights.classical(), strict=True):
        assert float(got) == float(want)
    assert default_weights("gap", (200, 200)).gap_route.dtype == np.float64
    np.testing.assert_array_equal(
        [float(x) for x in default_weights("gap", (200, 200))],
        [float(x) for x in AStarWeights.routed()],
    )


@pytest.mark.slow  # ~60 s (make test-slow)
def test_smoke_run(tmp_path):
    run_script("gap_search_study", "--count", "3", "--scen", "2", "--out", str(tmp_path))
    result = json.loads((tmp_path / "gap_search_study.json").read_text())
    assert set(result["report"]) >= {"report_fresh_seeds", "report_size_64", "report_paper"}
    for row in result["choice"]["candidates"].values():
        assert row["queries"] == 3 and 0 < row["expanded_ratio_median"]
        assert row["length_ratio_median"] >= 1 - 1e-9
    for part in (result["choice"], *result["report"].values()):  # admissible: optimal lengths
        assert abs(part["candidates"]["landmarks"]["length_ratio_max"] - 1.0) < 1e-9
    assert result["machine"]["cpu"]
