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
    d = mujoco.MjData(m)  # the body plane's height does not matter: only x, y arms enter
    w = run.window
    idx = np.arange(w.stop - w.start) if steps is None else np.asarray(steps)
    out = {
        k: np.zeros(len(idx))
        for k in ("rate", "external", "ground_couple", "ground_force", "head", "root")
    }
    q3 = sim.layout.hinge_names.index("root_yaw")
    h = DIFF_STEP
    for n, r in enumerate(idx):
        k = w.start + r
        q, v, a = run.qpos[k], run.qvel[k], run.qacc[k]
        d.qpos[:], d.qvel[:] = q + h * v, v + h * a
        lp, _ = _angmom(m, d, sim.layout.root)
        d.qpos[:], d.qvel[:] = q - h * v, v - h * a
        lm, _ = _angmom(m, d, sim.layout.root)
        d.qpos[:], d.qvel[:] = q, v
        _, com = _angmom(m, d, sim.layout.root)
        out["rate"][n] = (lp - lm) / (2 * h)
        couple = force = 0.0
        for i in range(2):
            arm = d.site_xpos[sim.layout.toe_site[i]] - com
            force += float(np.cross(arm, run.grf[r, i])[2])
            couple += float(run.foot_moment[r, i, 2])
        out["ground_couple"][n] = couple
        out["ground_force"][n] = force
        out["head"][n] = float(run.grm[r]) * float(sim.layout.grm_map[q3])
        f_root = np.zeros(3)
        for dof in sim.layout.slide_dof:  # slide axes, world frame
            f_root += run.qfrc_inverse[r, dof] * d.xaxis[m.dof_jntid[dof]]
        out["root"][n] = float(
            np.cross(d.xanchor[m.dof_jntid[sim.layout.slide_dof[0]]] - com, f_root)[2]
        )
    out["external"] = out["ground_couple"] + out["ground_force"] + out["head"] + out["root"]
    return out


#: Segments of the yaw budget: name -> bodies (the fore legs together: they are held still).
SEGMENTS = {
    "anterior_body": ("anterior",),
    "pelvis": ("posterior",),
    "tail": ("tail",),
    "hind_left_leg": ("hind_left_femur", "hind_left_tibia", "hind_left_foot"),
    "hind_right_leg": ("hind_right_femur", "hind_right_tibia", "hind_right_foot"),
    "fore_legs": tuple(
        f"fore_{s}_{p}" for s in ("left", "right") for p in ("femur", "tibia", "foot")
    ),
}


def segment_angmom(model: mujoco.MjModel, data: mujoco.MjData, root: int) -> dict[str, float]:
    """Each segment's angular momentum about the vertical through the centre of mass.

    In kg m^2/s, from ``data``'s current qpos and qvel (its kinematics are recomputed), about
    the whole animal's centre of mass. Per body: I_b omega_b (about its own centre of mass)
    + m_b (c_b - c) x v_b, z components.
    """
    total, com = _angmom(model, data, root)
    vel = np.zeros(6)
    out = {}
    for name, bodies in SEGMENTS.items():
        lz = 0.0
        for b in bodies:
            bid = model.body(b).id
            # Velocity at the body's centre of mass, world frame: (omega, v).
            mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, bid, vel, 0)
            R = data.ximat[bid].reshape(3, 3)
            spin = R @ (model.body_inertia[bid] * (R.T @ vel[:3]))
            arm = data.xipos[bid] - com
            lz += float(spin[2] + model.body_mass[bid] * (arm[0] * vel[4] - arm[1] * vel[3]))
        out[name] = lz
    out["total"] = total
    return out


def yaw_budget(sim, run, every: int = 5) -> dict:
    """Where the yaw goes over the measured period (beyond the paper).

    Each segment's angular momentum about the vertical through the centre of mass, and the
    moments from outside that change the sum.

    Returns:
        ``steps`` (indices into the measured window, every ``every``-th), ``t_s`` and
        ``L_z``: per segment and for the ``total`` (kg m^2/s) at those steps;
        ``external_Nm``; ``summary``: each segment's amplitude (half its peak-to-peak) and
        the total's, ``total_over_sum`` (how much of the segments' summed amplitude the total
        keeps: 0 when they cancel, 1 when they turn together), the peaks of the ground's
        moment about the centre of mass and of the head servo's, and
        ``closure_max_rel_err`` (the rate of change of the summed momenta against the
        external moments, :func:`yaw_balance`, over their peak).
    """
    m = sim.model
    d = mujoco.MjData(m)
    w = run.window
    idx = np.arange(0, w.stop - w.start, every)
    series: dict[str, list[float]] = {k: [] for k in (*SEGMENTS, "total")}
    for r in idx:
        d.qpos[:], d.qvel[:] = run.qpos[w.start + r], run.qvel[w.start + r]
        for k, v in segment_angmom(m, d, sim.layout.root).items():
            series[k].append(v)
    arr = {k: np.array(v) for k, v in series.items()}
    bal = yaw_balance(sim, run, idx)
    amp = {k: float(np.ptp(v) / 2) for k, v in arr.items()}
    seg_sum = sum(amp[k] for k in SEGMENTS)
    err = np.abs(bal["rate"] - bal["external"]).max() / max(np.abs(bal["external"]).max(), 1e-300)
    summary = {
        "L_z_amplitude_kg_m2_s": amp,
        "total_over_sum": amp["total"] / seg_sum if seg_sum > 0 else float("nan"),
        "ground_moment_about_com_peak_Nm": float(
            np.abs(bal["ground_couple"] + bal["ground_force"]).max()
        ),
        "ground_couple_peak_Nm": float(np.abs(bal["ground_couple"]).max()),
        "head_moment_peak_Nm": float(np.abs(bal["head"]).max()),
        "closure_max_rel_err": float(err),
        "sum_matches_total_max_abs": float(
            np.abs(sum(arr[k] for k in SEGMENTS) - arr["total"]).max()
        ),
    }
    return {
        "steps": idx,
        "t_s": run.t[w][idx],
        "L_z": arr,
        "external_Nm": bal["external"],
        "summary": summary,
    }
