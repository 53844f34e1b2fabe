"""The paper's own equations of motion of the three-link model (appendix A1, Eqs 22-36).

An independent check of MuJoCo: given the links' absolute angles, rates and accelerations
and the ground reaction force, solve the Newton-Euler equations of the chain for the joint
torques and the ground reaction moment, exactly as appendix A1 sets them up:

* link i (1 anterior, 2 posterior, 3 tail) has its centre of mass at (x_i, y_i) and its
  absolute angle q_i; the links follow each other along their own axes (Eqs 22-23),
  x_i+1 - x_i = (l_i+1 cos q_i+1 + l_i cos q_i) / 2, and likewise for y;
* m_i a_i = F_ext,i + f_i - f_i-1 (Eqs 28-31), f_i the inner force of joint i on link i;
* I_i qdd_i = (joint torques) + (moments of the inner forces) + (on link 2: the moment of the
  GRF at the foot and M_z) (Eq 36).

The 13 unknowns per instant (three accelerations, two inner forces, two joint torques, M_z)
come from one linear solve. Eq 36 as printed has sign slips (e.g. D_y F_ext,x + D_x F_ext,y
for the moment p_x f_y - p_y f_x); the code uses the physically consistent signs.

Angles here follow appendix A1: q_i is the direction in which the chain runs from head to
tail, so a body heading +x has q_i = pi. :func:`torques_from_mujoco_angles` converts
MuJoCo's (yaw, waist, tail) to it.
"""

from __future__ import annotations

import numpy as np

from lizard_mj.three_link.model import Morphology


def solve_a1(
    morph: Morphology,
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    f_ext: np.ndarray,
    r_foot: np.ndarray,
) -> dict[str, np.ndarray]:
    """Joint torques, GRM and inner forces of the three-link chain (appendix A1).

    Args:
        morph: Link lengths, masses, widths (SI); inertias are homogeneous cylinders.
        q: Absolute link angles, (n, 3) (rad), appendix A1's convention (head-to-tail).
        qd: Their rates (rad/s).
        qdd: Their accelerations (rad/s^2).
        f_ext: Ground reaction force on link 2, (n, 2) (N).
        r_foot: Foot position relative to link 2's centre of mass, (n, 2) (m); any value
            where ``f_ext`` is zero.

    Returns:
        ``u`` (n, 2): joint torque of link i on link i+1 (N m); ``grm`` (n,): M_z (N m);
        ``f_inner`` (n, 2, 2): force of joint i on link i (N); ``acc`` (n, 3, 2): link COM
        accelerations (m/s^2).
    """
    q, qd, qdd = (np.atleast_2d(a) for a in (q, qd, qdd))
    n = q.shape[0]
    lengths = np.array(morph.lengths)
    masses = np.array(morph.masses)
    inertia = np.array(morph.cylinder_yaw_inertia())
    u = np.stack([np.cos(q), np.sin(q)], axis=-1)  # (n, 3, 2) link axis
    nrm = np.stack([-np.sin(q), np.cos(q)], axis=-1)  # its normal
    # d^2/dt^2 of (l/2) u(q) for each link
    udd = 0.5 * lengths[None, :, None] * (qdd[..., None] * nrm - (qd**2)[..., None] * u)

    # Unknowns: a1x a1y a2x a2y a3x a3y | f1x f1y f2x f2y | u1 u2 | Mz  (13)
    A = np.zeros((n, 13, 13))
    b = np.zeros((n, 13))
    row = 0

    def cross_coeff(r: np.ndarray) -> np.ndarray:  # r x f = r_x f_y - r_y f_x, as [.,.] on f
        return np.stack([-r[:, 1], r[:, 0]], axis=-1)

    # Newton, Eqs 28-31: m_i a_i - f_i + f_i-1 = F_ext,i
    for i in range(3):
        for k in range(2):
            A[:, row, 2 * i + k] = masses[i]
            if i < 2:
                A[:, row, 6 + 2 * i + k] = -1.0
            if i > 0:
                A[:, row, 6 + 2 * (i - 1) + k] = 1.0
            if i == 1:
                b[:, row] = f_ext[:, k]
            row += 1
    # Moments about each COM, Eq 36. Joint i lies at the tail end of link i (r = +l_i/2 u_i)
    # and at the head end of link i+1 (r = -l_i+1/2 u_i+1); the joint torque u_i acts +u_i on
    # link i+1 and -u_i on link i; the inner force is +f_i on link i and -f_i on link i+1:
    #   r_i+ x f_i - r_i- x f_i-1 - u_i + u_i-1 (+ M_z on link 2) = I_i qdd_i (- r_foot x F)
    for i in range(3):
        r_plus = 0.5 * lengths[i] * u[:, i]
        r_minus = -0.5 * lengths[i] * u[:, i]
        if i < 2:
            A[:, row, 6 + 2 * i : 8 + 2 * i] = cross_coeff(r_plus)
            A[:, row, 10 + i] = -1.0
        if i > 0:
            A[:, row, 6 + 2 * (i - 1) : 8 + 2 * (i - 1)] = -cross_coeff(r_minus)
            A[:, row, 10 + i - 1] = 1.0
        b[:, row] = inertia[i] * qdd[:, i]
        if i == 1:
            A[:, row, 12] = 1.0
            b[:, row] -= r_foot[:, 0] * f_ext[:, 1] - r_foot[:, 1] * f_ext[:, 0]
        row += 1
    # Joint constraints, Eqs 22-23 twice differentiated: a_i+1 - a_i = udd_i + udd_i+1
    for j in range(2):
        for k in range(2):
            A[:, row, 2 * (j + 1) + k] = 1.0
            A[:, row, 2 * j + k] = -1.0
            b[:, row] = udd[:, j, k] + udd[:, j + 1, k]
            row += 1
    sol = np.linalg.solve(A, b[..., None])[..., 0]
    return {
        "acc": sol[:, :6].reshape(n, 3, 2),
        "f_inner": sol[:, 6:10].reshape(n, 2, 2),
        "u": sol[:, 10:12],
        "grm": sol[:, 12],
    }


