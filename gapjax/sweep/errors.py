"""The sweep layer's user errors."""

from __future__ import annotations


class SpecError(ValueError):
    """A malformed spec: ``<file>: <key>: <what is wrong>``."""

    def __init__(self, path, key: str, message: str):
        super().__init__(f"{path}: {key}: {message}")


class SweepError(ValueError):
    """A sweep that cannot run as asked (a folder holding another spec's rows, ...)."""
