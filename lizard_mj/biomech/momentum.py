"""Angular momentum about the vertical through the centre of mass, and the moments that change it.

The paper's story is about yaw: the pelvis turns 20 deg sin(2 pi t / T), and the anterior body
and the tail undulate so that the ground has less to supply. The balance that decides it is

    dL_z/dt = sum over stance feet [M_z + ((r_toe - r_com) x F)_z]
              + M_head + ((r_root - r_com) x F_root)_z

where L_z is the whole animal's angular momentum about the vertical through its centre of
mass, F and M the ground's force and moment on a stance foot (about its toe), M_head the GRM
servo's moment at the head (zero in a ``weld`` stance; the paper's prescription in flight) and
F_root what the root slides would need (zero: nothing pushes the root). Gravity has no moment
about the vertical through the centre of mass, nor has the plane that holds the body up.

The balance is taken over each time step as MuJoCo integrates it: the acceleration is the
step's, (v_{k+1} - v_k) / h, the head servo's moment the one that acts over the step
(:meth:`~lizard_mj.biomech.sim.GaitSim.implicit_share`), and the feet's forces those that
``mj_inverse`` with ``mjENBL_INVDISCRETE`` solves for the same step.

:func:`yaw_balance` evaluates both sides from a run: the left from the kinematics alone (the
derivative of MuJoCo's subtree angular momentum along the recorded velocity and
acceleration), the right from the inverse dynamics' constraint forces. They are independent
computations, so their agreement is a check of the physics, not of the bookkeeping.
"""

from __future__ import annotations

import mujoco
import numpy as np

#: Step (s) of the central difference that differentiates L_z along (qvel, qacc).
DIFF_STEP = 1e-7


def _angmom(m: mujoco.MjModel, d: mujoco.MjData, root: int) -> tuple[float, np.ndarray]:
    """L_z about the subtree's centre of mass (kg m^2/s) and that centre (m), from qpos, qvel."""
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    mujoco.mj_comVel(m, d)
    mujoco.mj_subtreeVel(m, d)
    return float(d.subtree_angmom[root][2]), d.subtree_com[root].copy()


def yaw_balance(sim, run, steps: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Both sides of the yaw balance at the given steps of the inverted window.

    Args:
        sim: The :class:`~lizard_mj.biomech.sim.GaitSim` that made ``run``.
        run: A :class:`~lizard_mj.biomech.sim.GaitRun` with its inverse pass.
        steps: Indices into the inverted window (all when None).

    Returns:
        ``rate`` (dL_z/dt, N m), ``external`` (the moments' sum about the centre of mass,
        N m), and its parts ``ground_couple`` (sum of the feet's M_z), ``ground_force`` (the
        feet's forces about the centre of mass), ``head`` (the GRM servo) and ``root`` (the
        slides' force), each (n,).
    """
    m = sim.model
    d = mujoco.MjData(m)
    m_body_z = float(m.body_pos[sim.root][2])
    w = run.window
    idx = np.arange(w.stop - w.start) if steps is None else np.asarray(steps)
    out = {k: np.zeros(len(idx)) for k in
           ("rate", "external", "ground_couple", "ground_force", "head", "root")}  # fmt: skip
    q3 = sim.hinge_names.index("root_yaw")
    h = DIFF_STEP
    try:
        m.body_pos[sim.root][2] = run.plan.hip_height
        for n, r in enumerate(idx):
            k = w.start + r
            q, v, a = run.qpos[k], run.qvel[k], run.qacc[k]
            d.qpos[:], d.qvel[:] = q + h * v, v + h * a
            lp, _ = _angmom(m, d, sim.root)
            d.qpos[:], d.qvel[:] = q - h * v, v - h * a
            lm, _ = _angmom(m, d, sim.root)
            d.qpos[:], d.qvel[:] = q, v
            _, com = _angmom(m, d, sim.root)
            out["rate"][n] = (lp - lm) / (2 * h)
            couple = force = 0.0
            for i in range(2):
                arm = d.site_xpos[sim.toe_site[i]] - com
                force += float(np.cross(arm, run.grf[r, i])[2])
                couple += float(run.foot_moment[r, i, 2])
            out["ground_couple"][n] = couple
            out["ground_force"][n] = force
            out["head"][n] = float(run.grm[r]) * float(sim.grm_map[q3])
            f_root = np.zeros(3)
            for dof in sim.slide_dof:  # slide axes, world frame
                f_root += run.qfrc_inverse[r, dof] * d.xaxis[m.dof_jntid[dof]]
            out["root"][n] = float(np.cross(d.xanchor[m.dof_jntid[sim.slide_dof[0]]] - com,
                                            f_root)[2])  # fmt: skip
    finally:
        m.body_pos[sim.root][2] = m_body_z
    out["external"] = out["ground_couple"] + out["ground_force"] + out["head"] + out["root"]
    return out
