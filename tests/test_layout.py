"""The package layout: one folder per pipeline stage, imports flowing one way, no circles."""

from __future__ import annotations

import ast
import pathlib

import pytest

import gapjax

PACKAGE = pathlib.Path(gapjax.__file__).parent
# Pipeline order: a stage may import itself and the stages before it, never a later one.
STAGES = (
    "core",
    "maps",
    "gaps",
    "search",
    "path",
    "trajectory",
    "local",
    "episode",
    "sweep",
    "tuning",
    "plot",
    "app",
)
REFERENCES = "testing"  # may import any stage; no stage imports it


def _modules() -> dict[str, pathlib.Path]:
    """Dotted module name -> file, for every module of the package."""
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def _imports(path: pathlib.Path, modules) -> set[str]:
    """The gapjax modules a file imports, anywhere in it (function-level imports too).

    ``from pkg import name`` depends on ``pkg`` (Python runs its ``__init__`` first) and on
    ``pkg.name`` when that is a module.
    """
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
            found.update(f"{node.module}.{alias.name}" for alias in node.names)
    return {name for name in found if name in modules}


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: _imports(path, modules) - {name} for name, path in modules.items()}


def _stage(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None  # None: the top-level re-exports


def upward_imports(graph) -> list[str]:
    """Edges that break the stage order (or reach into `testing` from a stage)."""
    bad = []
    for module, targets in graph.items():
        source = _stage(module)
        for target in targets:
            stage = _stage(target)
            if source is None or source == REFERENCES or stage is None:
                if stage is None and source is not None:
                    bad.append(f"{module} -> {target} (the top-level package)")
                continue
            if stage == REFERENCES or STAGES.index(stage) > STAGES.index(source):
                bad.append(f"{module} -> {target}")
    return sorted(bad)


def find_cycle(graph) -> list[str] | None:
    """One import circle (as a list of modules, first repeated last), or None."""
    state: dict[str, int] = {}  # 1 on the current path, 2 done
    path: list[str] = []

    def visit(node):
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return path[path.index(nxt) :] + [nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def test_every_module_belongs_to_a_known_stage():
    stages = {_stage(name) for name in _modules()} - {None}
    assert stages <= set(STAGES) | {REFERENCES}, stages - set(STAGES)


def test_imports_flow_down_the_pipeline():
    assert upward_imports(_graph()) == []


def test_no_import_cycles():
    assert find_cycle(_graph()) is None


@pytest.mark.parametrize(
    "graph, upward, cycle",
    [
        ({"gapjax.core.a": {"gapjax.search.b"}, "gapjax.search.b": set()}, 1, False),
        ({"gapjax.search.a": {"gapjax.testing.b"}, "gapjax.testing.b": set()}, 1, False),
        ({"gapjax.search.a": {"gapjax.search.b"}, "gapjax.search.b": {"gapjax.search"}}, 0, False),
        (
            {
                "gapjax.search": {"gapjax.search.a"},
                "gapjax.search.a": {"gapjax.search.b"},
                "gapjax.search.b": {"gapjax.search"},
            },
            0,
            True,
        ),
    ],
)
def test_the_checks_catch_what_they_should(graph, upward, cycle):
    """The two checks on small hand-made graphs: an upward import, an import of the
    references, a stage importing its own package's re-exports through a circle."""
    assert len(upward_imports(graph)) == upward
    assert (find_cycle(graph) is not None) == cycle


def test_top_level_names_are_re_exported():
    for name in gapjax.__all__:
        assert hasattr(gapjax, name), name
    for name in ("plan_queries", "gap_map", "plan", "plan_global", "load_map", "fit_trajectory"):
        assert name in gapjax.__all__
