"""The waist and tail motion of an episode as sines against the pelvis yaw, and its S-shape.

The pelvis yaw of the tasks is 20 deg sin(2 pi t / T) (Table 3), so a joint angle fitted as
A sin(2 pi t / T + b) + c has its phase ``b`` relative to the pelvis sine, as the gait's
``waist_phase`` and ``tail_phase`` (Table 4) are. The S-shape is the three-link model's
(:func:`lizard_mj.three_link.study.s_shape_fraction`): the anterior body and the tail on
opposite sides of the pelvis axis. The 33-DOF chain runs anterior -> posterior (``waist``) ->
tail (``tail``), so the anterior body's angle relative to the pelvis is -waist and the body is
an S when waist and tail have opposite signs (a geometric test on the simulated bodies agrees
at every step of the ``optimum`` sines). :func:`three_link_as_chain` maps the three-link
model's angles (anterior body and tail relative to the pelvis) onto this chain.
"""

from __future__ import annotations

import math

import numpy as np

from lizard_mj import reference
from lizard_mj.biomech.gait import GaitParams

JOINTS = ("waist", "tail")


def fit(t: np.ndarray, angles: dict[str, np.ndarray], period: float) -> dict:
    """Sine fits of the waist and tail angles (rad) at time ``t`` (s), one cycle a ``period``.

    Returns:
        ``{joint}_amplitude_deg``, ``{joint}_phase_rad`` (against the pelvis sine, wrapped to
        (-pi, pi]) and ``{joint}_fit_rms_deg`` (what the sine leaves) for each joint, and
        ``s_shape_fraction``: share of the samples with waist and tail of opposite signs.
    """
    phase = 2 * math.pi * np.asarray(t) / period
    out: dict[str, float] = {}
    for j in JOINTS:
        y = np.asarray(angles[j], dtype=float)
        amp, b, rms = reference.sine_fit(phase, y)
        out[f"{j}_amplitude_deg"] = math.degrees(amp)
        out[f"{j}_phase_rad"] = b
        out[f"{j}_fit_rms_deg"] = math.degrees(rms)
    w, tl = np.asarray(angles["waist"]), np.asarray(angles["tail"])
    out["s_shape_fraction"] = float(np.mean(w * tl < 0))
    return out


def of_gait(p: GaitParams, period: float, samples: int = 600) -> dict:
    """:func:`fit` of a gait's own waist and tail sines (Table 4 parameters) over one period."""
    t = np.arange(samples) * period / samples
    w = 2 * math.pi / period
    angles = {
        "waist": p.waist_amplitude * np.sin(w * t + p.waist_phase),
        "tail": p.tail_amplitude * np.sin(w * t + p.tail_phase),
    }
    return fit(t, angles, period)


def three_link_as_chain(theory: dict) -> dict:
    """A three-link optimum's record (``theory.json``) in this chain's angles.

    Its waist angle is the anterior body's relative to the pelvis, -waist here: phase + pi.
    """
    waist = theory.get("waist_phase_actual_rad", theory["waist_phase_rad"])
    tail = theory.get("tail_phase_actual_rad", theory["tail_phase_rad"])
    return {
        "waist_amplitude_deg": theory["waist_amplitude_deg"],
        "waist_phase_rad": reference.wrap(waist + math.pi),
        "tail_amplitude_deg": theory["tail_amplitude_deg"],
        "tail_phase_rad": reference.wrap(tail),
        "s_shape_fraction": theory["s_shape_fraction"],
    }


def phase_gap(a: float, b: float) -> float:
    """|a - b| wrapped to [0, pi] (rad): how far apart two phases are."""
    return abs(reference.wrap(a - b))
