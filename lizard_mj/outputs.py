"""Output folders that one run owns, and result sets that appear whole or not at all.

* :func:`owned_folder`: a run takes an exclusive lock on its output folder (``fcntl.flock`` on
  ``.lizard-mj.lock``, which holds the owner's pid) before it writes anything; a second run
  into the same folder stops at once with one line naming the holder.
* :class:`OutputSet`: every file of a run is written under a temporary name beside its final
  one; :meth:`OutputSet.commit` fsyncs them, writes a journal of the renames (atomically), then
  renames each file into place, the describing JSON last. A run killed before the journal
  leaves the previous result untouched (its temporary files are removed by the next run into
  the folder); one killed after it is rolled forward by :func:`recover`, which every reader and
  the next run call first. So a folder holds the old set or the new one, never a mix.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import shutil
from collections.abc import Iterable, Iterator
from pathlib import Path

from lizard_mj.errors import LizardInputError
from lizard_mj.records import to_json

LOCK_NAME = ".lizard-mj.lock"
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


def recover(folder: Path) -> None:
    """Finish a commit that a killed run had journalled (roll forward), if there is one."""
    journal = Path(folder) / JOURNAL_NAME
    if not journal.is_file():
        return
    try:
        renames = json.loads(journal.read_text())["renames"]
    except (OSError, ValueError, KeyError):  # a journal is written atomically: not ours
        return
    for tmp, final in renames:
        if os.path.exists(tmp):
            os.replace(tmp, final)
    for d in {os.path.dirname(f) for _, f in renames}:
        _fsync_dir(Path(d))
    journal.unlink(missing_ok=True)


class OutputSet:
    """The files of one run, staged under temporary names and committed together.

    Args:
        folder: Output folder (must exist).
    """

    def __init__(self, folder: Path, _files: dict | None = None, _prefix: str = "") -> None:
        self.folder = Path(folder)
        self._files: dict[Path, Path] = {} if _files is None else _files
        self._prefix = _prefix

    def sub(self, name: str) -> OutputSet:
        """A view that stages files under ``name/`` into the same set."""
        return OutputSet(self.folder, self._files, f"{self._prefix}{name}/")

    def final(self, name: str) -> Path:
        """Where ``name`` will be once committed."""
        return self.folder / f"{self._prefix}{name}"

    def path(self, name: str) -> Path:
        """A temporary path to write ``name`` to (same suffix, beside the final file)."""
        final = self.final(name)
        final.parent.mkdir(parents=True, exist_ok=True)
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
        journal = self.folder / JOURNAL_NAME
        write_atomic(
            journal, json.dumps({"renames": [[str(self._files[f]), str(f)] for f in order]})
        )
        _fsync_dir(self.folder)
        recover(self.folder)
        self._files.clear()

    def discard(self) -> None:
        """Remove the staged files (an aborted run)."""
        for tmp in self._files.values():
            tmp.unlink(missing_ok=True)
        self._files.clear()

    def __enter__(self) -> OutputSet:
        return self

    def __exit__(self, exc_type, *rest) -> None:
        if exc_type is not None:
            self.discard()


class _Lock:
    def __init__(self, path: Path, what: str) -> None:
        self.path = path
        try:
            self.fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise LizardInputError(
                f"cannot write to output folder {what}: {exc.strerror}"
            ) from None
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            pid = os.pread(self.fd, 32, 0).decode(errors="replace").strip() or "?"
            os.close(self.fd)
            raise LizardInputError(
                f"{what} is in use by another lizard-mj run (pid {pid}): wait for it to finish "
                "or choose another output"
            ) from None
        os.ftruncate(self.fd, 0)
        os.pwrite(self.fd, f"{os.getpid()}\n".encode(), 0)

    def release(self) -> None:
        with contextlib.suppress(OSError):
            fcntl.flock(self.fd, fcntl.LOCK_UN)
            os.close(self.fd)


def _is_ours(name: str) -> bool:
    """A temporary name this package makes: ``.tmp-<pid>-<final name>``."""
    head, _, rest = name.removeprefix(TMP_PREFIX).partition("-")
    return name.startswith(TMP_PREFIX) and head.isdigit() and bool(rest)


def remove_stale(folder: Path) -> None:
    """Temporary files of runs killed before their commit (we own the folder).

    Looked for in the folder and its subfolders one level down, where result sets live.
    """
    for d in (folder, *(c for c in folder.iterdir() if c.is_dir() and not c.is_symlink())):
        for p in d.glob(f"{TMP_PREFIX}*"):
            if p.is_file() and _is_ours(p.name):
                p.unlink(missing_ok=True)


@contextlib.contextmanager
def owned_folder(out: Path) -> Iterator[Path]:
    """Own the output folder ``out`` for the length of the block.

    Creates it if needed, takes its lock, finishes a journalled commit of a killed run and
    removes stale temporary files. On an error, a folder that this run created and left
    empty is removed again.

    Raises:
        LizardInputError: it cannot be created or written to, or another run holds it.
    """
    out = Path(out)
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise LizardInputError(f"cannot write to output folder {out}: {exc.strerror}") from None
    if not out.is_dir():
        raise LizardInputError(f"output folder {out} is not a folder")
    lock = _Lock(out / LOCK_NAME, str(out))  # held by another run: leave the folder be
    try:
        recover(out)
        remove_stale(out)
        yield out
    except BaseException:
        lock.release()
        if created and {p.name for p in out.iterdir()} <= {LOCK_NAME}:
            shutil.rmtree(out, ignore_errors=True)
        raise
    lock.release()


@contextlib.contextmanager
def owned_file(path: Path) -> Iterator[Path]:
    """Own one output file (a video): a lock beside it, the folder checked first.

    Raises:
        LizardInputError: its folder cannot be written to, or another run writes this file.
    """
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise LizardInputError(f"{path} is a folder, not a file name")
    if not parent.is_dir():
        raise LizardInputError(f"cannot write {path}: its folder {parent} does not exist")
    lock = _Lock(parent / f".{path.name}.lock", str(path))
    try:
        for stale in parent.glob(f"{TMP_PREFIX}*-{path.name}"):  # of killed runs: we own it
            if _is_ours(stale.name):
                stale.unlink(missing_ok=True)
        yield path
    finally:
        lock.release()
        with contextlib.suppress(OSError):
            (parent / f".{path.name}.lock").unlink()
