"""What the rail and the ground supply to a gait: the trunk's residual wrench, the feet's loads.

The paper's trunk rides on virtual slides (section 3: x, y and yaw free, height, roll and
pitch held), and its welded stance foot may pull on the ground. :func:`residuals` measures
what the slides apply: ``mj_inverse`` on the same motion in the model with the three held DOFs
added (:data:`~lizard_mj.biomech.model.TRUNK_HELD`, held still), whose generalized forces
there are the slides' vertical force and roll and pitch moments; they are reported about the
centre of mass, in the heading frame, beside the residual thresholds of Hicks et al. 2015
(J Biomech Eng 137:020905). :func:`ground` asks whether any ground could supply each stance
foot's force and moment: pulling, the friction the force needs, the twist a contact patch can
resist, and the feet's vertical impulse against the body's weight.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from lizard_mj.biomech.model import SIDES, TRUNK_HELD, make_spec
from lizard_mj.mjutil import compile_spec

#: Hicks et al. 2015 (J Biomech Eng 137:020905, Table 2): a simulation's peak residual force
#: within 5 % of the peak net external force, its RMS residual moment within 1 % of the centre
#: of mass height times that force.
HICKS_FORCE_SHARE = 0.05
HICKS_MOMENT_SHARE = 0.01
HICKS_SOURCE = "Hicks, Uchida, Seth, Rajagopal & Delp 2015, J Biomech Eng 137:020905"
#: The friction coefficient at which a foot's twist capacity is stated (dimensionless).
PATCH_MU = 1.0


def body_weight(sim) -> float:
    """The animal's weight m g (N), BW: a simulator's morphology under its model's gravity."""
    return sim.morph.total_mass * float(-sim.model.opt.gravity[2])


def rail_model(sim) -> mujoco.MjModel:
    """The simulator's model with the held DOFs added (``trunk="free"``), set up as ``sim``'s.

    Same morphology, GRM place, step, integrator, flags, stance time constants, root height
    and constraint weights (``body_invweight0``); contacts and residual servos off.
    """
    m = sim.model
    mr = compile_spec(make_spec(sim.morph, grm_at=sim.grm_at, trunk="free"))
    mr.opt.timestep = m.opt.timestep
    mr.opt.integrator = m.opt.integrator
    mr.opt.enableflags = m.opt.enableflags
    mr.opt.disableflags = m.opt.disableflags | int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    mr.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
    mr.eq_solref[:] = m.eq_solref
    mr.eq_solimp[:] = m.eq_solimp
    mr.body_pos[:] = m.body_pos
    mr.body_invweight0[:] = m.body_invweight0
    mr.actuator_gainprm[m.nu :] = 0.0  # no residual servo: the held DOFs are held still
    mr.actuator_biasprm[m.nu :] = 0.0
    return mr


