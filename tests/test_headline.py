"""The README's headline table and measured limits: every number in them is what
docs/headline.py reads from the committed results files under sweeps/results/."""

import pathlib
import re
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
    found = re.search(r"\| whole episodes per minute[^|]*\| ([\d,]+) \(goal 1,000\) \|", text)
    assert found is not None
    changed = f"{int(found.group(1).replace(',', '')) + 49:,}"
    readme = tmp_path / "README.md"
    readme.write_text(text.replace(found.group(0), found.group(0).replace(found.group(1), changed)))
    child = check("--readme", str(readme))
    assert child.returncode == 1
    assert "whole episodes per minute" in child.stderr and changed in child.stderr


def test_the_check_fails_on_a_changed_limit(tmp_path):
    """One number of the generated known-limits bullets changed (the maze's ratio to scipy)."""
    text = (ROOT / "README.md").read_text()
    begin = text.index("<!-- measured limits:")
    region = text[begin : text.index("<!-- end of measured limits -->")]
    ratio = re.search(r"takes (\d+)x scipy's Dijkstra", region)
    assert ratio is not None
    changed = region.replace(ratio.group(0), f"takes {int(ratio.group(1)) + 1}x scipy's Dijkstra")
    readme = tmp_path / "README.md"
    readme.write_text(text.replace(region, changed))
    child = check("--readme", str(readme))
    assert child.returncode == 1 and "maze of 1-cell corridors" in child.stderr


def test_the_results_pages_sweep_tables_are_the_sweeps_and_a_changed_cell_is_caught(tmp_path):
    """docs/results_tables.py --check on a copy of docs/results.md with one cell changed: it
    fails, and its diff shows that cell alone (so every other generated line, of all the
    tables, equals the page's)."""
    text = (ROOT / "docs" / "results.md").read_text()
    row = "| 0.25 (default) | 100/100 |"  # the gap weight table's default row
    (line,) = [x for x in text.splitlines() if x.startswith(row)]
    page = tmp_path / "results.md"
    page.write_text(text.replace(line, line.replace(row, "| 0.25 (default) | 99/100 |")))
    command = [sys.executable, str(ROOT / "docs" / "results_tables.py"), "--check"]
    child = subprocess.run([*command, "--page", str(page)], capture_output=True, text=True)
    assert child.returncode == 1
    changed = [
        line
        for line in child.stderr.splitlines()
        if line[:1] in "+-" and not line.startswith(("+++", "---"))
    ]
    changed_row = row.replace("100/100", "99/100")
    assert len(changed) == 2
    assert changed[0].startswith("-" + changed_row) and changed[1].startswith("+" + row)
    assert changed[0][1 + len(changed_row) :] == changed[1][1 + len(row) :]  # the rest equal
