"""Errors that the CLI turns into one clear line and a non-zero exit."""


class LizardInputError(ValueError):
    """Bad user input: a value the model cannot be built or run with.

    The message names the offending input and the accepted range, so that the CLI can print
    it as is (never a traceback from deep inside MuJoCo).
    """
