"""The on-disk program store (`gapjax.core.programs`) and the command line's caches."""

import json
import os
import pathlib
import re
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gapjax.core import programs

ROOT = pathlib.Path(__file__).resolve().parents[1]


@programs.jit(static_argnames=("power",))
def _scaled(x, pair, power: int = 2):
    """A small program with a pytree argument, a static one and a pytree result."""
    first, second = pair
    return {"sum": jnp.sum(x**power) * first, "shifted": x + second}


@pytest.fixture
def store(tmp_path):
    programs.open_store(tmp_path)
    yield tmp_path
    programs.open_store(None)


def _expected(x, pair, power):
    first, second = pair
    return {"sum": np.sum(x**power) * first, "shifted": x + second}


def _check(out, x, pair, power):
    expected = _expected(np.asarray(x), pair, power)
    np.testing.assert_allclose(np.asarray(out["sum"]), expected["sum"], rtol=1e-12)
    np.testing.assert_allclose(np.asarray(out["shifted"]), expected["shifted"], rtol=1e-12)


def test_store_writes_one_entry_per_program_and_reads_it_back(store):
    x = jnp.arange(5.0)
    _check(_scaled(x, (2.0, 1.0)), x, (2.0, 1.0), 2)
    assert len(list(store.glob("*.jaxexport"))) == 1
    _check(_scaled(x + 1, (3.0, -1.0)), x + 1, (3.0, -1.0), 2)  # same shapes: same entry
    assert len(list(store.glob("*.jaxexport"))) == 1
    _check(_scaled(x, (2.0, 1.0), power=3), x, (2.0, 1.0), 3)  # another static value
    _check(_scaled(jnp.arange(7.0), (2.0, 1.0)), jnp.arange(7.0), (2.0, 1.0), 2)  # shape
    assert len(list(store.glob("*.jaxexport"))) == 3
    programs.open_store(store)  # a new process's view: nothing loaded, read from disk
    _check(_scaled(x, (5.0, 2.0)), x, (5.0, 2.0), 2)
    assert len(list(store.glob("*.jaxexport"))) == 3


def test_a_damaged_entry_is_exported_again(store):
    x = jnp.arange(4.0)
    _scaled(x, (1.0, 0.0))
    (entry,) = store.glob("*.jaxexport")
    entry.write_bytes(b"not a program")
    programs.open_store(store)
    _check(_scaled(x, (2.0, 0.5)), x, (2.0, 0.5), 2)
    assert entry.stat().st_size > len(b"not a program")


def test_traced_calls_and_precompile_agree_with_the_store_open(store):
    xs = jnp.arange(12.0).reshape(3, 4)
    batched = jax.vmap(lambda x: _scaled(x, (2.0, 1.0)))(xs)  # under a trace: plain jit
    for k in range(3):
        _check(jax.tree.map(lambda a, k=k: a[k], batched), xs[k], (2.0, 1.0), 2)
    grad = jax.grad(lambda x: _scaled(x, (1.0, 0.0))["sum"])(xs[1])
    np.testing.assert_allclose(np.asarray(grad), 2 * np.asarray(xs[1]))
    run = _scaled.precompile(xs[0], (2.0, 1.0), power=2)
    _check(run(xs[2], (4.0, 3.0)), xs[2], (4.0, 3.0), 2)


def test_without_a_store_nothing_is_written(tmp_path):
    programs.open_store(None)
    x = jnp.arange(3.0)
    _check(_scaled(x, (1.0, 2.0)), x, (1.0, 2.0), 2)
    assert programs.store_folder() is None
    assert list(tmp_path.iterdir()) == []


def _gapjax(args, cache: pathlib.Path):
    """(JSON rows, --profile figures) of one ``gapjax`` process using ``cache``."""
    env = dict(os.environ, GAPJAX_JAX_CACHE=str(cache))
    command = [sys.executable, "-m", "gapjax.app.cli", *args, "--json", "--profile"]
    done = subprocess.run(command, env=env, capture_output=True, text=True, check=True, cwd=ROOT)
    (profile,) = [line for line in done.stderr.splitlines() if line.startswith("profile:")]
    figures = re.search(r"trace ([\d.]+).*; (\d+) programs, (\d+) from the cache", profile)
    trace_s, count, hits = float(figures[1]), int(figures[2]), int(figures[3])
    rows = [json.loads(line) for line in done.stdout.splitlines()]
    return rows, {"trace_s": trace_s, "programs": count, "cache_hits": hits}


def test_the_command_line_writes_its_caches_and_the_second_call_reads_them(tmp_path):
    """Two identical ``gapjax gaps`` processes: the first compiles and writes the JAX cache
    and the program store, the second loads every program from them; same output."""
    cache = tmp_path / "cache"
    args = ["gaps", "tests/data/movingai/mapf/room-32-32-4.map"]
    first, first_profile = _gapjax(args, cache)
    assert first_profile["programs"] > 0 and first_profile["cache_hits"] == 0
    stored = sorted((cache / "programs").glob("*.jaxexport"))
    assert stored and [p for p in cache.iterdir() if p.is_file()]  # both caches written
    second, second_profile = _gapjax(args, cache)
    assert second_profile["cache_hits"] == second_profile["programs"] == first_profile["programs"]
    assert second_profile["trace_s"] < first_profile["trace_s"] / 3  # traced from the store
    assert sorted((cache / "programs").glob("*.jaxexport")) == stored
    assert first == second and len(first) > 0


def test_importing_gapjax_compiles_nothing():
    """No program is compiled (nor the backend started by an eager op) at import time."""
    code = (
        "import jax\n"
        "seen = []\n"
        "jax.monitoring.register_event_duration_secs_listener(\n"
        "    lambda event, duration, **kw: seen.append(event))\n"
        "import gapjax, gapjax.app.cli\n"
        "print(len([e for e in seen if e.startswith('/jax/core/compile')]))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.split()[-1] == "0"


def test_an_unwritable_store_folder_only_costs_the_reuse(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    programs.open_store(blocker / "programs")  # cannot be created
    try:
        x = jnp.arange(3.0)
        _check(_scaled(x, (2.0, 1.0)), x, (2.0, 1.0), 2)
        _check(_scaled(x, (3.0, 1.0)), x, (3.0, 1.0), 2)  # from this process's memory
    finally:
        programs.open_store(None)


def test_precompile_compiles_once_per_shape_and_statics():
    programs.open_store(None)
    x = jnp.arange(4.0)
    first = _scaled.precompile(x, (1.0, 2.0), power=2)
    assert _scaled.precompile(x + 1, (3.0, 4.0), power=2) is first  # same shapes
    assert _scaled.precompile(x, (1.0, 2.0), power=3) is not first
    _check(first(x, (5.0, 6.0)), x, (5.0, 6.0), 2)


def test_compile_seconds_count_a_compile_and_not_a_kept_program():
    """`programs.compile_seconds` (what `solve_queries` leaves out of ``time_s``) grows by
    a precompile that compiles, by nothing for one that finds its program."""
    programs.open_store(None)
    x = jnp.arange(7.0)  # a shape no other test compiles
    before = programs.compile_seconds()
    _scaled.precompile(x, (1.0, 2.0), power=5)
    compiled = programs.compile_seconds()
    assert compiled > before
    _scaled.precompile(x + 1, (3.0, 4.0), power=5)
    assert programs.compile_seconds() == compiled
