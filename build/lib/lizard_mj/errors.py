"""Errors that the CLI turns into one clear line and a non-zero exit."""


class LizardInputError(ValueError):
    """Bad user input: a value the model cannot be built or run with.

    The message names the offending input and the accepted range, so that the CLI can print
    it as is (never a traceback from deep inside MuJoCo).
    """


def lookup(table: dict, name: str, kind: str, choices_note: str = ""):
    """``table[name]``, or a :class:`LizardInputError` listing the names there are."""
    try:
        return table[name]
    except KeyError:
        raise LizardInputError(
            f"unknown {kind} {name!r}: choose one of {', '.join(table)}{choices_note}"
        ) from None
