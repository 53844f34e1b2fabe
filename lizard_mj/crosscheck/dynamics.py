"""MuJoCo's equations of motion in the authors' coordinates, and their torque rules on them.

:func:`dynamics_in_their_coordinates` gives MuJoCo's joint-space inertia, bias and gravity in
their coordinates (through :func:`~.compare.their_to_ours` and its derivatives,
:func:`map_jacobian` and :func:`map_curvature`); :func:`flight_torques` applies their flight
rule (the three virtual joints carry no force; their accelerations are solved for, not taken
from the trajectory) and :func:`stance_torques` their stance rule with the stance foot's
:func:`contact_jacobian`. A model with spin carriers (:mod:`.slips`) is handled throughout.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from lizard_mj.crosscheck.compare import HEADING, SPIN_BODY, spin_ankles, their_to_ours


def map_jacobian(model: mujoco.MjModel, q_theirs: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """``d q_ours / d q_theirs`` at one posture (33, 33), by central differences."""
    q = np.asarray(q_theirs, dtype=float)
    n = q.size
    P = np.repeat(q[None], 2 * n, axis=0)
    P[np.arange(n), np.arange(n)] += h
    P[n + np.arange(n), np.arange(n)] -= h
    Q = their_to_ours(model, P)
    d = Q[:n] - Q[n:]
    # The ankle angles are found with atan2: keep a jump of 2 pi out of the difference.
    d = (d + math.pi) % (2 * math.pi) - math.pi
    return (d / (2 * h)).T


def map_curvature(model: mujoco.MjModel, q_theirs: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The second-order term of the map along a rate v: ``d/dt(Jm) v`` (33,), by differences."""
    q = np.asarray(q_theirs, dtype=float)
    v = np.asarray(v, dtype=float)
    scale = float(np.abs(v).max())
    if scale == 0.0:
        return np.zeros(model.nv)
    h = 1e-4 / scale
    Q = their_to_ours(model, np.stack([q + h * v, q, q - h * v]))
    d1 = (Q[0] - Q[1] + math.pi) % (2 * math.pi) - math.pi
    d2 = (Q[2] - Q[1] + math.pi) % (2 * math.pi) - math.pi
    return (d1 + d2) / h**2


def dynamics_in_their_coordinates(
    model: mujoco.MjModel, q: np.ndarray, dq: np.ndarray, data: mujoco.MjData | None = None
) -> dict:
    """MuJoCo's equations of motion written in their coordinates at one state.

    Returns:
        ``A`` (33, 33) joint-space inertia, ``bias`` (33,) Coriolis, centrifugal and gravity
        forces (their b + g), ``gravity`` (33,) the gravity part alone (their g), ``Jm`` the
        map's Jacobian, ``qpos``/``qvel`` ours.
    """
    d = mujoco.MjData(model) if data is None else data
    Jm = map_jacobian(model, q)
    c = map_curvature(model, q, dq)
    d.qpos[:] = their_to_ours(model, q)[0]
    d.qvel[:] = 0.0
    mujoco.mj_forward(model, d)
    gravity = Jm.T @ d.qfrc_bias
    d.qvel[:] = Jm @ dq
    mujoco.mj_forward(model, d)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, d, M)
    b = d.qfrc_bias.copy()
    jr, jrd = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    for limb, side in spin_ankles(model):
        # the real foot's token spin inertia eps 1 (isotropic), taken out of M and of the
        # bias, eps J_r^T (Jdot_r v) (its omega x I omega is zero)
        foot = model.body(f"{limb}_{side}_foot").id
        eps = model.body_inertia[foot][0]
        mujoco.mj_jacBody(model, d, None, jr, foot)
        mujoco.mj_jacDot(model, d, None, jrd, d.xpos[foot], foot)
        M -= eps * jr.T @ jr
        b -= eps * jr.T @ (jrd @ d.qvel)
    A = Jm.T @ M @ Jm
    bias = Jm.T @ (b + M @ c)
    return {
        "A": A,
        "bias": bias,
        "gravity": gravity,
        "Jm": Jm,
        "curv": c,
        "qpos": d.qpos.copy(),
        "qvel": d.qvel.copy(),
    }


