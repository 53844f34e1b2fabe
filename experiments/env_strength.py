"""Derive the dm_control tasks' servo force limits and write them into lizard_mj/envs/strength.py.

Usage: python experiments/env_strength.py [--write]   (without --write: print the table)
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from lizard_mj.envs import strength

TARGET = Path(strength.__file__)
MARK = "# Written by `python experiments/env_strength.py --write`: do not edit by hand.\n"


def render(table: dict[str, dict[str, float]]) -> str:
    lines = ["FORCE_LIMITS: dict[str, dict[str, float]] = {"]
    for stance, limits in table.items():
        lines.append(f"    {stance!r}: {{")
        lines += [f"        {name!r}: {value!r}," for name, value in limits.items()]
        lines.append("    },")
    lines.append("}")
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--write", action="store_true", help=f"rewrite the table in {TARGET.name}")
    args = ap.parse_args()
    table = {stance: strength.derive(stance) for stance in ("weld", "connect")}
    text = render(table)
    if not args.write:
        print(text)
        return
    src = TARGET.read_text()
    head = src[: src.index(MARK) + len(MARK)]
    TARGET.write_text(head + text)
    print(f"wrote {TARGET}")
    assert re.search(r"FORCE_LIMITS", TARGET.read_text())


if __name__ == "__main__":
    main()
