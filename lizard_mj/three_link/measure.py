"""What one rollout of the three-link model measures: torques, GRM, tracking, periodicity."""

from __future__ import annotations

import math

import numpy as np

from lizard_mj.errors import LizardInputError
from lizard_mj.three_link.config import Evaluation

# Sensor layout of mjcf/three_link.xml.
S_TW, S_TT, S_TY, S_PX, S_PY, S_YAW, S_W, S_T = 0, 1, 2, 3, 4, 6, 7, 8
#: A servo this far off its target (rad) means the run is not the motion asked for.
MAX_TRACKING_ERROR = math.radians(30.0)


def foot_positions(sim, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World position of the stance foot at every step (NaN in flight).

    The foot lands ``foot_distance`` from the posterior body's COM at ``+-foot_angle``
    from its heading and stays there (no slip) until it lifts.
    """
    c = sim.cfg
    k = np.arange(sim.nstep)
    ts = c.duty * c.period
    k_td = np.clip(k - np.rint((sim.tau + 0.5 * ts) / sim.dt).astype(int), 0, None)
    ang = s[k_td, S_YAW] + sim.side * c.foot_angle
    fxw = s[k_td, S_PX] + c.foot_distance * np.cos(ang)
    fyw = s[k_td, S_PY] + c.foot_distance * np.sin(ang)
    off = sim.side == 0
    fxw[off] = np.nan
    fyw[off] = np.nan
    return fxw, fyw


def measure(
    sim, x: np.ndarray, state: np.ndarray, s: np.ndarray, warnings: dict[str, int]
) -> Evaluation:
    """The :class:`Evaluation` of one rollout of ``sim`` (a ``ThreeLinkSim``) at ``x``.

    From the rollout's state and sensor rows: the step-average waist, tail and yaw torques, the
    GRF's moment about the pelvis and the GRM, the cost (the integral of Tbw^2 + Tbt^2 per
    measured period), the servos' tracking and the torques' periodicity; raises when the
    servos lost the motion.
    """
    w = sim.window
    dt = sim.dt
    tw, tt, ty = sim.step_average_torques(x, state, s).T
    foot_x, foot_y = foot_positions(sim, s)
    on = sim.side != 0
    m_grf = np.zeros(sim.nstep)
    m_grf[on] = (foot_x[on] - s[on, S_PX]) * sim.fy[on] - (foot_y[on] - s[on, S_PY]) * sim.fx[on]
    grm = ty - m_grf
    nper = sim.cfg.measure_periods
    cost = float(np.sum(tw[w] ** 2 + tt[w] ** 2) * dt / nper)

    q_des, _ = sim._desired_on_grid(x, "start")
    q_act = s[:, [S_YAW, S_W, S_T]]
    err = q_act[w] - q_des[w]
    tracking = np.sqrt(np.mean(err**2, axis=0))
    worst = float(np.max(np.abs(q_act - q_des)))
    if worst > MAX_TRACKING_ERROR:
        raise LizardInputError(
            f"the servos lost track of the motion by {math.degrees(worst):.1f} deg: the "
            f"integration is unstable at timestep {dt:g} s with the {sim.integrator} "
            "integrator, or the motion is out of reach; use a smaller `timestep`"
        )

    n = sim.n_period
    if w.start >= n:
        prev = slice(w.start - n, w.stop - n)
        torques = np.stack([tw, tt])
        scale = max(float(np.max(np.abs(torques[:, w]))), 1e-300)
        periodicity = float(np.max(np.abs(torques[:, w] - torques[:, prev])) / scale)
    else:
        periodicity = float("nan")

    series = {
        "waist_torque": tw[w],
        "tail_torque": tt[w],
        "yaw_torque": ty[w],
        "grm": grm[w],
        "grf_moment": m_grf[w],
        "fx": sim.fx[w],
        "fy": sim.fy[w],
        "side": sim.side[w],
        "yaw": q_act[w, 0],
        "waist": q_act[w, 1],
        "tail": q_act[w, 2],
        "yaw_desired": q_des[w, 0],
        "waist_desired": q_des[w, 1],
        "tail_desired": q_des[w, 2],
        "pelvis_x": s[w, S_PX],
        "pelvis_y": s[w, S_PY],
        "foot_x": foot_x[w],
        "foot_y": foot_y[w],
    }
    return Evaluation(
        x=np.array(x),
        cost=cost,
        grm_peak=float(np.max(np.abs(grm[w]))),
        periodicity=periodicity,
        tracking_rms=tracking,
        t=sim.t[w],
        series=series,
        warnings=dict(warnings),
    )
