"""Incremental, resumable result tables in Parquet (sweeps and searches).

A table lives in a folder ``NAME.parts/``: every flush writes one Parquet file there, first
under a temporary name and then renamed into place (``os.replace`` is atomic), so a run killed
at any moment (``kill -9`` included) leaves only whole parts and at most one temporary file,
which the next open removes. ``NAME.meta.json`` holds what made the table (settings, seed,
package and MuJoCo versions, command); a rerun with ``resume=True`` checks it against its own
settings, reads the finished rows and computes only the rest. :meth:`ResultStore.finish`
writes the whole table, sorted by its ``index`` column, to ``NAME.parquet`` (also atomically).
Every file carries the metadata, so a table read anywhere says how it was made.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Sequence
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from lizard_mj.errors import LizardInputError
from lizard_mj.outputs import atomic_path, write_atomic
from lizard_mj.ownership import remove_stale
from lizard_mj.records import json_default, to_json

META_KEY = b"lizard_mj"


def _atomic_write_table(table: pa.Table, path: Path) -> None:
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)


class ResultStore:
    """One resumable result table (rows keyed by an integer ``index``).

    Args:
        folder: Output folder (created).
        name: Table name: files ``NAME.parts/``, ``NAME.meta.json``, ``NAME.parquet``.
        meta: What made the table; the keys in ``match`` must agree on a resume.
        match: Keys of ``meta`` that define the table (grid, settings); others (command,
            versions, wall time) may differ between the run and its resume.
        resume: Continue a table already in the folder; without it an existing table is an
            error rather than something overwritten.

    Raises:
        LizardInputError: a table exists and ``resume`` is false, or its settings differ.
    """

    def __init__(
        self, folder: Path, name: str, meta: dict, match: Sequence[str], resume: bool = False
    ) -> None:
        self.folder = Path(folder)
        self.name = name
        self.parts = self.folder / f"{name}.parts"
        self.meta_path = self.folder / f"{name}.meta.json"
        self.final = self.folder / f"{name}.parquet"
        self.meta = json.loads(json.dumps(meta, default=json_default))
        self.match = tuple(match)
        self.digest = settings_digest(self.meta, self.match)
        self.meta["settings_digest"] = self.digest
        parts_exist = bool(part_files(self.parts))
        exists = self.meta_path.exists() or parts_exist
        if exists and not resume:
            raise LizardInputError(
                f"{self.folder} already holds a {name} table: pass `resume` to finish it, or "
                "choose another `out`"
            )
        if exists:
            old = self._old_meta()
            for k in match:
                if old.get(k) != self.meta.get(k):
                    raise LizardInputError(
                        f"cannot resume {self.final}: it was made with {k} = {old.get(k)!r}, "
                        f"this run has {self.meta.get(k)!r}; use the same settings or another "
                        "`out`"
                    )
        self.parts.mkdir(parents=True, exist_ok=True)
        remove_stale(self.parts)  # writes that a kill interrupted
        for tmp in self.parts.glob("*.tmp"):  # and those of folders written before
            tmp.unlink()
        self.corrupt: list[str] = []
        self._check_parts()
        if not exists:  # a resumed table keeps its description until it is finished
            write_atomic(self.meta_path, to_json(self.meta))
        self._rows: list[dict] = []
        self._nparts = max((n for n, _ in part_files(self.parts).values()), default=0)

    def _old_meta(self) -> dict:
        """The settings of the table being resumed; one clear error if they cannot be read."""
        what = f"cannot resume {self.folder}: {self.meta_path.name}"
        if not self.meta_path.is_file():
            raise LizardInputError(
                f"{what} is missing, so its parts cannot be matched to settings; rerun into "
                f"another `out`, or remove {self.parts.name} to start over"
            )
        try:
            old = json.loads(self.meta_path.read_text())
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            raise LizardInputError(
                f"{what} is not readable ({type(exc).__name__}); rerun into another `out`"
            ) from None
        if not isinstance(old, dict):
            raise LizardInputError(f"{what} is not a table description; rerun into another `out`")
        return old

    def _check_parts(self) -> None:
        """Every part must be readable and made with these settings.

        A part that cannot be read (a disk error, a truncated copy) is moved aside to
        ``*.corrupt`` and reported; its points are computed again. A part made with other
        settings stops the run: it is not this table's.
        """
        import sys

        for part in part_files(self.parts):
            try:
                meta = json.loads((pq.read_schema(part).metadata or {}).get(META_KEY, b"{}"))
            except Exception:
                aside = part.with_suffix(".corrupt")
                part.replace(aside)
                self.corrupt.append(part.name)
                print(
                    f"lizard-mj: {part} is corrupt: moved aside to {aside.name}, its points "
                    "are computed again",
                    file=sys.stderr,
                )
                continue
            digest = meta.get("settings_digest") or settings_digest(meta, self.match)
            if digest != self.digest:
                raise LizardInputError(
                    f"cannot resume {self.folder}: part {part.name} was made with other settings "
                    f"than {self.meta_path.name} describes; rerun into another `out`"
                )
        read_parts(self.folder, self.name, ["index"])  # an index in two parts: one error

    def _schema_meta(self) -> dict[bytes, bytes]:
        return {META_KEY: to_json(self.meta, indent=None).encode()}

    def done(self) -> list[dict]:
        """Every finished row (from the parts on disk and the rows not yet flushed)."""
        return read_parts(self.folder, self.name) + list(self._rows)

    def done_indices(self) -> set[int]:
        """Indices of the finished rows."""
        return {int(r["index"]) for r in self.done()}

    def add(self, row: dict) -> None:
        """Buffer one row (it needs an integer ``index``); :meth:`flush` writes it."""
        if "index" not in row:
            raise ValueError("a row needs an 'index'")
        self._rows.append(row)

    def flush(self) -> None:
        """Write the buffered rows as one new part (atomically)."""
        if not self._rows:
            return
        table = pa.Table.from_pylist(self._rows).replace_schema_metadata(self._schema_meta())
        self._nparts += 1
        path = self.parts / f"part-{self._nparts:06d}-{os.getpid()}.parquet"  # PART_NAME
        _atomic_write_table(table, path)
        self._rows = []

    def finish(self, extra_meta: dict | None = None, files=None) -> list[dict]:
        """Flush, write the whole table sorted by index to ``NAME.parquet``; its rows.

        With ``files`` (an :class:`~lizard_mj.outputs.OutputSet`) the table and its updated
        description are staged there, to appear with the rest of that set when it commits;
        without, each is written atomically now.
        """
        self.flush()
        if extra_meta:
            self.meta.update(json.loads(json.dumps(extra_meta, default=json_default)))
        rows = sorted(self.done(), key=lambda r: int(r["index"]))
        table = pa.Table.from_pylist(rows).replace_schema_metadata(self._schema_meta())
        if files is None:
            write_atomic(self.meta_path, to_json(self.meta))
            _atomic_write_table(table, self.final)
        else:
            files.write_json(self.meta_path.name, self.meta)
            pq.write_table(table, files.path(self.final.name))
        return rows


def settings_digest(meta: dict, match: Sequence[str]) -> str:
    """SHA-256 of the settings that define a table (the ``match`` keys of its metadata)."""
    import hashlib

    blob = json.dumps({k: meta.get(k) for k in match}, sort_keys=True, default=json_default)
    return hashlib.sha256(blob.encode()).hexdigest()


#: A part's file name: ``part-<number>-<pid>.parquet``; nothing else in ``NAME.parts/`` is read.
PART_NAME = re.compile(r"part-(\d{6,})-(\d+)\.parquet")


def part_files(parts: Path) -> dict[Path, tuple[int, int]]:
    """The part files in a ``NAME.parts/`` folder, sorted, each with its (number, pid).

    Only names of the exact pattern :data:`PART_NAME` count: a copy (``part-000001-7
    (1).parquet``), an editor's backup or a temporary is not a part.
    """
    if not parts.is_dir():
        return {}
    found = {}
    for p in sorted(parts.iterdir()):
        m = PART_NAME.fullmatch(p.name)
        if m and p.is_file():
            found[p] = (int(m.group(1)), int(m.group(2)))
    return found


def read_parts(folder: Path, name: str, columns: list[str] | None = None) -> list[dict]:
    """The finished rows of a table in progress (or killed), read without touching it.

    ``columns`` reads only those (``index`` is always among them).

    Raises:
        LizardInputError: one grid index is in two parts (a part copied under a part's
            name); the table would hold that point twice.
    """
    rows: list[dict] = []
    seen: dict[int, str] = {}
    for p in part_files(Path(folder) / f"{name}.parts"):
        cols = None if columns is None else sorted({"index", *columns})
        for r in pq.read_table(p, columns=cols).to_pylist():
            i = int(r["index"])
            if i in seen:
                raise LizardInputError(
                    f"{p.parent}: grid index {i} is in both {seen[i]} and {p.name} (a copied "
                    "part?); remove one of them and rerun"
                )
            seen[i] = p.name
            rows.append(r)
    return rows


def read_table(path: Path) -> tuple[list[dict], dict]:
    """Rows and metadata of a finished table (``NAME.parquet``)."""
    t = pq.read_table(path)
    meta = json.loads((t.schema.metadata or {}).get(META_KEY, b"{}"))
    return t.to_pylist(), meta
