"""argparse value types of the ``lizard-mj`` commands: one clear line for a bad number.

Every number must be finite unless the option says otherwise (``--speed-tol inf``); integers
have the bounds the option can use. Parallelism is capped by what the machine can hold.
"""

from __future__ import annotations

import argparse
import math
import os

#: Random seeds: what numpy and pycma accept.
SEED_MAX = 2**32 - 1
#: Memory one parallel worker may need (a simulator, its rollout and inverse data), bytes.
WORKER_BYTES = 256 * 2**20


def number(kind: str, allow_inf: bool = False):
    """A float parser whose error names the option: ``--fps must be a number, got 'x'``."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{kind} must be a number, got {text!r}") from None
        if math.isnan(v) or (math.isinf(v) and not allow_inf):
            raise argparse.ArgumentTypeError(f"{kind} must be a finite number, got {text!r}")
        return v

    return parse


def integer(kind: str, minimum: int | None = None, maximum: int | None = None):
    """An int parser, optionally bounded, whose error names the option."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{kind} must be an integer, got {text[:40]!r}"
            ) from None
        if minimum is not None and v < minimum:
            raise argparse.ArgumentTypeError(f"{kind} must be >= {minimum}, got {v}")
        if maximum is not None and v > maximum:
            raise argparse.ArgumentTypeError(f"{kind} must be <= {maximum}, got {v}")
        return v

    return parse


def seed(kind: str = "--seed"):
    """A random seed, 1 .. 2^32 - 1 (pycma takes 0 for "seed from the clock")."""
    return integer(kind, 1, SEED_MAX)


def max_parallel() -> int:
    """The most workers or threads this machine can run.

    16 per core, and no more than its available memory holds at :data:`WORKER_BYTES` each.
    """
    cores = os.cpu_count() or 1
    try:
        with open("/proc/meminfo") as f:
            avail = next(
                int(line.split()[1]) * 1024 for line in f if line.startswith("MemAvailable:")
            )
    except (OSError, StopIteration, ValueError):
        avail = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_AVPHYS_PAGES")
    return max(1, min(16 * cores, avail // WORKER_BYTES))


def parallel(kind: str):
    """A worker or thread count, 1 .. :func:`max_parallel`."""

    def parse(text: str) -> int:
        v = integer(kind, 1)(text)
        cap = max_parallel()
        if v > cap:
            raise argparse.ArgumentTypeError(
                f"{kind} {v} is more than this machine can run ({cap}: 16 per core, "
                f"{WORKER_BYTES >> 20} MB of free memory each)"
            )
        return v

    return parse
