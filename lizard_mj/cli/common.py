"""What every ``lizard-mj`` command shares: one-line parser errors, the output folder check."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line: ``lizard-mj: error: ...``, exit 2."""

    def error(self, message: str):
        """Print one line and exit 2."""
        self.exit(2, f"lizard-mj: error: {message} (see {self.prog} --help)\n")


def writable(out: Path) -> Path:
    """``out``: the output folder that ``main`` created and owns for this run."""
    return Path(out)


def command_line() -> list[str]:
    """The command line of this run, as results record it."""
    return ["lizard-mj", *sys.argv[1:]]
