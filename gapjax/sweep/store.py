"""A sweep's folder: its manifest, a copy of its spec, and its rows as Parquet files.

Rows go to ``rows/part-<row id>.parquet``, one file per chunk, each written to a temporary
name and renamed into place (a rename is atomic): a sweep killed at any moment leaves whole
chunk files and perhaps a temporary one, which the next start deletes. The row ids in the
files are the rows a restarted sweep does not run again. The manifest holds the spec's
digest; a folder refuses the rows of another spec.
"""

from __future__ import annotations

import json
import os
import pathlib

import pyarrow as pa
import pyarrow.parquet as pq

from gapjax.sweep.errors import SweepError
from gapjax.sweep.spec import Spec

MANIFEST = "manifest.json"
ROWS = "rows"


class RowStore:
    """The rows folder of one sweep (`open_store`)."""

    def __init__(self, folder: pathlib.Path):
        self.folder = folder
        self.rows = folder / ROWS

    def done_ids(self) -> set[str]:
        """The row ids already written."""
        done: set[str] = set()
        for part in sorted(self.rows.glob("part-*.parquet")):
            done.update(pq.read_table(part, columns=["row_id"]).column("row_id").to_pylist())
        return done

    def write(self, rows: list[dict]) -> pathlib.Path:
        """Writes one chunk's rows (a new file, atomically); returns its path."""
        if not rows:
            raise ValueError("a chunk without rows")
        final = self.rows / f"part-{rows[0]['row_id']}.parquet"
        temporary = final.with_name(final.name + ".tmp")
        pq.write_table(pa.Table.from_pylist(rows), temporary)
        with open(temporary, "rb") as handle:
            os.fsync(handle.fileno())
        os.replace(temporary, final)
        return final


def open_store(folder, spec: Spec) -> RowStore:
    """The rows folder ``folder`` for ``spec``: made (with its manifest and a copy of the
    spec) if new, checked if not; leftover temporary files deleted. Raises `SweepError` when
    it holds another spec's rows."""
    folder = pathlib.Path(folder)
    manifest = folder / MANIFEST
    if folder.exists() and not folder.is_dir():
        raise SweepError(f"{folder} is a file, not a sweep folder: give a new --out")
    if manifest.exists():
        held = json.loads(manifest.read_text())
        if held.get("spec_digest") != spec.digest:
            raise SweepError(
                f"{folder} holds the rows of another spec ({held.get('spec')}, digest "
                f"{held.get('spec_digest')}; this one is {spec.digest}): give a new --out"
            )
    elif folder.exists() and any(p.name != MANIFEST + ".tmp" for p in folder.iterdir()):
        raise SweepError(f"{folder} is not empty and holds no sweep: give a new --out")
    if not manifest.exists():  # the manifest first: a folder without one stays empty
        folder.mkdir(parents=True, exist_ok=True)
        body = {"spec": str(spec.path), "spec_digest": spec.digest}
        temporary = manifest.with_name(MANIFEST + ".tmp")
        temporary.write_text(json.dumps(body, indent=1) + "\n")
        os.replace(temporary, manifest)
        (folder / "spec.yaml").write_text(spec.path.read_text())
    (folder / ROWS).mkdir(exist_ok=True)
    for leftover in (folder / ROWS).glob("*.tmp"):
        leftover.unlink()
    return RowStore(folder)


def read_rows(folder) -> pa.Table:
    """Every row of the sweep in ``folder``, sorted by row id; raises `SweepError` when it
    holds no sweep."""
    folder = pathlib.Path(folder)
    if not (folder / MANIFEST).exists():
        raise SweepError(f"{folder} holds no sweep (no {MANIFEST})")
    parts = sorted((folder / ROWS).glob("part-*.parquet"))
    if not parts:
        raise SweepError(f"{folder} holds no rows yet")
    table = pa.concat_tables([pq.read_table(p) for p in parts], promote_options="default")
    return table.sort_by("row_id")