def _state_map(m: mujoco.MjModel, mr: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """Where each qpos and DOF of ``m`` sits in ``mr`` (joints by name)."""
    qmap, vmap = np.zeros(m.nq, dtype=int), np.zeros(m.nv, dtype=int)
    for j in range(m.njnt):
        jr = mr.joint(m.joint(j).name).id
        qmap[m.jnt_qposadr[j]] = mr.jnt_qposadr[jr]
        vmap[m.jnt_dofadr[j]] = mr.jnt_dofadr[jr]
    return qmap, vmap


def rail_wrench(sim, run) -> dict[str, np.ndarray]:
    """What the slides and the GRM servo apply to the trunk over the measured window.

    The generalized forces on the six root DOFs of the :func:`rail_model` that the motion
    needs (``mj_inverse`` with no constraint active: M qacc + bias) less those of the run's own
    stance-foot wrenches (its GRF at the toe and the ground's moment, through the foot's
    Jacobian). On root_x, root_y and root_yaw they equal the run's own inverse pass (the
    slides' force, ideally zero, and the GRM); on the held DOFs they are what the rail holds.

    Returns per step (n = the window's steps): ``force_N`` (n, 3), the slides' force on the
    trunk (world frame; x and y are the horizontal slides'); ``moment_com_Nm`` (n, 3), the
    whole residual moment about the centre of mass in the heading frame (forward, left, up:
    roll, pitch, yaw; the yaw is the GRM servo's couple plus the slides' force about the
    centre of mass); ``generalized`` (n, 6), the forces on root_x, root_y, root_yaw and the
    held DOFs (N, N m).
    """
    m, lay, w = sim.model, sim.layout, run.window
    mr = rail_model(sim)
    d = mujoco.MjData(mr)
    qmap, vmap = _state_map(m, mr)
    names = ("root_x", "root_y", "root_yaw", *TRUNK_HELD)
    dof = np.array([mr.jnt_dofadr[mr.joint(n).id] for n in names])
    n = w.stop - w.start
    gen = np.zeros((n, len(names)))
    origin = np.zeros((n, 3))
    jacp, jacr = np.zeros((3, mr.nv)), np.zeros((3, mr.nv))
    d.eq_active[:] = 0
    phase = None
    for r, k in enumerate(range(w.start, w.stop)):
        st = (bool(run.stance[k, 0]), bool(run.stance[k, 1]))
        if st != phase:  # the servos' set-up enters a discrete-time inverse (M + hD + h^2 K)
            phase = st
            gain, bias = sim.mech.phase_gains(st)
            mr.actuator_gainprm[: m.nu] = gain
            mr.actuator_biasprm[: m.nu] = bias
        d.qpos[qmap] = run.qpos[k]
        d.qvel[vmap] = run.qvel[k]
        d.qacc[vmap] = run.qacc[k]
        mujoco.mj_inverse(mr, d)
        gen[r] = d.qfrc_inverse[dof]
        origin[r] = d.xpos[lay.root]
        for i in np.flatnonzero(run.stance[k]):
            mujoco.mj_jac(mr, d, jacp, jacr, run.toe[k, i], lay.foot_body[i])
            gen[r] -= jacp[:, dof].T @ run.grf[r, i] + jacr[:, dof].T @ run.foot_moment[r, i]
    yaw = run.qpos[w][:, lay.hinge_qpos[lay.hinge_names.index("root_yaw")]]
    force, heading = com_wrench(gen, yaw, origin, run.com[w], run.grm)
    return {"force_N": force, "moment_com_Nm": heading, "generalized": gen}


def com_wrench(
    gen: np.ndarray,
    yaw: np.ndarray,
    origin: np.ndarray,
    com: np.ndarray,
    grm: np.ndarray,
    axes: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The trunk's six root forces as a force and a moment about the centre of mass.

    ``gen`` (n, 6): the generalized forces on root_x, root_y, root_yaw, root_z, root_roll,
    root_pitch (N, N m; the yaw column is not read: ``grm``, the GRM servo's couple, is the
    yaw); ``yaw`` the root's yaw (rad), ``origin`` the root body's origin (the head) and
    ``com`` the centre of mass (m); ``axes`` (n, 2, 3) the roll and pitch hinges' axes when
    the trunk is tilted (servo torques act about them), the heading's forward and left axes
    when None (the rail). Returns the force (n, 3, world frame) and the moment about the centre
    of mass (n, 3) in the heading frame: forward (roll), left (pitch), up (yaw).
    """
    n = len(gen)
    fwd = np.stack([np.cos(yaw), np.sin(yaw), np.zeros(n)], axis=1)
    left = np.stack([-np.sin(yaw), np.cos(yaw), np.zeros(n)], axis=1)
    up = np.array([0.0, 0.0, 1.0])
    force = np.stack([gen[:, 0], gen[:, 1], gen[:, 3]], axis=1)
    roll_ax, pitch_ax = (fwd, left) if axes is None else (axes[:, 0], axes[:, 1])
    m_origin = gen[:, 4, None] * roll_ax + gen[:, 5, None] * pitch_ax
    m_com = m_origin + np.cross(origin - com, force) + grm[:, None] * up
    heading = np.stack(
        [np.einsum("ij,ij->i", m_com, fwd), np.einsum("ij,ij->i", m_com, left), m_com[:, 2]],
        axis=1,
    )
    return force, heading


def _momentum(m: mujoco.MjModel, d: mujoco.MjData, root: int) -> np.ndarray:
    """The whole animal's linear momentum (kg m/s) at ``d``'s qpos and qvel."""
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    mujoco.mj_comVel(m, d)
    mujoco.mj_subtreeVel(m, d)
    return d.subtree_linvel[root] * m.body_subtreemass[root]


def touchdown_impulses(sim, run) -> list[dict]:
    """The impacts of the touch-downs in the measured window, and who takes them.

    A touch-down is a braced plastic impact between two steps (:mod:`.mechanics`): the
    landing toe's impulse is recorded with it; the whole animal's change of momentum across
    it comes from the states before (the previous step's end, integrated from its start,
    velocity and acceleration) and after. What the feet do not supply the rail does.

    Returns one record per touch-down: ``step``, ``foot``, ``momentum_change_N_s`` (3),
    ``toe_impulse_N_s`` (3) and ``rail_impulse_N_s`` (3), world frame.
    """
    m = sim.model
    d = mujoco.MjData(m)
    w, h, root = run.window, sim.dt, sim.layout.root
    out = []
    for td in run.touchdowns:
        k = td["step"]
        if not (w.start < k < w.stop) or "toe_impulse_Ns" not in td:
            continue
        v_end = run.qvel[k - 1] + h * run.qacc[k - 1]
        d.qpos[:], d.qvel[:] = run.qpos[k - 1] + h * v_end, v_end  # hinges and slides only
        before = _momentum(m, d, root).copy()
        d.qpos[:], d.qvel[:] = run.qpos[k], run.qvel[k]
        change = _momentum(m, d, root) - before
        toe = np.asarray(td["toe_impulse_Ns"], dtype=float)
        out.append(
            {
                "step": int(k),
                "foot": td["foot"],
                "momentum_change_N_s": change.tolist(),
                "toe_impulse_N_s": toe.tolist(),
                "rail_impulse_N_s": (change - toe).tolist(),
            }
        )
    return out


def peak_rms(x: np.ndarray) -> dict[str, float]:
    """Peak |x| and root mean square of a series."""
    return {"peak": float(np.abs(x).max()), "rms": float(np.sqrt(np.mean(x**2)))}


def wrench_record(
    force: np.ndarray, moment: np.ndarray, bw: float, h_com: float, net: float
) -> dict:
    """A residual wrench's record: peak and RMS in SI, BW and BW x h_com, Hicks thresholds.

    ``force`` (n, 3, world) and ``moment`` (n, 3, about the centre of mass: roll, pitch,
    yaw) over the measured period; ``bw`` the body weight (N), ``h_com`` the centre of mass's
    mean height (m), ``net`` the peak net external force (N) the thresholds are taken on.
    """
    out = {
        "body_weight_N": bw,
        "com_height_m": h_com,
        "vertical_force_N": peak_rms(force[:, 2]),
        "horizontal_force_N": peak_rms(np.linalg.norm(force[:, :2], axis=1)),
        "roll_moment_Nm": peak_rms(moment[:, 0]),
        "pitch_moment_Nm": peak_rms(moment[:, 1]),
        "yaw_moment_Nm": peak_rms(moment[:, 2]),
    }
    for key in ("vertical_force_N", "horizontal_force_N"):
        out[key.replace("_N", "_bw")] = {k: v / bw for k, v in out[key].items()}
    for key in ("roll_moment_Nm", "pitch_moment_Nm", "yaw_moment_Nm"):
        out[key.replace("_Nm", "_bw_com_height")] = {
            k: v / (bw * h_com) for k, v in out[key].items()
        }
    force_limit = HICKS_FORCE_SHARE * net
    moment_limit = HICKS_MOMENT_SHARE * h_com * net
    out["thresholds"] = {
        "source": HICKS_SOURCE,
        "peak_net_external_force_N": net,
        "peak_force_limit_N": force_limit,
        "rms_moment_limit_Nm": moment_limit,
        "vertical_force_peak_within": out["vertical_force_N"]["peak"] <= force_limit,
        **{
            f"{axis}_moment_rms_within": out[f"{axis}_moment_Nm"]["rms"] <= moment_limit
            for axis in ("roll", "pitch", "yaw")
        },
    }
    return out


def residuals(sim, run, wrench: dict | None = None, impacts: list | None = None) -> dict:
    """``gait.json``'s ``residuals``: the slides' and the GRM's wrench (:func:`wrench_record`).

    The thresholds are taken on the peak of the feet's summed ground force (the net external
    force but for gravity and the residuals themselves). ``touchdown_vertical_impulse_N_s``:
    what the rail takes of each touch-down's impact (:func:`touchdown_impulses`), beside
    m g T.
    """
    wr = wrench if wrench is not None else rail_wrench(sim, run)
    impacts = impacts if impacts is not None else touchdown_impulses(sim, run)
    bw = body_weight(sim)
    h_com = float(run.com[run.window][:, 2].mean())
    f = wr["force_N"]
    net = float(np.linalg.norm(run.grf.sum(axis=1), axis=1).max())
    out = wrench_record(f, wr["moment_com_Nm"], bw, h_com, net)
    duration = (run.window.stop - run.window.start) * sim.dt
    kicks = [i["rail_impulse_N_s"][2] for i in impacts]
    out["touchdown_vertical_impulse_N_s"] = kicks
    out["touchdown_vertical_impulse_over_mgT"] = [k / (bw * duration) for k in kicks]
    out["vertical_impulse_over_mgT"] = (float(f[:, 2].sum() * sim.dt) + sum(kicks)) / (
        bw * duration
    )
    return out


def ground(sim, run, impacts: list | None = None) -> dict:
    """``gait.json``'s ``ground``: whether a ground that only pushes could carry each foot.

    Per hind foot over its stance in the measured window: the share of stance with the ground
    pulling the foot down (Fz < 0), Fz's least and largest value in BW, the friction
    coefficient the force needs where Fz > 0 (|F_horizontal| / Fz, median and max), the peak
    yaw moment on the foot about its toe against PATCH_MU * N * r (a contact patch reaching r
    = one foot length from the toe, at the largest normal force, all of the friction at its
    far edge: an upper bound of the twist the patch resists); and for both feet the vertical
    impulse over the period over m g T (1 for a body that the ground alone carries): the
    whole of it (``vertical_impulse_over_mgT``, the touch-downs' impacts included) and
    between the impacts (``vertical_impulse_between_touchdowns_over_mgT``: the mean Fz over
    m g).
    """
    impacts = impacts if impacts is not None else touchdown_impulses(sim, run)
    w = run.window
    st = run.stance[w]
    grf, fm = run.grf, run.foot_moment
    bw = body_weight(sim)
    radius = sim.hind_foot_len
    feet = {}
    for i, side in enumerate(SIDES):
        s = st[:, i]
        fz = grf[s, i, 2]
        if not fz.size:
            feet[side] = {"stance_steps": 0}
            continue
        push = fz > 0
        mu = np.linalg.norm(grf[s, i, :2], axis=1)[push] / fz[push]
        yaw = float(np.abs(fm[s, i, 2]).max())
        capacity = PATCH_MU * max(float(fz.max()), 0.0) * radius
        feet[side] = {
            "stance_steps": int(s.sum()),
            "stance_share_pulling": float((fz < 0).mean()),
            "fz_min_bw": float(fz.min() / bw),
            "fz_max_bw": float(fz.max() / bw),
            "mu_needed_median": float(np.median(mu)) if mu.size else math.nan,
            "mu_needed_max": float(mu.max()) if mu.size else math.nan,
            "yaw_moment_peak_Nm": yaw,
            "yaw_patch_capacity_Nm": capacity,
            "yaw_moment_over_capacity": yaw / capacity if capacity > 0 else math.inf,
        }
    smooth = float(grf[:, :, 2].sum() * sim.dt)
    kicks = float(sum(i["toe_impulse_N_s"][2] for i in impacts))
    duration = (w.stop - w.start) * sim.dt
    return {
        "body_weight_N": bw,
        "patch_radius_m": radius,
        "patch_mu": PATCH_MU,
        "feet": feet,
        "vertical_impulse_N_s": smooth + kicks,
        "vertical_impulse_over_mgT": (smooth + kicks) / (bw * duration),
        "touchdown_vertical_impulse_N_s": kicks,
        "vertical_impulse_between_touchdowns_over_mgT": smooth / (bw * duration),
        "mean_vertical_force_between_touchdowns_N": smooth / duration,
    }