def torques_from_mujoco_angles(
    morph: Morphology,
    yaw: np.ndarray,
    joints: np.ndarray,
    yaw_d: np.ndarray,
    joints_d: np.ndarray,
    yaw_dd: np.ndarray,
    joints_dd: np.ndarray,
    f_ext: np.ndarray,
    r_foot: np.ndarray,
) -> dict[str, np.ndarray]:
    """Appendix A1 on MuJoCo's coordinates: returns MuJoCo-signed waist/tail torques and GRM.

    Args:
        morph: Morphology.
        yaw: Posterior body yaw (rad), (n,).
        joints: (waist, tail) angles (rad), (n, 2).
        yaw_d: Yaw rate (rad/s).
        joints_d: Joint rates (rad/s).
        yaw_dd: Yaw acceleration (rad/s^2).
        joints_dd: Joint accelerations (rad/s^2).
        f_ext: GRF on the posterior body, (n, 2) (N).
        r_foot: Foot position relative to the posterior body's COM, (n, 2) (m).

    Returns:
        ``waist_torque`` and ``tail_torque`` (N m, MuJoCo's sign: on the anterior body / the
        tail, counter-clockwise), and ``grm`` (N m).
    """
    q = np.pi + np.column_stack([yaw + joints[:, 0], yaw, yaw + joints[:, 1]])
    qd = np.column_stack([yaw_d + joints_d[:, 0], yaw_d, yaw_d + joints_d[:, 1]])
    qdd = np.column_stack([yaw_dd + joints_dd[:, 0], yaw_dd, yaw_dd + joints_dd[:, 1]])
    out = solve_a1(morph, q, qd, qdd, f_ext, r_foot)
    # u_1 acts on link 2 (posterior) from link 1: the torque on the anterior body is -u_1.
    return {"waist_torque": -out["u"][:, 0], "tail_torque": out["u"][:, 1], "grm": out["grm"]}


def on_mujoco_run(sim, x: np.ndarray) -> tuple:
    """Run ``sim`` at ``x`` and re-derive its torques and GRM with appendix A1.

    The recorded trajectory is read at each step's midpoint (mean of the states at its ends,
    acceleration = velocity change / dt) and fed to :func:`torques_from_mujoco_angles`.

    Args:
        sim: A :class:`lizard_mj.three_link.sim.ThreeLinkSim`.
        x: Design vector ``[a1, b1, a2, b2]`` (rad).

    Returns:
        ``(ev, a1)``: the project's :class:`~lizard_mj.three_link.sim.Evaluation` of the run,
        and the appendix A1 series (``waist_torque``, ``tail_torque``, ``grm``, N m) over
        the whole run; ``sim.window`` selects the measured period.
    """
    x = np.asarray(x, dtype=float)
    state, sens, warnings = sim.rollout(x[None])
    ev = sim._measure(x, state[0], sens[0], warnings)  # what the project reports
    qm, vm, am = sim.midpoints(x, state[0])
    foot_x, foot_y = sim._foot_positions(sens[0])
    # The posterior body's origin is its centre of mass and sits on the root slides.
    r = np.nan_to_num(np.column_stack([foot_x - qm[:, 0], foot_y - qm[:, 1]]))
    f = np.column_stack([sim.fx, sim.fy])
    a1 = torques_from_mujoco_angles(
        sim.morph, qm[:, 2], qm[:, 3:5], vm[:, 2], vm[:, 3:5], am[:, 2], am[:, 3:5], f, r
    )
    return ev, a1


def compare_with_mujoco(sim, x: np.ndarray) -> dict[str, float]:
    """Largest difference between appendix A1 and MuJoCo over the measured period.

    Args:
        sim: A :class:`lizard_mj.three_link.sim.ThreeLinkSim`.
        x: Design vector ``[a1, b1, a2, b2]`` (rad).

    Returns:
        Relative to the peak of MuJoCo's value, for ``waist_torque``, ``tail_torque`` and
        ``grm`` (see :func:`on_mujoco_run`).
    """
    ev, a1 = on_mujoco_run(sim, x)
    w = sim.window
    return {
        name: float(np.max(np.abs(a1[name][w] - ev.series[name])) / np.max(np.abs(ev.series[name])))
        for name in ("waist_torque", "tail_torque", "grm")
    }
