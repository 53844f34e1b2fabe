"""A user's JSON file read strictly: anything but a small, plain JSON document is one clear error.

Refused, each with a line that names the file: a missing file, a folder, a device or pipe (it
could be endless), a file over :data:`MAX_BYTES`, text that is not UTF-8 or not JSON, a key
given twice in one object (the later would silently win), nesting too deep for the parser, a
number too long to read.
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

from lizard_mj.errors import LizardInputError

#: Largest JSON file read (bytes): a parameter or cross-check file is a few kB.
MAX_BYTES = 16 << 20


class _DuplicateKeyError(ValueError):
    pass


def _no_duplicates(pairs: list[tuple[str, object]]) -> dict:
    out: dict = {}
    for k, v in pairs:
        if k in out:
            raise _DuplicateKeyError(k)
        out[k] = v
    return out


def loads(text: str) -> object:
    """``json.loads`` that refuses a key given twice in one object (``ValueError``)."""
    return json.loads(text, object_pairs_hook=_no_duplicates)


def read_json(path: str | Path, what: str) -> object:
    """The JSON document in ``path``; ``what`` names it in errors ("parameter file").

    Raises:
        LizardInputError: the file cannot be read as one small JSON document.
    """
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise LizardInputError(f"{what} not found: {p}") from None
    except OSError as exc:
        raise LizardInputError(f"cannot read {what} {p}: {exc.strerror}") from None
    if stat.S_ISDIR(st.st_mode):
        raise LizardInputError(f"{what} {p} is a folder, not a JSON file")
    if not stat.S_ISREG(st.st_mode):
        raise LizardInputError(f"{what} {p} is not a plain file (a device or a pipe?)")
    too_big = f"{what} {p} is over {MAX_BYTES >> 20} MiB: not a JSON file of ours"
    if st.st_size > MAX_BYTES:
        raise LizardInputError(too_big)
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK)
        with os.fdopen(fd, "rb") as f:
            data = f.read(MAX_BYTES + 1)
    except OSError as exc:
        raise LizardInputError(f"cannot read {what} {p}: {exc.strerror}") from None
    if len(data) > MAX_BYTES:  # it grew while we read
        raise LizardInputError(too_big)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise LizardInputError(f"{what} {p} is not UTF-8 text (JSON)") from None
    try:
        return loads(text)
    except _DuplicateKeyError as e:
        raise LizardInputError(
            f"{what} {p} gives the key {e.args[0]!r} twice; each name may appear once"
        ) from None
    except RecursionError:
        raise LizardInputError(f"{what} {p} is nested too deeply to be read") from None
    except json.JSONDecodeError as e:
        raise LizardInputError(f"{what} {p} is not valid JSON: {e}") from None
    except ValueError as e:  # e.g. an integer too long to read
        raise LizardInputError(
            f"{what} {p} holds a number that cannot be read: {str(e).splitlines()[0][:80]}"
        ) from None
