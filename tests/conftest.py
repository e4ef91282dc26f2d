"""Test-session settings.

* float64 everywhere (exact path lengths, tight QP tolerances);
* JAX's persistent compilation cache in the virtual environment (``GAPJAX_TEST_JAX_CACHE``
  overrides the folder, an empty value turns it off), so that the test processes of one run
  and later runs load the programs another one compiled (the command line, called in these
  processes, uses the same folder: ``GAPJAX_JAX_CACHE``);
* XLA's CPU backend at optimisation level 0 and with its older (non-MLIR) fusion emitters
  unless ``XLA_FLAGS`` is set (``make test-slow`` sets it empty): the same programs, compiled
  in about 0.65x the CPU time (compiling is most of the suite's time; see docs/decisions.md).
"""

import os
import pathlib

FAST_COMPILE = "--xla_backend_optimization_level=0 --xla_cpu_use_fusion_emitters=false"
os.environ.setdefault("XLA_FLAGS", FAST_COMPILE)  # before any backend

import jax  # noqa: E402
import pytest  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"
CACHE = os.environ.get("GAPJAX_TEST_JAX_CACHE", str(ROOT / ".venv" / "jax-cache"))

jax.config.update("jax_enable_x64", True)
os.environ["GAPJAX_JAX_CACHE"] = CACHE  # the command line's cache: the same folder, or off
if CACHE:
    os.environ["GAPJAX_TEST_JAX_CACHE"] = CACHE  # the benchmark scripts' child processes too
    jax.config.update("jax_compilation_cache_dir", CACHE)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


@pytest.fixture
def data_dir() -> pathlib.Path:
    """Root of the copied test data (see tests/data/SOURCES.md)."""
    return DATA


# The files that take longest (summed test time of a fresh-clone run), collected first: with
# whole files per test process (`--dist loadfile`), pytest-xdist hands files out in
# collection order, and a long file handed out last ends the run alone.
LONGEST_FIRST = (  # every file over 10 s, longest first (each of the rest under 10 s)
    "test_tuning.py",
    "test_search.py",
    "test_notebooks.py",
    "test_local_dwa.py",
    "test_episode.py",
    "test_gaps.py",
    "test_app_cli.py",
    "test_trajectory.py",
    "test_app_queries.py",
    "test_search_relax.py",
    "test_search_best_first.py",
    "test_sweep_run.py",
    "test_search_costs.py",
    "test_maps_scenarios.py",
    "test_episode_recovery.py",
    "test_path.py",
    "test_path_middles.py",
    "test_local_blocks.py",
    "test_core_programs.py",
    "test_maps_clearance.py",
    "test_local_discs.py",
)


def pytest_collection_modifyitems(config, items):
    """Moves the `LONGEST_FIRST` files to the front, in that order (a stable sort: the
    tests of a file keep their order, and so their shared compiled programs)."""
    rank = {name: k for k, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))
