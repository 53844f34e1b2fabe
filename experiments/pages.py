"""What the experiments that write a page and its record share: the writes, and --from-json.

Imported by ``experiments/compliant_stance.py`` and ``experiments/balance_feedback.py`` (run
as scripts, so this folder is on their path).
"""

from __future__ import annotations

import json
import math
import statistics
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


def free_optimum(folder: Path) -> dict:
    """The ``optimum.json`` of a ``lizard-mj optimize --trunk free --out DIR`` folder.

    Raises:
        LizardInputError: no record there, or a rail search's.
    """
    best = read_json(folder / "optimum.json", "the optimum")
    if best.get("trunk") != "free":
        raise LizardInputError(f"{folder} is not a free-trunk search")
    return best


def skid(rows: list[dict]) -> str | None:
    """Why a free run's speed falls, from its periods' rows; None where they lack the columns.

    The ground's push (``ground_push_m_s``, mean over the rows) and the touching toe's slip
    (``toe_slip_m_s``, median of the periods' medians) of
    :func:`lizard_mj.biomech.unaided_search.period_rows`.
    """
    if not rows or "ground_push_m_s" not in rows[0]:
        return None
    push = sum(r["ground_push_m_s"] for r in rows) / len(rows)
    slips = [r["toe_slip_m_s"] for r in rows if r["toe_slip_m_s"] is not None]
    slip = statistics.median(slips) if slips else math.nan
    return (
        f"* The ground's part: over these periods its fore-aft force on the feet changes the "
        f"lizard's speed by {fmt(push)} m/s a period (mean), and a touching toe slides over "
        f"the floor at {fmt(slip)} m/s (median)"
        + (
            ". The feet skid where a runner's stand: while a toe touches, the leg's sweep does "
            "not carry it back at the trunk's speed, and the friction against the skid brakes "
            "the run."
            if push < 0.0 and slip > 0.05  # a toe that slides by more than 5 cm/s
            else "."
        )
    )
