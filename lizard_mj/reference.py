"""Reference data digitised from the authors' public repository (``../shared/reference``).

The data stay outside this repository; functions here read them from
:func:`lizard_mj.paths.reference_dir` and raise :class:`ReferenceDataMissingError` with a clear
message when they are absent, so that callers can go on without them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lizard_mj.errors import LizardInputError
from lizard_mj.paths import reference_dir


class ReferenceDataMissingError(FileNotFoundError):
    """The shared reference data are not where they are looked for."""


def _load_csv(name: str) -> tuple[list[str], np.ndarray]:
    path = reference_dir() / name
    if not path.is_file():
        raise ReferenceDataMissingError(
            f"reference data {path} not found: put the shared data beside the checkout "
            "(../shared/reference) or set LIZARD_MJ_REFERENCE; comparisons with the paper "
            "are skipped without it"
        )
    try:
        with path.open(encoding="utf-8") as fh:
            header = fh.readline().strip().split(",")
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        first = " ".join(str(exc).split())[:120]
        raise LizardInputError(
            f"reference data {path} cannot be read as a CSV table of numbers ({first})"
        ) from None
    bad = np.flatnonzero(~np.all(np.isfinite(data), axis=1))
    if bad.size:
        raise LizardInputError(
            f"reference data {path} has values that are not finite numbers "
            f"in data row {int(bad[0]) + 1}"
        )
    if data.shape[0] < 2:
        raise LizardInputError(f"reference data {path} has fewer than two rows of data")
    return header, data


def grf_profile() -> dict[str, np.ndarray]:
    """Fig 4 ground reaction forces: ``time_axis`` (figure units), ``grf_x_N``, ``grf_y_N``."""
    _, a = _load_csv("fig4a_grf_x.csv")
    _, b = _load_csv("fig4b_grf_y.csv")
    return {"time_axis": a[:, 0], "grf_x_N": a[:, 1], "grf_y_N": b[:, 1]}


@dataclass(frozen=True)
class Fig6Joint:
    """Fig 6(b) curves of one joint over two gait cycles (normalised angles)."""

    phase_deg: np.ndarray
    real_lizard: np.ndarray
    paper_model: np.ndarray


def fig6(joint: str) -> Fig6Joint:
    """Fig 6(b) normalised angle of ``joint`` (``"waist"`` or ``"tail"``)."""
    name = {"waist": "fig6a_waist_angle.csv", "tail": "fig6b_tail_angle.csv"}[joint]
    _, a = _load_csv(name)
    return Fig6Joint(phase_deg=a[:, 0], real_lizard=a[:, 1], paper_model=a[:, 2])


def sine_phase(phase_rad: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Least-squares fit y = A sin(phase + b) + c at one cycle per 2 pi.

    Args:
        phase_rad: Gait phase (rad), any number of cycles.
        y: Signal.

    Returns:
        Amplitude ``A`` (>= 0) and phase ``b`` wrapped to (-pi, pi] (rad).
    """
    amp, b, _ = sine_fit(phase_rad, y)
    return amp, b


def sine_fit(phase_rad: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """:func:`sine_phase`'s fit with the root-mean-square of what it leaves (y's units)."""
    basis = np.column_stack([np.sin(phase_rad), np.cos(phase_rad), np.ones_like(phase_rad)])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    s, c, _ = coef
    rms = float(np.sqrt(np.mean((basis @ coef - y) ** 2)))
    # A sin(p + b) = A cos b sin p + A sin b cos p
    return float(math.hypot(s, c)), wrap(math.atan2(c, s)), rms


def wrap(angle: float) -> float:
    """Wrap an angle to (-pi, pi] (rad)."""
    w = math.remainder(angle, 2 * math.pi)
    return math.pi if w == -math.pi else w


def fig6_phases() -> dict[str, dict[str, float]]:
    """Sine-fit phases (rad, figure origin) of the real lizard and the paper's model."""
    out: dict[str, dict[str, float]] = {}
    for joint in ("waist", "tail"):
        d = fig6(joint)
        p = np.radians(d.phase_deg)
        out[joint] = {
            "real_lizard": sine_phase(p, d.real_lizard)[1],
            "paper_model": sine_phase(p, d.paper_model)[1],
        }
    return out
