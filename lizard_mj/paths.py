"""Where the MJCF models and the shared reference data live."""

from __future__ import annotations

import os
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
MJCF_DIR = Path(os.environ.get("LIZARD_MJ_MJCF", REPO_ROOT / "mjcf"))


def reference_dir() -> Path:
    """Folder of the digitised figure data of the paper (Fig 4, Fig 6).

    The data live outside this repository, in ``../shared/reference`` beside the checkout;
    the environment variable ``LIZARD_MJ_REFERENCE`` overrides that (read at each call).
    """
    return Path(os.environ.get("LIZARD_MJ_REFERENCE", REPO_ROOT.parent / "shared" / "reference"))


def mjcf_path(name: str) -> Path:
    """Path of a model file in ``mjcf/``.

    Args:
        name: File name, e.g. ``"three_link.xml"``.

    Returns:
        The absolute path; raises ``FileNotFoundError`` with the searched location if absent.
    """
    path = MJCF_DIR / name
    if not path.is_file():
        raise FileNotFoundError(f"model file {path} not found (set LIZARD_MJ_MJCF to its folder)")
    return path
