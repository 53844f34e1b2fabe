"""argparse value types of the ``lizard-mj`` commands: one clear line for a bad number."""

from __future__ import annotations

import argparse


def number(kind: str):
    """A float parser whose error names the option: ``--fps must be a number, got 'x'``."""

    def parse(text: str) -> float:
        try:
            return float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{kind} must be a number, got {text!r}") from None

    return parse


def integer(kind: str, minimum: int | None = None):
    """An int parser, optionally with a lower bound, whose error names the option."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{kind} must be an integer, got {text!r}") from None
        if minimum is not None and v < minimum:
            raise argparse.ArgumentTypeError(f"{kind} must be >= {minimum}, got {v}")
        return v

    return parse
