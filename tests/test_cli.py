"""The command line: output contract and one-line errors with exit status 2."""

import json

import pytest

from gapjax.cli import main, parse_cell


def test_info_json(data_dir, capsys):
    assert main(["info", str(data_dir / "movingai/mapf/den312d.map"), "--json"]) == 0
    row = json.loads(capsys.readouterr().out)
    assert (row["height"], row["width"]) == (81, 65)
    assert 0 < row["free_fraction"] < 1 and row["free_components"] >= 1


@pytest.mark.parametrize(
    "argv,fragment",
    [
        (["info", "tests/data/malformed/unknown_char.map"], "unknown_char.map:6"),
        (["info", "tests/data/malformed/image_missing.yaml"], "missing.pgm"),
        (["info", "nowhere.npy"], "not found"),
        (["info"], "required"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_bad_input_is_one_error_line_with_status_2(argv, fragment, capsys):
    assert main(argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("gapjax: error: ")
    assert fragment in lines[0]
    assert captured.out == ""


def test_parse_cell_is_x_then_y():
    assert parse_cell("3,15") == (15, 3)


def test_demo_writes_figure_and_table(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "30 x 30" in out
    figure = tmp_path / "demo.png"
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
