"""Helpers shared by the tests: MovingAI queries, batched planning calls, running the
benchmark scripts."""

import functools
import os
import pathlib
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.local import predict, score_samples, window_samples
from gapjax.maps import load_map, load_scen
from gapjax.search import AStarWeights, plan

# The local half's entry points compiled whole (called eagerly, each of their hundreds of
# operations is compiled on its own: seconds a call in a fresh test process).
predict_jit = jax.jit(predict, static_argnums=(3, 4))
score_samples_jit = jax.jit(score_samples, static_argnums=(4, 5))
window_samples_jit = jax.jit(window_samples, static_argnums=(1, 2))


def scen_queries(data_dir, map_rel, scen_rel, rows):
    """(occupancy, starts, goals (row, col), optimal lengths) of ``rows`` of a .scen file."""
    occ = np.asarray(load_map(data_dir / map_rel).occupied)
    scen = load_scen(data_dir / scen_rel)
    rows = np.arange(len(scen.optimal)) if rows is None else np.asarray(rows)
    return occ, scen.start_xy[rows, ::-1], scen.goal_xy[rows, ::-1], scen.optimal[rows]


@functools.partial(jax.jit, static_argnums=3)
def _vmapped(occ, starts, goals, config):
    weights = AStarWeights.classical()
    return jax.vmap(plan, in_axes=(None, 0, 0, None, None))(occ, starts, goals, config, weights)


def batched_lengths(occ, starts, goals, config):
    """(status, length) numpy arrays of a `jax.vmap` batch of classical queries."""
    out = _vmapped(occ, jnp.asarray(starts), jnp.asarray(goals), config)
    return np.asarray(out.status), np.asarray(out.length)


@functools.partial(jax.jit, static_argnums=3)
def sequential_lengths(occ, starts, goals, config):
    """Queries one after another in one call (faster than vmap for the tiled engine)."""

    def query(ends):
        out = plan(occ, ends[0], ends[1], config, AStarWeights.classical())
        return out.status, out.length

    return jax.lax.map(query, (starts, goals))


TESTS = pathlib.Path(__file__).resolve().parent
SWEEPS = TESTS.parent / "sweeps"


# Compiler options (``jax.jit(f).lower(...).compile(DEFAULT_EMITTERS)``) for a program whose
# gradient is checked against finite differences: XLA's default (MLIR) fusion emitters, not
# the suite's older ones (conftest.py), which compile the tuning window's gradient 0.05-0.5%
# off its central differences
DEFAULT_EMITTERS = {"xla_cpu_use_fusion_emitters": True}
X64 = "import jax; jax.config.update('jax_enable_x64', True); "  # before a test module's import


def _child_env(xla_flags: str | None = None) -> dict:
    env = dict(os.environ)
    if os.environ.get("GAPJAX_TEST_JAX_CACHE"):  # the test session's compilation cache
        env["JAX_COMPILATION_CACHE_DIR"] = os.environ["GAPJAX_TEST_JAX_CACHE"]
        env["JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"] = "0"
        env["JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES"] = "0"
    if xla_flags is not None:
        env["XLA_FLAGS"] = xla_flags
    return env


def run_python(code: str, xla_flags: str | None = None) -> str:
    """Runs ``code`` in a child Python with tests/ on its path (``xla_flags``: its XLA_FLAGS);
    returns its standard output, failing the test with its standard error on a non-zero exit."""
    env = _child_env(xla_flags)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(TESTS), env.get("PYTHONPATH")]))
    child = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert child.returncode == 0, child.stderr[-4000:]
    return child.stdout


def run_script(name: str, *args: str) -> str:
    """Runs ``sweeps/<name>.py`` with ``args`` as a user would (a child process); returns its
    standard output and fails the test with its standard error if it exits non-zero."""
    command = [sys.executable, str(SWEEPS / f"{name}.py"), *args]
    child = subprocess.run(command, capture_output=True, text=True, env=_child_env())
    assert child.returncode == 0, child.stderr[-4000:]
    return child.stdout
