"""The learning section of ``docs/results.md``: one marked block that ``make learn`` writes.

``lizard-mj reproduce --docs`` rewrites ``results.md`` whole; :func:`carry` puts the block
of the file it replaces back in, so the two commands' sections live in one page.
"""

from __future__ import annotations

import re

BEGIN = "<!-- learning: written by `make learn`; reproduce keeps it -->"
END = "<!-- /learning -->"
_BLOCK = re.compile(re.escape(BEGIN) + r".*?" + re.escape(END) + r"\n?", re.S)
#: The heading the block goes before when a page has none yet.
ANCHOR = "\n## Figures\n"


def block_of(text: str) -> str | None:
    """The marked block of ``text`` (markers included), or None."""
    m = _BLOCK.search(text)
    return m.group(0) if m else None


def splice(text: str, body: str) -> str:
    """``text`` with its marked block replaced by ``body`` (or ``body`` put before Figures)."""
    return _put(text, f"{BEGIN}\n{body.rstrip()}\n{END}\n")


def carry(old: str | None, new: str) -> str:
    """``new`` with the marked block of ``old`` (if it had one)."""
    block = block_of(old or "")
    return new if block is None else _put(new, block if block.endswith("\n") else block + "\n")


def _put(text: str, block: str) -> str:
    """``text`` with ``block`` (markers included) in place of its own, or before Figures."""
    if _BLOCK.search(text):
        return _BLOCK.sub(lambda _: block, text, count=1)
    if ANCHOR in text:
        head, tail = text.split(ANCHOR, 1)
        return f"{head.rstrip()}\n\n{block}{ANCHOR}{tail}"
    return f"{text.rstrip()}\n\n{block}"
