"""Result sets that appear whole or not at all (who may write a folder: :mod:`.ownership`).

* :class:`OutputSet`: every file of a run is written under a temporary name beside its final
  one; :meth:`OutputSet.commit` fsyncs them, writes a journal of the renames (atomically), then
  renames each file into place, the describing JSON last. A run killed before the journal
  leaves the previous result untouched (its temporary files are removed by the next run into
  the folder); one killed after it is rolled forward by :func:`recover`, which the next run
  into the folder calls first, while readers refuse the folder until then
  (:func:`check_settled`). The journal holds names relative to its folder, each checked to be
  a temporary of this package inside it. So a folder holds the old set or the new one, never
  a mix.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
from collections.abc import Iterable, Iterator
from pathlib import Path

from lizard_mj.errors import LizardInputError
from lizard_mj.records import to_json

JOURNAL_NAME = ".lizard-mj.commit.json"
TMP_PREFIX = ".tmp-"


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_file(path: Path) -> None:
    with open(path, "rb") as f:
        os.fsync(f.fileno())


def temp_name(path: Path) -> Path:
    """The temporary name of ``path`` while this process writes it (same folder, same suffix)."""
    return path.with_name(f"{TMP_PREFIX}{os.getpid()}-{path.name}")


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A temporary path to write ``path`` to; on success fsynced and renamed into place.

    On an error (a kill, a full disk) the temporary file is removed and ``path`` keeps what it
    held before.
    """
    path = Path(path)
    tmp = temp_name(path)
    try:
        yield tmp
        _fsync_file(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_atomic(path: Path, data: str | bytes) -> None:
    """Write one file whole or not at all (:func:`atomic_path`)."""
    with atomic_path(path) as tmp:
        if isinstance(data, bytes):
            tmp.write_bytes(data)
        else:
            tmp.write_text(data)


def os_error(exc: OSError, what: str) -> LizardInputError:
    """One clear line for a failed write (a full disk names itself)."""
    if exc.errno == errno.ENOSPC:
        return LizardInputError(
            f"no space left on the device while writing {what}; finished "
            "results are kept, free space and rerun (sweeps: `resume`)"
        )
    return LizardInputError(f"cannot write {what}: {exc.strerror or exc}")


#: What a journal of this package says it is (a journal of another form is refused).
JOURNAL_FORMAT = "lizard-mj commit journal 2"


def _journal_error(journal: Path, why: str) -> LizardInputError:
    return LizardInputError(
        f"{journal} is not a commit journal of this package ({why}): nothing was renamed; "
        "move it away if the folder is yours"
    )


def _inside(folder: Path, rel: object, journal: Path) -> Path:
    """``folder / rel`` for a relative name that stays inside ``folder``; refuse anything else."""
    if not isinstance(rel, str) or not rel or "\x00" in rel:
        raise _journal_error(journal, f"an entry {rel!r} is not a file name")
    parts = rel.split("/")
    if rel.startswith("/") or any(q in ("", ".", "..") for q in parts) or len(parts) > 2:
        raise _journal_error(journal, f"{rel!r} is not a name inside its folder")
    path = folder / rel
    if path.parent.is_symlink() or not path.resolve().is_relative_to(folder.resolve()):
        raise _journal_error(journal, f"{rel!r} leads outside its folder")
    return path


def _journal_renames(folder: Path) -> list[tuple[Path, Path]] | None:
    """The renames a pending journal in ``folder`` asks for, every entry checked; None: none.

    Each entry must be a temporary of this package (``.tmp-<pid>-<name>``) and its final name,
    side by side inside ``folder`` (or one sub-folder down). Anything else is refused.
    """
    journal = folder / JOURNAL_NAME
    if not journal.is_file():
        if journal.exists() or journal.is_symlink():
            raise _journal_error(journal, "it is not a plain file")
        return None
    if journal.is_symlink():
        raise _journal_error(journal, "it is a link")
    try:
        if journal.stat().st_size > 1 << 20:
            raise _journal_error(journal, "it is over 1 MiB")
        doc = json.loads(journal.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError):
        raise _journal_error(journal, "not readable JSON") from None
    if not isinstance(doc, dict) or doc.get("format") != JOURNAL_FORMAT:
        raise _journal_error(journal, f"no format {JOURNAL_FORMAT!r}")
    renames = doc.get("renames")
    if not isinstance(renames, list):
        raise _journal_error(journal, "no list of renames")
    out = []
    for entry in renames:
        if not (isinstance(entry, list) and len(entry) == 2):
            raise _journal_error(journal, "an entry is not a pair of names")
        tmp, final = (_inside(folder, r, journal) for r in entry)
        if tmp.parent != final.parent or not (
            is_temporary(tmp.name) and tmp.name.endswith(f"-{final.name}")
        ):
            raise _journal_error(journal, f"{entry[0]!r} is not a temporary of {entry[1]!r}")
        out.append((tmp, final))
    return out


def pending_commit(folder: Path) -> bool:
    """Whether ``folder`` holds the journal of a commit that a killed run did not finish."""
    journal = Path(folder) / JOURNAL_NAME
    return journal.exists() or journal.is_symlink()


def check_settled(folder: Path, what: str) -> None:
    """For readers: refuse a folder whose last commit was cut short (a writer finishes it).

    Raises:
        LizardInputError: ``folder`` holds a pending journal; reading it would mix two runs.
    """
    if pending_commit(folder):
        raise LizardInputError(
            f"cannot read {what}: {folder} holds a commit that a killed run did not finish; "
            "rerun the command that wrote it (any lizard-mj run into that folder finishes it)"
        )


def recover(folder: Path) -> None:
    """Finish a commit that a killed run had journalled (roll forward), if there is one.

    The journal names files relative to its own folder, so this works from any working
    directory and in a copy of the folder (the copy is rolled forward, never the original).
    Only a writer that owns ``folder`` calls it.

    Raises:
        LizardInputError: the journal is malformed or names anything but this package's
            temporaries inside ``folder``; nothing is renamed then.
    """
    folder = Path(folder)
    renames = _journal_renames(folder)
    if renames is None:
        return
    for tmp, final in renames:
        if tmp.is_file() and not tmp.is_symlink():
            os.replace(tmp, final)
    for d in {f.parent for _, f in renames}:
        if d.is_dir():  # a sub-folder removed since the kill has nothing to sync
            _fsync_dir(d)
    (folder / JOURNAL_NAME).unlink(missing_ok=True)
    _fsync_dir(folder)


def is_temporary(name: str) -> bool:
    """A temporary name this package makes: ``.tmp-<pid>-<final name>``."""
    head, _, rest = name.removeprefix(TMP_PREFIX).partition("-")
    return name.startswith(TMP_PREFIX) and head.isdigit() and bool(rest)


class OutputSet:
    """The files of one run, staged under temporary names and committed together.

    Args:
        folder: Output folder (must exist).
    """

    def __init__(
        self, folder: Path, _files: dict | None = None, _prefix: str = "", _made=None
    ) -> None:
        self.folder = Path(folder)
        self._files: dict[Path, Path] = {} if _files is None else _files
        self._made: list[Path] = [] if _made is None else _made  # folders this set created
        self._prefix = _prefix
        if _files is None and self.folder.is_dir():
            recover(self.folder)  # a journal a killed run left: finished, never overwritten

    def sub(self, name: str) -> OutputSet:
        """A view that stages files under ``name/`` into the same set."""
        return OutputSet(self.folder, self._files, f"{self._prefix}{name}/", self._made)

    def final(self, name: str) -> Path:
        """Where ``name`` will be once committed."""
        return self.folder / f"{self._prefix}{name}"

    def path(self, name: str) -> Path:
        """A temporary path to write ``name`` to (same suffix, beside the final file)."""
        final = self.final(name)
        if not final.parent.is_dir():
            missing = [d for d in (final.parent, *final.parent.parents) if not d.exists()]
            final.parent.mkdir(parents=True, exist_ok=True)
            self._made.extend(missing)  # deepest first: removed in this order if left empty
        tmp = self._files[final] = temp_name(final)
        return tmp

    def write_text(self, name: str, text: str) -> None:
        """Stage a text file."""
        self.path(name).write_text(text)

    def write_json(self, name: str, obj) -> None:
        """Stage a JSON file (RFC 8259: non-finite numbers written as null, see ``to_json``)."""
        self.write_text(name, to_json(obj))

    def commit(self, last: Iterable[str] = ()) -> None:
        """Rename every staged file into place, the names in ``last`` last (in that order).

        ``last`` names the JSON that describes the run: its presence marks the set complete.
        """
        tail = [self.final(n) for n in last]
        order = [f for f in self._files if f not in tail] + [f for f in tail if f in self._files]
        for final in order:
            _fsync_file(self._files[final])

        def rel(path: Path) -> str:
            return path.relative_to(self.folder).as_posix()

        journal = self.folder / JOURNAL_NAME
        doc = {
            "format": JOURNAL_FORMAT,
            "folder": str(self.folder.resolve()),  # for a person reading it; names are relative
            "renames": [[rel(self._files[f]), rel(f)] for f in order],
        }
        write_atomic(journal, json.dumps(doc))
        _fsync_dir(self.folder)
        recover(self.folder)
        self._files.clear()
        self._made.clear()

    def discard(self) -> None:
        """Remove the staged files (an aborted run)."""
        for tmp in self._files.values():
            tmp.unlink(missing_ok=True)
        self._files.clear()
        for d in self._made:  # a folder this set made and nothing else filled
            with contextlib.suppress(OSError):
                d.rmdir()
        self._made.clear()

    def __enter__(self) -> OutputSet:
        return self

    def __exit__(self, exc_type, *rest) -> None:
        if exc_type is not None:
            self.discard()
