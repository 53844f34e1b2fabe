"""What every result file carries: the versions that can change a number, JSON for numpy."""

from __future__ import annotations

import json
import math
import os
import platform
import sys
from pathlib import Path

import numpy as np

import lizard_mj
from lizard_mj.errors import LizardInputError


def command_line() -> list[str]:
    """The command line of this run as results record it: ``lizard-mj`` and its arguments."""
    return ["lizard-mj", *sys.argv[1:]]


def versions() -> dict[str, str]:
    """Versions of everything that can change a number."""
    import mujoco
    import scipy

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
        probe = out / f".write_test-{os.getpid()}"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise LizardInputError(f"cannot write to output folder {out}: {exc.strerror}") from None
    return out


def _finite(o, path: str, bad: list[str]):
    if isinstance(o, dict):
        return {k: _finite(v, f"{path}.{k}" if path else str(k), bad) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_finite(v, f"{path}[{i}]", bad) for i, v in enumerate(o)]
    if isinstance(o, np.ndarray):
        return _finite(o.tolist(), path, bad)
    if isinstance(o, np.generic):
        o = o.item()
    if isinstance(o, float) and not math.isfinite(o):
        bad.append(path)
        return None
    return o


def to_json(obj, indent: int | None = 2) -> str:
    """JSON by RFC 8259: a non-finite number is written as null.

    A record (a dict) then lists where under ``non_finite_values`` (NaN is what a quantity
    that could not be computed holds, e.g. a reference curve without data).
    """
    bad: list[str] = []
    clean = _finite(obj, "", bad)
    if bad and isinstance(clean, dict):
        clean["non_finite_values"] = bad
    return json.dumps(clean, indent=indent, default=json_default, allow_nan=False)
