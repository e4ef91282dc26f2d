"""What a sweep row records about where it ran: gapjax and jax versions, the git commit of
the gapjax checkout, the CPU model."""

from __future__ import annotations

import functools
import pathlib
import platform
import subprocess


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``), or what `platform` knows."""
    try:
        with open("/proc/cpuinfo") as info:
            names = [line.split(":", 1)[1] for line in info if line.startswith("model name")]
        if names:
            return names[0].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def git_commit() -> str:
    """The commit of the checkout gapjax is imported from (``-dirty`` with uncommitted
    changes), or "unknown" outside a git checkout."""
    folder = pathlib.Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(
            ["git", "-C", str(folder), "rev-parse", "HEAD"], capture_output=True, text=True
        )
        if head.returncode != 0:
            return "unknown"
        status = subprocess.run(
            ["git", "-C", str(folder), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
        )
    except OSError:
        return "unknown"
    return head.stdout.strip() + ("-dirty" if status.stdout.strip() else "")


@functools.cache
def provenance() -> dict:
    """{gapjax_version, jax_version, git_commit, cpu} of this process."""
    from importlib.metadata import PackageNotFoundError, version

    import jax

    try:
        gapjax_version = version("gapjax")
    except PackageNotFoundError:  # run from a checkout that is not installed
        gapjax_version = "unknown"
    return {
        "gapjax_version": gapjax_version,
        "jax_version": jax.__version__,
        "git_commit": git_commit(),
        "cpu": cpu_model(),
    }
