"""Jitted entry points whose traced programs can be kept on disk between processes.

JAX's persistent compilation cache skips XLA's compile on a second run, but every process
still traces and lowers each program to find its cache key (0.3-0.9 s for the planner's and
the episode's programs). `jit` here is `jax.jit` plus that missing half: while a program
store is open (`open_store`; the command line opens one, the library never does), a call
with concrete arguments looks its program up by (function, static arguments, argument
shapes and dtypes, versions, x64 and XLA flags) and runs the stored `jax.export` program,
or exports it there first. Results are those of the jitted function: the stored program is
its lowered module.

Calls under a trace (inside another jit, vmap or grad), with an unprintable static argument,
or of a function whose program cannot be exported go straight to `jax.jit`. With no store
open a call costs one dictionary lookup more than `jax.jit`'s.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import os
import pathlib
import pickle
import time

import jax
import numpy as np

_STORE: dict = {"folder": None, "loaded": {}, "failed": set()}
_COMPILING = {"seconds": 0.0}  # `precompile`'s compile time in this process


def compile_seconds() -> float:
    """Seconds this process has spent compiling in `StoredJit.precompile` (a timer that
    excludes compiling subtracts the difference of two readings; plain calls of a `jit`
    function, which compile inside `jax.jit`, are not counted)."""
    return _COMPILING["seconds"]


def bucket(count: int, least: int = 1) -> int:
    """The padded size of ``count`` items: the next power of two >= count, and at least
    ``least``. Eager callers pad arrays to it so that a jitted function compiles once per
    bucket, not once per size."""
    return max(least, 1 << max(count - 1, 0).bit_length())


def open_store(folder: pathlib.Path | str | None) -> None:
    """Keeps the programs of every `jit` function called from now on in ``folder`` (created
    when needed); None closes the store."""
    _STORE["folder"] = None if folder is None else pathlib.Path(folder)
    _STORE["loaded"] = {}
    _STORE["failed"] = set()


def store_folder() -> pathlib.Path | None:
    """The open store's folder, or None."""
    return _STORE["folder"]


def jit(fn=None, *, static_argnames=(), static_argnums=()):
    """`jax.jit` with static arguments (by name or position), whose programs go to the open
    store (module docstring). Use as ``@jit`` or ``@jit(static_argnames=(...))``. The result
    forwards ``lower``, ``trace`` and the rest of `jax.jit`'s attributes."""
    if fn is None:
        return functools.partial(
            jit, static_argnames=static_argnames, static_argnums=static_argnums
        )
    names = [static_argnames] if isinstance(static_argnames, str) else list(static_argnames)
    numbers = [static_argnums] if isinstance(static_argnums, int) else list(static_argnums)
    parameters = list(inspect.signature(fn).parameters)
    names += [parameters[k] for k in numbers]
    return StoredJit(fn, tuple(dict.fromkeys(names)))


