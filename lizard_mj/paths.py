"""Where the MJCF models and the shared reference data live."""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from lizard_mj.errors import LizardInputError

REPO_ROOT = Path(__file__).resolve().parent.parent


def mjcf_dir() -> Path:
    """Folder of the model files: the package data ``lizard_mj.mjcf``.

    In a checkout that is the top-level ``mjcf/``; in an installed wheel, its copy inside the
    package. The environment variable ``LIZARD_MJ_MJCF`` overrides it (read at each call).
    """
    env = os.environ.get("LIZARD_MJ_MJCF")
    if env:
        return Path(env)
    return Path(str(resources.files("lizard_mj.mjcf")))


def reference_dir() -> Path:
    """Folder of the digitised figure data of the paper (Fig 4, Fig 6).

    The data live outside this repository, in ``../shared/reference`` beside the checkout;
    the environment variable ``LIZARD_MJ_REFERENCE`` overrides that (read at each call).
    """
    return Path(os.environ.get("LIZARD_MJ_REFERENCE", REPO_ROOT.parent / "shared" / "reference"))


def mjcf_path(name: str) -> Path:
    """Path of a model file.

    Args:
        name: File name, e.g. ``"three_link.xml"``.

    Returns:
        The absolute path.

    Raises:
        LizardInputError: the file is not there (the message names the folder searched).
    """
    path = mjcf_dir() / name
    if not path.is_file():
        raise LizardInputError(
            f"model file {path} not found (LIZARD_MJ_MJCF names the model folder; unset, the "
            "models installed with the package are used)"
        )
    return path


def load_spec(name: str):
    """The :class:`mujoco.MjSpec` of a model file, or one clear error if it cannot be loaded.

    Raises:
        LizardInputError: the file is missing or is not a model MuJoCo can read.
    """
    import mujoco

    path = mjcf_path(name)
    try:
        return mujoco.MjSpec.from_file(str(path))
    except ValueError as exc:
        first = " ".join(str(exc).split())[:160]
        raise LizardInputError(
            f"model file {path} cannot be loaded ({first}); unset "
            "LIZARD_MJ_MJCF to use the models installed with the "
            "package"
        ) from None
