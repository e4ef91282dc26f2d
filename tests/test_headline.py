"""The README's headline table: every number in it is what docs/headline.py reads from the
committed results files under sweeps/results/."""

import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "docs" / "headline.py"


def check(*args: str) -> subprocess.CompletedProcess:
    command = [sys.executable, str(SCRIPT), "--check", *args]
    return subprocess.run(command, cwd=ROOT, capture_output=True, text=True)


def test_the_readme_table_matches_the_results_files():
    child = check()
    assert child.returncode == 0, child.stderr


def test_the_check_fails_on_a_changed_number(tmp_path):
    text = (ROOT / "README.md").read_text()
    row = "| 1,249 (goal 1,000) |"
    assert text.count(row) == 1
    readme = tmp_path / "README.md"
    readme.write_text(text.replace(row, "| 1,250 (goal 1,000) |"))
    child = check("--readme", str(readme))
    assert child.returncode == 1
    assert "whole episodes per minute" in child.stderr and "1,250" in child.stderr