def flight_torques(dyn: dict, d2q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Their flight rule on MuJoCo's dynamics: virtual joints free, the rest as given.

    Returns:
        (torques (33,), the virtual joints' solved accelerations (3,)).
    """
    A, bias = dyn["A"], dyn["bias"]
    acc = np.asarray(d2q, dtype=float).copy()
    acc[:3] = np.linalg.solve(A[:3, :3], -(bias[:3] + A[:3, 3:] @ acc[3:]))
    return A @ acc + bias, acc[:3]


def contact_jacobian(
    model: mujoco.MjModel, dyn: dict, side: str, data: mujoco.MjData | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The stance foot's Jacobian and its J-dot q-dot term, at the state of ``dyn``.

    The Jacobian (6 x 33) maps their joint rates to the toe's velocity and the foot's angular
    velocity, in their frame; the term (6,) is its rate times their joint rates.
    """
    d = mujoco.MjData(model) if data is None else data
    d.qpos[:] = dyn["qpos"]
    d.qvel[:] = dyn["qvel"]
    mujoco.mj_forward(model, d)
    site = model.site(f"hind_{side}_toe").id
    body = model.body(f"hind_{side}_foot").id
    jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, d, jp, jr, site)
    jpd, jrd = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    mujoco.mj_jacDot(model, d, jpd, jrd, d.site_xpos[site], body)
    if ("hind", side) in spin_ankles(model):  # the foot's turning is its carrier's
        spin = model.body(SPIN_BODY.format(limb="hind", side=side)).id
        mujoco.mj_jacBody(model, d, None, jr, spin)
        mujoco.mj_jacDot(model, d, None, jrd, d.xpos[spin], spin)
    J = np.vstack([HEADING @ jp, HEADING @ jr])
    Jd = np.vstack([HEADING @ jpd, HEADING @ jrd])
    Jt = J @ dyn["Jm"]
    jdqd = Jd @ d.qvel + J @ dyn["curv"]
    return Jt, jdqd


def stance_torques(
    dyn: dict, d2q: np.ndarray, Jc: np.ndarray, jdqd: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Their stance rule (ConDynEquAndVirJForHind.m, Eqs 11-20) on MuJoCo's dynamics.

    Operational-space projection with the foot's 6-row Jacobian: with Lambda = (J A^-1
    J^T)^-1, P = J^T Lambda J A^-1, mu = Lambda (J A^-1 b - Jdot qdot), p = Lambda J A^-1 g,
    H = -J^T (mu + p): the virtual joints' accelerations solve the first three rows of
    (I - P)^-1 (A qddot + b + g + H) = 0, then tau = (I - P)^-1 (A qddot + b + g + H) and the
    reaction f = Lambda J A^-1 tau - mu - p. (I - P) has rank 27: their Octave/MATLAB
    backslash returns one of its solutions; numpy's least squares here returns another.

    Args:
        dyn: :func:`dynamics_in_their_coordinates` at the step.
        d2q: Their joint accelerations (the virtual joints' are replaced).
        Jc: Contact Jacobian, :func:`contact_jacobian`.
        jdqd: Its J-dot q-dot term.

    Returns:
        (torques (33,), reaction (6,), singular values of I - P, largest first).
    """
    A, bg, gravity = dyn["A"], dyn["bias"], dyn["gravity"]
    b = bg - gravity
    Ainv = np.linalg.inv(A)
    Lam = np.linalg.inv(Jc @ Ainv @ Jc.T)
    mu = Lam @ (Jc @ Ainv @ b - jdqd)
    pg = Lam @ Jc @ Ainv @ gravity
    H = -Jc.T @ (mu + pg)
    IP = np.eye(33) - Jc.T @ Lam @ Jc @ Ainv
    V = np.linalg.lstsq(IP, A, rcond=None)[0]
    bgh = np.linalg.lstsq(IP, b + gravity + H, rcond=None)[0]
    acc = np.asarray(d2q, dtype=float).copy()
    acc[:3] = np.linalg.solve(V[:3, :3], -(bgh[:3] + V[:3, 3:] @ acc[3:]))
    tau = np.linalg.lstsq(IP, A @ acc + b + gravity + H, rcond=None)[0]
    f = Lam @ Jc @ Ainv @ tau - mu - pg
    return tau, f, np.linalg.svd(IP, compute_uv=False)
