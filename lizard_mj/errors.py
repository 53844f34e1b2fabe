"""Errors that the CLI turns into one clear line and a non-zero exit."""

import re

#: How a library message names a parameter: in backticks, `name`; the CLI shows its flag.
_PARAM = re.compile(r"`([a-z][a-z0-9_]*)`")


class LizardInputError(ValueError):
    """Bad user input: a value the model cannot be built or run with.

    The message names the offending input and the accepted range, so that the CLI can print
    it (never a traceback from deep inside MuJoCo). A parameter is named as the library takes
    it, in backticks (`speed_tol`); :func:`as_flags` turns those into the CLI's flags.
    """


def as_flags(message: str) -> str:
    """A library message with each `param` written as its command-line flag, --param."""
    return _PARAM.sub(lambda m: "--" + m.group(1).replace("_", "-"), message)


def lookup(table: dict, name: str, kind: str, choices_note: str = ""):
    """``table[name]``, or a :class:`LizardInputError` listing the names there are."""
    try:
        return table[name]
    except KeyError:
        raise LizardInputError(
            f"unknown {kind} {name!r}: choose one of {', '.join(table)}{choices_note}"
        ) from None
