"""The inertias the lizard's servos drive, from which their PD gains come (mjcf/README.md).

Each is read off a compiled model at its ``home`` keyframe: the joint-space diagonal a servo
turns while the others hold (:func:`servo_inertia`), the whole animal about a pinned toe
(:func:`stance_inertia`) and about a welded foot's joint axes (:func:`weld_stance_inertia`).
"""

from __future__ import annotations

import mujoco
import numpy as np


def servo_inertia(model: mujoco.MjModel, qpos: np.ndarray | None = None) -> np.ndarray:
    """Inertia (kg m^2) each actuated joint drives, in actuator order.

    The diagonal M_ii of MuJoCo's joint-space inertia at ``qpos`` (the ``home`` keyframe by
    default): the inertia joint i turns while the other servos hold their joints. (The
    smallest inertia a joint can meet, 1 / (M^-1)_ii with every other joint free, gave servos
    too soft to hold the light feet against the leg's swing: the swing ankles drifted 20 deg
    within a stride.)
    """
    d = mujoco.MjData(model)
    if qpos is None:
        mujoco.mj_resetDataKeyframe(model, d, model.key("home").id)
    else:
        d.qpos[:] = qpos
    mujoco.mj_forward(model, d)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, d, M)
    diag = np.diag(M)
    return np.array([diag[model.jnt_dofadr[model.actuator_trnid[a, 0]]] for a in range(model.nu)])


def stance_inertia(model: mujoco.MjModel) -> np.ndarray:
    """Extra inertia (kg m^2) a hind-leg joint drives in stance, in actuator order.

    With the toe pinned, a hind-leg joint turns the whole animal about the toe: the total mass
    at the distance r of the toe from the joint's axis, m_total r^2, at the ``home`` pose.
    Zero for the other joints (they never bear the body) and for the hind ankle y, which is
    passive in stance.
    """
    d = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, d, model.key("home").id)
    mujoco.mj_forward(model, d)
    total = float(model.body_subtreemass[model.body("anterior").id])
    out = np.zeros(model.nu)
    for a in range(model.nu):
        j = model.actuator_trnid[a, 0]
        name = model.joint(j).name
        if not name.startswith("hind_") or name.endswith("ankle_y"):
            continue  # the stance ankle y is passive (lizard_mj.biomech.sim)
        side = name.split("_")[1]
        r = d.site_xpos[model.site(f"hind_{side}_toe").id] - d.xanchor[j]
        axis = d.xaxis[j]
        out[a] = total * float(np.sum(np.cross(axis, r) ** 2))
    return out


def weld_stance_inertia(model: mujoco.MjModel, ankle_y: bool = False) -> np.ndarray:
    """Inertia (kg m^2) a hind-leg servo drives with its foot welded, actuator order.

    With the foot held in heading and roll (the ``weld`` stance), a stance leg's joints turn
    the whole animal about their axes: its inertia about the axis line through the joint,
    sum over bodies of ``a^T I_b a + m_b |(c_b - p) x a|^2``, at the ``home`` pose. These
    joints carry the ground's moment (the GRM) to the body; with their swing gains (the
    ankle's: a foot's inertia, 1e-9 kg m^2) they would give way by tens of degrees. Zero for
    the ankle y (passive in stance) unless ``ankle_y`` (the free trunk's driven stance
    ankle), and every actuator off the hind legs.
    """
    d = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, d, model.key("home").id)
    mujoco.mj_forward(model, d)
    bodies = [b for b in range(1, model.nbody) if model.body_mocapid[b] < 0]
    out = np.zeros(model.nu)
    for a in range(model.nu):
        if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
            continue
        j = model.actuator_trnid[a, 0]
        name = model.joint(j).name
        if not name.startswith("hind_") or (name.endswith("ankle_y") and not ankle_y):
            continue
        axis, p = d.xaxis[j], d.xanchor[j]
        total = 0.0
        for b in bodies:
            R = d.ximat[b].reshape(3, 3)
            i_axis = float(axis @ R @ np.diag(model.body_inertia[b]) @ R.T @ axis)
            arm = np.cross(d.xipos[b] - p, axis)
            total += i_axis + float(model.body_mass[b]) * float(arm @ arm)
        out[a] = total
    return out