class StoredJit:
    """A jitted function with an on-disk program store (`jit`)."""

    def __init__(self, fn, static_argnames: tuple[str, ...]):
        self._jitted = jax.jit(fn, static_argnames=static_argnames)
        self._signature = inspect.signature(fn)
        self._static = static_argnames
        self._name = f"{fn.__module__}.{fn.__qualname__}"
        self._compiled = {}  # (program key, store folder) -> compiled function
        functools.update_wrapper(self, fn)

    def __getattr__(self, name):  # lower, trace, eval_shape, clear_cache, ...
        return getattr(self._jitted, name)

    def __call__(self, *args, **kwargs):
        if _STORE["folder"] is None:  # no store open: plain jit, no key to compute
            return self._jitted(*args, **kwargs)
        program, leaves = self._program(self._key(args, kwargs))
        if program is None:
            return self._jitted(*args, **kwargs)
        exported, out_tree = program
        return jax.tree.unflatten(out_tree, exported.call(*leaves))

    def precompile(self, *args, **kwargs):
        """A compiled function of these arguments' shapes and static values (like
        ``lower(*args, **kwargs).compile()``, its program from the open store when there is
        one), compiled once per process for each; call it with the non-static arguments,
        positionally."""
        keyed = self._key(args, kwargs)
        key = keyed[0]
        cached = self._compiled.get((key, _STORE["folder"])) if key is not None else None
        if cached is not None:
            return cached
        start = time.perf_counter()
        program, leaves = self._program(keyed)
        if program is None:
            bound = self._signature.bind(*args, **kwargs)
            bound.apply_defaults()  # all positional: called with the dynamic ones in order
            compiled = self._jitted.lower(*bound.args).compile()
        else:
            compiled = self._stored_compiled(program, leaves)
        if key is not None:
            self._compiled[(key, _STORE["folder"])] = compiled
        _COMPILING["seconds"] += time.perf_counter() - start
        return compiled

    def _stored_compiled(self, program, leaves):
        exported, out_tree = program
        compiled = jax.jit(exported.call).lower(*leaves).compile()
        names = [name for name in self._signature.parameters if name not in self._static]

        def run(*dynamic_args):
            dynamic = dict(zip(names, dynamic_args, strict=True))
            return jax.tree.unflatten(out_tree, compiled(*jax.tree.leaves(dynamic)))

        return run

    def _key(self, args, kwargs):
        """(program key or None, statics, treedef, flat dynamic arguments)."""
        bound = self._signature.bind(*args, **kwargs)
        bound.apply_defaults()
        statics = {k: v for k, v in bound.arguments.items() if k in self._static}
        dynamic = {k: v for k, v in bound.arguments.items() if k not in self._static}
        leaves, treedef = jax.tree.flatten(dynamic)
        return _program_key(self._name, statics, treedef, leaves), statics, treedef, leaves

    def _program(self, keyed):
        """((exported, output treedef), flat dynamic arguments) from the open store
        (exported there first when missing), or (None, None) for a plain jit call;
        ``keyed`` is `_key`'s tuple for the call's arguments."""
        folder = _STORE["folder"]
        if folder is None:
            return None, None
        key, statics, treedef, leaves = keyed
        if key is None or key in _STORE["failed"]:
            return None, None
        program = _STORE["loaded"].get(key) or _read(folder, key)
        if program is None:
            program = self._export(statics, treedef, leaves)
            if program is None:
                _STORE["failed"].add(key)
                return None, None
            _write(folder, key, program)
        _STORE["loaded"][key] = program
        return program, leaves

    def _export(self, statics, treedef, leaves):
        """(exported program of the flat function, output treedef), or None when it cannot
        be exported (these arguments then go to the plain jit call, which reports errors)."""
        out_tree = []

        def flat(*flat_leaves):
            dynamic = jax.tree.unflatten(treedef, flat_leaves)
            out = self._jitted(**dynamic, **statics)
            leaves_out, tree = jax.tree.flatten(out)
            out_tree.append(tree)
            return leaves_out

        try:
            exported = jax.export.export(jax.jit(flat))(*leaves)
            exported.serialize()  # fails here if the program holds something unserializable
        except Exception:  # noqa: BLE001 (any failure: the plain jit call reports real errors)
            return None
        return exported, out_tree[0]


def _program_key(name: str, statics: dict, treedef, leaves) -> str | None:
    """Hex digest naming one program, or None when an argument has no stable description
    (a tracer, or a static whose repr holds an object address)."""
    parts = [name, _source_digest(), jax.__version__, jax.default_backend()]
    parts.append(str(jax.config.jax_enable_x64))
    parts.append(os.environ.get("XLA_FLAGS", ""))
    for key in sorted(statics):
        text = repr(statics[key])
        if " at 0x" in text:
            return None
        parts.append(f"{key}={text}")
    parts.append(str(treedef))
    for leaf in leaves:
        if isinstance(leaf, jax.core.Tracer):
            return None
        weak = isinstance(leaf, (bool, int, float, complex)) or getattr(leaf, "weak_type", False)
        dtype = jax.dtypes.canonicalize_dtype(getattr(leaf, "dtype", None) or np.result_type(leaf))
        parts.append(f"{np.shape(leaf)}:{dtype}:{weak}")
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()


@functools.cache
def _source_digest() -> str:
    """Digest of gapjax's source files: any change to the code names new programs."""
    digest = hashlib.sha256()
    package = pathlib.Path(__file__).resolve().parents[1]
    for path in sorted(package.rglob("*.py")):
        digest.update(path.relative_to(package).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def _paths(folder: pathlib.Path, key: str) -> tuple[pathlib.Path, pathlib.Path]:
    return folder / f"{key}.jaxexport", folder / f"{key}.tree"


def _read(folder: pathlib.Path, key: str):
    """(exported, output treedef) from the store, or None (missing or unreadable)."""
    program, tree = _paths(folder, key)
    try:
        exported = jax.export.deserialize(bytearray(program.read_bytes()))
        out_tree = pickle.loads(tree.read_bytes())
    except Exception:  # noqa: BLE001 (a missing, partial or stale entry is exported anew)
        return None
    return exported, out_tree


def _write(folder: pathlib.Path, key: str, program) -> None:
    """Writes one entry (each file through a temporary name, so a reader never sees half);
    a folder that cannot be written leaves the entry in this process only."""
    exported, out_tree = program
    try:
        folder.mkdir(parents=True, exist_ok=True)
        for path, data in zip(
            _paths(folder, key), (exported.serialize(), pickle.dumps(out_tree)), strict=True
        ):
            temporary = path.with_suffix(f".{os.getpid()}.tmp")
            temporary.write_bytes(data)
            temporary.replace(path)
    except OSError:
        pass
