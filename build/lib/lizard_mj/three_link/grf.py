"""Ground reaction forces of the three-link model (paper section 2C, Fig 4).

Each foot's stance lasts ``duty`` (20 %) of a stride. Over a stance of duration Ts, with
tau the time from mid-stance (-Ts/2 <= tau <= Ts/2):

* fore-aft force  GRFx = Fx * sin(2 pi tau / Ts)   (a full sine: braking, then propulsion),
* lateral force   GRFy = Fy * cos(pi tau / Ts)     (a half cosine, always toward the midline),

with Fx = 0.03 N and Fy = 0.02 N, which is what the authors' Fig 4 data hold
(``../shared/reference/fig4*.csv``, checked in ``tests/test_three_link.py``). Left and
right stances are half a stride apart.

Timing against the pelvis yaw q2 = A sin(2 pi t / Tp): the paper's text (section 2B) says
that while the right leg is in stance the posterior body must rotate clockwise to bring the
swinging left leg a stride forward. With +z up, +y to the left and angles counter-clockwise,
the left foot's stance is therefore centred where q2 rises fastest (t = 0 mod Tp) and the
right foot's at t = Tp/2. Fig 4's own time axis starts at a right mid-stance; its origin is
not the pelvis sine's, so only its shape and duty are taken from it. ``first_stance`` flips
the timing for a sensitivity check.
"""

from __future__ import annotations

import numpy as np

LEFT, RIGHT = 1, -1


def stance(
    t: np.ndarray, period: float, duty: float, first_stance: str = "left"
) -> tuple[np.ndarray, np.ndarray]:
    """Which foot is on the ground at each time, and how far into its stance.

    Args:
        t: Times (s).
        period: Stride period Tp (s).
        duty: Stance share of a stride for one foot (0 < duty <= 0.5).
        first_stance: ``"left"`` or ``"right"``: the foot in mid-stance at t = 0.

    Returns:
        ``side`` (+1 left, -1 right, 0 flight) and ``tau``, the time from mid-stance (s),
        for each entry of ``t``.
    """
    t = np.asarray(t, dtype=float)
    first = LEFT if first_stance == "left" else RIGHT
    ts = duty * period
    side = np.zeros(t.shape, dtype=int)
    tau = np.zeros(t.shape)
    for foot, centre in ((first, 0.0), (-first, 0.5 * period)):
        d = np.mod(t - centre + 0.5 * period, period) - 0.5 * period
        on = np.abs(d) < 0.5 * ts
        side[on] = foot
        tau[on] = d[on]
    return side, tau


def grf(
    t: np.ndarray,
    period: float,
    duty: float = 0.2,
    fx_peak: float = 0.03,
    fy_peak: float = 0.02,
    first_stance: str = "left",
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Horizontal ground reaction force on the posterior body (N, world frame).

    Args:
        t: Times (s).
        period: Stride period Tp (s).
        duty: Stance share of a stride per foot.
        fx_peak: Peak fore-aft force Fx (N).
        fy_peak: Peak lateral force Fy (N).
        first_stance: Foot in mid-stance at t = 0 (``"left"`` or ``"right"``).

    Returns:
        ``fx``, ``fy`` (N), ``side`` (+1 left, -1 right, 0 flight) and ``tau`` (s).
    """
    side, tau = stance(t, period, duty, first_stance)
    ts = duty * period
    on = side != 0
    fx = np.where(on, fx_peak * np.sin(2 * np.pi * tau / ts), 0.0)
    # Toward the midline: the left foot (at +y) pushes the body toward -y, the right toward +y.
    fy = np.where(on, -side * fy_peak * np.cos(np.pi * tau / ts), 0.0)
    return fx, fy, side, tau
