"""What every ``lizard-mj`` command shares: one-line parser errors, the command line."""

from __future__ import annotations

import argparse
import sys


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line: ``lizard-mj: error: ...``, exit 2."""

    def error(self, message: str):
        """Print one line and exit 2."""
        self.exit(2, f"lizard-mj: error: {message} (see {self.prog} --help)\n")


def command_line() -> list[str]:
    """The command line of this run, as results record it."""
    return ["lizard-mj", *sys.argv[1:]]
