"""``lizard-mj reproduce``: the main job, every study and ``report.md``.

A thin command over :mod:`lizard_mj.reproduce` and :mod:`lizard_mj.report`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from lizard_mj import defaults
from lizard_mj.cli.argtypes import seed
from lizard_mj.cli.help_text import HELP_REPRODUCE
from lizard_mj.cli.options import add_backend


def add_parsers(sub) -> None:
    """Add ``reproduce`` to the ``lizard-mj`` subparsers."""
    r = sub.add_parser(
        "reproduce",
        help="the main job: every study and report.md",
        description=HELP_REPRODUCE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    r.add_argument("--out", type=Path, required=True, help="output folder")
    r.add_argument("--quick", action="store_true", help="coarse grids, small budgets")
    r.add_argument("--resume", action="store_true", help="resume the sweeps already in --out")
    r.add_argument(
        "--seed",
        type=seed(),
        default=defaults.OPTIMIZE["seed"],
        help="random seed, 1 .. 2^32-1 (default %(default)s)",
    )
    add_backend(r)
    r.add_argument(
        "--docs",
        type=Path,
        default=None,
        metavar="DIR",
        help="also publish the report as DIR/results.md with its figures in "
        "DIR/results/ (the project's docs/results.md is made this way); with --quick only "
        "its answers, as DIR/results/verdicts_quick.json",
    )
    r.add_argument(
        "--crosscheck",
        type=Path,
        default=None,
        metavar="FILE",
        help="a crosscheck.json of 'lizard-mj crosscheck' (GNU Octave and the "
        "authors' code; not run here) whose table the report includes",
    )
    r.add_argument("--quiet", action="store_true", help="no progress bars")


def cmd_reproduce(args) -> int:
    """Run ``lizard-mj reproduce``."""
    from lizard_mj import report
    from lizard_mj.reproduce import reproduce

    out = args.out
    if args.crosscheck is not None:
        report.read_crosscheck(args.crosscheck)  # a bad file is one line, before any study
    path = reproduce(
        out,
        quick=args.quick,
        resume=args.resume,
        seed=args.seed,
        backend=args.backend,
        workers=args.workers,
        address=args.address,
        quiet=args.quiet,
        crosscheck=args.crosscheck,
    )
    if args.docs is not None:
        path = report.publish(out, args.docs)
    if not args.quiet:
        print(f"wrote {path}")
    return 0


COMMANDS = {"reproduce": cmd_reproduce}
