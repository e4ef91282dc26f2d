"""The documentation: every `gapjax.<name>` that a docstring, the README or a page under docs/
names exists, and the API reference (mkdocs + mkdocstrings, `make docs`) builds with warnings
as errors."""

from __future__ import annotations

import ast
import importlib
import pathlib
import re
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOTTED = re.compile(r"`(gapjax(?:\.\w+)+)")  # a code span that starts with a dotted name
IN_CODE = re.compile(r"\b(gapjax(?:\.\w+)+)")  # a dotted name in a fenced code block


def resolves(dotted: str) -> bool:
    """Whether ``dotted`` names a module, or an attribute or field of one (a NamedTuple's or a
    dataclass's field counts, with or without a default)."""
    parts = dotted.split(".")
    for k in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:k]))
        except ImportError:
            continue
        for attr in parts[k:]:
            named_fields = getattr(obj, "_fields", ())
            fields = {*getattr(obj, "__dataclass_fields__", {})}
            fields |= set(named_fields) if isinstance(named_fields, tuple) else set()
            if hasattr(obj, attr):
                obj = getattr(obj, attr)
            elif attr in fields:
                obj = None  # a field: nothing below it is named
            else:
                return False
        return True
    return False


def _docstrings(path: pathlib.Path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            doc = ast.get_docstring(node, clean=False)
            if doc:
                yield getattr(node, "lineno", 1), doc


def _named():
    """(file, line, dotted name) of every `gapjax.<name>` in docstrings and the docs."""
    for path in sorted((ROOT / "gapjax").rglob("*.py")):
        for line, doc in _docstrings(path):
            for name in DOTTED.findall(doc):
                yield path.relative_to(ROOT), line, name
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]:
        fenced = False
        for line, text in enumerate(page.read_text().splitlines(), 1):
            if text.startswith("```"):
                fenced = not fenced
            for name in (IN_CODE if fenced else DOTTED).findall(text):
                yield page.relative_to(ROOT), line, name


def test_resolves_tells_existing_names_from_missing_ones():
    assert resolves("gapjax.search.plan") and resolves("gapjax.search.PlanResult.expanded")
    assert resolves("gapjax.episode.EpisodeConfig.max_steps")  # a dataclass field
    assert not resolves("gapjax.search.plan.plan") and not resolves("gapjax.nothing")


def test_every_gapjax_name_in_docstrings_and_docs_exists():
    missing = [f"{path}:{line}: {name}" for path, line, name in _named() if not resolves(name)]
    assert not missing, "names of missing objects:\n" + "\n".join(missing)


def test_the_api_reference_builds_with_warnings_as_errors(tmp_path):
    site = tmp_path / "site"
    command = [sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(site)]
    child = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
    assert child.returncode == 0, child.stderr[-4000:]
    page = (site / "api" / "maps" / "index.html").read_text()
    assert "make_grid" in page and "Occupancy grids" in page
