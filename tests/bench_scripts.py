"""The benchmark scripts under ``sweeps/`` as modules, for the tests (they are not a package)."""

import functools
import importlib.util
import pathlib

SWEEPS = pathlib.Path(__file__).resolve().parents[1] / "sweeps"


@functools.cache
def load_bench(name: str):
    """Imports ``sweeps/<name>.py`` once (e.g. ``load_bench("bench_gapmap")``)."""
    spec = importlib.util.spec_from_file_location(name, SWEEPS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
