"""Output folders that one run owns, and result sets that appear whole or not at all.

* :func:`owned_folder`: a run takes an exclusive lock on its output folder (``fcntl.flock`` on
  ``.lizard-mj.lock``, which holds the owner's pid, and is removed when the run ends) before it
  writes anything; a second run into that folder, a folder inside it or one above it stops at
  once with one line naming the holder.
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
import fcntl
import json
import os
import time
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
            _is_ours(tmp.name) and tmp.name.endswith(f"-{final.name}")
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
        _fsync_dir(d)
    (folder / JOURNAL_NAME).unlink(missing_ok=True)
    _fsync_dir(folder)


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


#: Lock files this process holds (resolved paths): its own outputs may nest.
_HELD: dict[Path, _Lock] = {}


def _holder(lock_path: Path) -> str | None:
    """The pid in ``lock_path`` if another process holds that lock, else None."""
    try:
        fd = os.open(lock_path, os.O_RDONLY)
    except OSError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
    finally:
        os.close(fd)  # closing drops a shared lock we took
    return None


class _Lock:
    """An exclusive ``flock`` on ``path``, whose file is removed again when it is released.

    A lock file that its holder removed may still be opened by a run that lost the race to
    it; such a run sees that the name now leads to another file (or none) and tries again.
    """

    def __init__(self, path: Path, what: str) -> None:
        self.path = path
        for attempt in range(50):
            try:
                fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise LizardInputError(
                    f"cannot write to output folder {what}: {exc.strerror}"
                ) from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                pid = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
                os.close(fd)
                if attempt < 3:  # a reader testing the lock holds it for microseconds
                    time.sleep(0.02)
                    continue
                raise LizardInputError(
                    f"{what} is in use by another lizard-mj run (pid {pid}): wait for it to "
                    "finish or choose another output"
                ) from None
            try:
                same = os.stat(path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)  # its holder removed it as we opened it: take the new one
        else:  # pragma: no cover - fifty lost races in a row
            raise LizardInputError(f"cannot lock {what}: its lock file keeps changing")
        self.fd = fd
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self.key = path.resolve()
        _HELD[self.key] = self

    def release(self) -> None:
        """Remove the lock file (still holding it), then let go."""
        _HELD.pop(self.key, None)
        with contextlib.suppress(OSError):
            os.unlink(self.path)
        with contextlib.suppress(OSError):
            fcntl.flock(self.fd, fcntl.LOCK_UN)
            os.close(self.fd)


def _others_around(out: Path) -> tuple[Path, str] | None:
    """A folder above ``out``, or inside it, that another run holds: (folder, pid)."""
    real = out.resolve()
    for d in real.parents:
        lock = d / LOCK_NAME
        if lock not in _HELD and (pid := _holder(lock)) is not None:
            return d, pid
    for lock in real.rglob(LOCK_NAME):
        if lock.parent != real and lock.resolve() not in _HELD:
            if (pid := _holder(lock)) is not None:
                return lock.parent, pid
    return None


def _is_ours(name: str) -> bool:
    """A temporary name this package makes: ``.tmp-<pid>-<final name>``."""
    head, _, rest = name.removeprefix(TMP_PREFIX).partition("-")
    return name.startswith(TMP_PREFIX) and head.isdigit() and bool(rest)


def _alive(pid: int) -> bool:
    """Whether a process ``pid`` runs (ours counts as alive: its staged files are live)."""
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return pid < 2**31  # another user's process
    return True


def _stale(p: Path) -> bool:
    """A temporary of ours whose writer is gone (a killed run): safe to remove."""
    if not (p.is_file() and _is_ours(p.name)):
        return False
    pid = int(p.name.removeprefix(TMP_PREFIX).partition("-")[0])
    return not _alive(pid)


def remove_stale(folder: Path) -> None:
    """Temporary files of runs killed before their commit (we own the folder).

    Looked for in the folder and its subfolders one level down, where result sets live; a
    temporary whose writer still runs is left alone.
    """
    for d in (folder, *(c for c in folder.iterdir() if c.is_dir() and not c.is_symlink())):
        for p in d.glob(f"{TMP_PREFIX}*"):
            if _stale(p):
                p.unlink(missing_ok=True)


@contextlib.contextmanager
def owned_folder(out: Path) -> Iterator[Path]:
    """Own the output folder ``out``, and every folder inside it, for the length of the block.

    Creates it if needed, takes its lock, refuses to go on while another run holds a folder
    above or inside it, finishes a journalled commit of a killed run and removes stale
    temporary files. The lock file goes when the block ends; on an error, a folder that this
    run created and left empty is removed again.

    Raises:
        LizardInputError: it cannot be created or written to, another run holds it (or a
            folder above or inside it), or it holds a journal that is not this package's.
    """
    out = Path(out)
    made = [d for d in (out, *out.parents) if not d.exists()]
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise LizardInputError(f"cannot write to output folder {out}: {exc.strerror}") from None
    if not out.is_dir():
        raise LizardInputError(f"output folder {out} is not a folder")
    try:
        lock = _Lock(out / LOCK_NAME, str(out))  # held by another run: leave the folder be
    except BaseException:
        _remove_empty(made)
        raise
    try:
        if (other := _others_around(out)) is not None:
            d, pid = other
            raise LizardInputError(
                f"{out} is in use by another lizard-mj run (pid {pid}) that writes {d}: wait "
                "for it to finish or choose another output"
            )
        recover(out)
        remove_stale(out)
        yield out
    except BaseException:
        lock.release()
        _remove_empty(made)
        raise
    lock.release()


def _remove_empty(made: list[Path]) -> None:
    """Remove the folders a failed run created (deepest first) while they are empty."""
    for d in made:
        with contextlib.suppress(OSError):
            d.rmdir()


@contextlib.contextmanager
def owned_file(path: Path) -> Iterator[Path]:
    """Own one output file (a video): a lock beside it, the folder checked first.

    Raises:
        LizardInputError: its folder cannot be written to, or another run writes this file
            or the folder it is in.
    """
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise LizardInputError(f"{path} is a folder, not a file name")
    if not parent.is_dir():
        raise LizardInputError(f"cannot write {path}: its folder {parent} does not exist")
    lock = _Lock(parent / f".{path.name}.lock", str(path))
    try:
        for d in (parent.resolve(), *parent.resolve().parents):
            held = d / LOCK_NAME
            if held not in _HELD and (pid := _holder(held)) is not None:
                raise LizardInputError(
                    f"{path} is in use by another lizard-mj run (pid {pid}) that writes {d}: "
                    "wait for it to finish or choose another output"
                )
        for stale in parent.glob(f"{TMP_PREFIX}*-{path.name}"):  # of killed runs
            if _stale(stale):
                stale.unlink(missing_ok=True)
        yield path
    finally:
        lock.release()
