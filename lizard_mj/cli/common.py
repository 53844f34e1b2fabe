"""What every ``lizard-mj`` command shares: one-line parser errors, the command line."""

from __future__ import annotations

import argparse
from pathlib import Path

from lizard_mj.errors import LizardInputError
from lizard_mj.records import command_line  # noqa: F401 (the commands' import)

PRESET_HELP = (
    "a named gait: 'authors' (the authors' published optimum) or 'optimum' (our "
    "CMA-ES optimum of Eq 21 at 4 m/s)"
)


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line: ``lizard-mj: error: ...``, exit 2."""

    def error(self, message: str):
        """Print one line and exit 2."""
        self.exit(2, f"lizard-mj: error: {message} (see {self.prog} --help)\n")


def add_gait_source(p: argparse.ArgumentParser, params_help: str):
    """The gait a command runs: ``--preset NAME`` or ``--params FILE.json`` (one of them).

    Returns the group, where a command may add another source.
    """
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--preset", help=PRESET_HELP)
    src.add_argument("--params", type=Path, metavar="FILE.json", help=params_help)
    return src


def gait_params(args):
    """The :class:`~lizard_mj.biomech.gait.GaitParams` that ``add_gait_source``'s flags name."""
    from lizard_mj.biomech import gait

    return gait.preset(args.preset) if args.preset else gait.GaitParams.from_json(args.params)


def refuse_free_only(given) -> None:
    """Refuse the free trunk's options set on the rail, where they would be ignored.

    ``given``: ``(flag, value, default)`` triples; those whose value is not the default are
    named in one line (:class:`~lizard_mj.errors.LizardInputError`).
    """
    set_ = [flag for flag, value, default in given if value != default]
    if set_:
        raise LizardInputError(f"{', '.join(set_)}: for --trunk free only")
