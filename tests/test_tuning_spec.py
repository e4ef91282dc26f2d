"""Tune specs (`gapjax.tuning.spec`) and `gapjax tune`."""

from __future__ import annotations

import json

import pytest
import yaml

from gapjax.app.cli import main
from gapjax.episode.weights_file import load_weights
from gapjax.sweep import SpecError
from gapjax.tuning import parse_tune_spec


def _spec(tmp_path, **changes):
    raw = {
        "train": [{"paper": [4]}],
        "validate": [{"paper": [3]}],
        "pipelines": ["gap"],
        "static": {"samples": 135, "max_steps": 40, "horizon_steps": 10},
        "tune": {
            "parameters": {"velocity": [0.1, 3.0]},
            "budget": 3,
            "batch": 1,
            "window_steps": 4,
            "population": 1,  # one evaluation program: P = 1, as the validation
        },
    }
    raw.update(changes)
    path = tmp_path / "tune.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path, raw


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"tune": {"parameters": {"speed": [0.1, 1.0]}}}, "tune.parameters.speed: unknown"),
        ({"tune": {"parameters": {"gap": [1.0, 0.5]}}}, "tune.parameters.gap: needs 0 < low"),
        ({"tune": {"parameters": {"gap": [0.1, 1]}, "bogus": 1}}, "tune.bogus: unknown"),
        ({"tune": {"parameters": {"gap": [0.1, 1]}, "budget": 2.5}}, "tune.budget: must be"),
        ({"tune": {"parameters": {"gap": [0.1, 1]}, "method": "sgd"}}, "tune: method must"),
        ({"static": {"samples": [135, 465]}}, "static.samples: a tune spec takes one value"),
        ({"pipelines": ["gap", "conventional"]}, "pipelines: a tune spec tunes one"),
        ({"scenarios": [{"paper": [3]}]}, "scenarios: unknown key"),
        ({"validate": []}, "validate: must be a non-empty list"),
    ],
)
def test_a_malformed_tune_spec_names_the_key(tmp_path, change, message):
    path, raw = _spec(tmp_path, **change)
    with pytest.raises(SpecError, match=message):
        parse_tune_spec(raw, path)


def test_gapjax_tune_writes_weights_that_run_and_sweep_read(tmp_path, capsys):
    path, _ = _spec(tmp_path)
    out = tmp_path / "w.json"
    assert main(["tune", str(path), "--out", str(out), "--method", "random", "--quiet"]) == 0
    pipeline, weights = load_weights(out)
    assert pipeline == "gap" and 0.1 <= float(weights.velocity) <= 3.0
    curve = json.loads((tmp_path / "w.curve.json").read_text())
    assert curve["method"] == "random" and curve["curve"][0]["episodes"] == 0
    assert (tmp_path / "w.png").stat().st_size > 0
    sweep = {"scenarios": [{"paper": [4]}], "weights_file": "w.json", "pipelines": ["gap"]}
    from gapjax.sweep import parse_spec

    spec = parse_spec(sweep, tmp_path / "sweep.yaml")
    assert dict(spec.base_weights["gap"])["velocity"] == pytest.approx(float(weights.velocity))
    bad, _ = _spec(tmp_path, tune={"parameters": {"velocity": [0.1, 3.0]}, "windows": 0})
    assert main(["tune", str(bad), "--out", str(tmp_path / "x.json")]) == 2
    assert "tune: windows must be" in capsys.readouterr().err
    assert not (tmp_path / "x.json").exists()
