"""What the experiments that write a page and its record share: the writes, and --from-json.

Imported by ``experiments/compliant_stance.py`` and ``experiments/balance_feedback.py`` (run
as scripts, so this folder is on their path).
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable
from pathlib import Path

from lizard_mj.errors import LizardInputError
from lizard_mj.jsonfile import read_json
from lizard_mj.outputs import write_atomic


def fmt(v, digits: int = 3) -> str:
    """A number for a page, ``digits`` significant; "n/a" for None, NaN or inf."""
    return "n/a" if v is None or not math.isfinite(v) else f"{v:.{digits}g}"


def publish(rec: dict, text: str, doc: Path | None, record: Path | None) -> None:
    """Write the record (JSON) and the page, each whole or not at all, and print the page."""
    if record:
        write_atomic(record, json.dumps(rec, indent=1) + "\n")
    if doc:
        write_atomic(doc, text)
    print(text)


def rerender(name: str, source: Path, doc: Path | None, page: Callable[[dict, str], str]) -> None:
    """Write the page of a saved record (``--from-json``); one line and exit 2 if it is none."""
    try:
        rec = read_json(source, "the record")
        text = page(rec, rec["command"] + (f" --doc {doc}" if doc else ""))
    except (LizardInputError, KeyError, TypeError) as exc:
        print(f"{name}: {source}: not a record ({exc})", file=sys.stderr)
        sys.exit(2)
    publish(rec, text, doc, None)
