"""What every result file carries: the versions that can change a number, JSON for numpy."""

from __future__ import annotations

import platform
from pathlib import Path

import mujoco
import numpy as np
import scipy

import lizard_mj
from lizard_mj.errors import LizardInputError


def versions() -> dict[str, str]:
    """Versions of everything that can change a number."""
    out = {
        "lizard_mj": lizard_mj.__version__,
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "python": platform.python_version(),
    }
    from importlib.metadata import PackageNotFoundError, version

    for pkg in ("cma", "pyarrow", "dm-control", "ray"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            pass
    return out


def json_default(o):
    """``json.dumps`` default for numpy scalars and arrays."""
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o))


def writable_dir(out: Path) -> Path:
    """Create the folder ``out`` if needed and check that it can be written to.

    Raises:
        LizardInputError: it cannot be created or written to (the reason in one line).
    """
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write_test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise LizardInputError(f"cannot write to output folder {out}: {exc.strerror}") from None
    return out
