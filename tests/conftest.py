"""Test-session settings: float64 everywhere (exact path lengths, tight QP tolerances)."""

import pathlib

import jax
import pytest

jax.config.update("jax_enable_x64", True)

DATA = pathlib.Path(__file__).parent / "data"


@pytest.fixture
def data_dir() -> pathlib.Path:
    """Root of the copied test data (see tests/data/SOURCES.md)."""
    return DATA
