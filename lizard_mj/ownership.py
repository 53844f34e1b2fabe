"""Output folders that one run owns, with every folder inside them, for as long as it writes.

:func:`owned_folder`: a run takes an exclusive lock on its output folder (``fcntl.flock`` on
``.lizard-mj.lock``, which holds the owner's pid and is removed when the run ends) before it
writes anything; a second run into that folder, a folder inside it or one above it stops at once
with one line naming the holder. :func:`owned_file` does the same for one file (a video).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import time
from collections.abc import Iterator
from pathlib import Path

from lizard_mj.errors import LizardInputError
from lizard_mj.outputs import TMP_PREFIX, is_temporary, recover

LOCK_NAME = ".lizard-mj.lock"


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


def _refuse_others(what: Path, above: list[Path], below: Path | None = None) -> None:
    """Refuse ``what`` while another run holds a folder of ``above`` or one inside ``below``.

    Inside means up to :data:`NEST_DEPTH` levels down; this run's own locks do not count.

    Raises:
        LizardInputError: naming the holder's pid and the folder it writes.
    """
    locks = [d / LOCK_NAME for d in above]
    if below is not None:
        locks += [q.resolve() for q in _locks_below(below, NEST_DEPTH)]
    for lock in locks:
        if lock not in _HELD and (pid := _holder(lock)) is not None:
            raise LizardInputError(
                f"{what} is in use by another lizard-mj run (pid {pid}) that writes "
                f"{lock.parent}: wait for it to finish or choose another output"
            )


#: How deep the folders a run writes go below its output (``reproduce``'s
#: ``optimize/interrupted/gait``): the depth searched for other runs' locks.
NEST_DEPTH = 3


def _locks_below(folder: Path, depth: int) -> Iterator[Path]:
    """Lock files in the folders up to ``depth`` levels below ``folder`` (links not followed)."""
    if depth == 0:
        return
    try:
        subs = [c for c in folder.iterdir() if c.is_dir() and not c.is_symlink()]
    except OSError:
        return
    for c in subs:
        if (c / LOCK_NAME).exists():
            yield c / LOCK_NAME
        yield from _locks_below(c, depth - 1)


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
    if not (p.is_file() and is_temporary(p.name)):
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
        real = out.resolve()
        _refuse_others(out, list(real.parents), below=real)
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
        real = parent.resolve()
        _refuse_others(path, [real, *real.parents])
        for stale in parent.glob(f"{TMP_PREFIX}*-{path.name}"):  # of killed runs
            if _stale(stale):
                stale.unlink(missing_ok=True)
        yield path
    finally:
        lock.release()
