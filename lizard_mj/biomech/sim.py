"""Forward simulation and inverse dynamics of the biomechanical lizard (sections 3B-3C, 4).

One evaluation of a gait:

1. **Plan** (kinematic, as the authors' first period): the sine joint motions
   (:mod:`.gait`) on the step grid; forward kinematics (:mod:`.fk`, MuJoCo's
   recursion vectorised) gives each hind toe's height with the foot in its swing posture.
   The ground sits at the lowest hind-toe height plus half the foot's vertical extent,
   ``min z_toe + L_foot sin(135 deg) / 2`` (section 3B), and the body plane is put at that
   hip height above the plane z = 0. A hind foot is in stance while its swing-posture toe is
   at or below the ground; then its ankle angle about y is
   ``pi - asin((z_ankle - z_ground) / L_foot)`` so the toe stays on the ground (Fig 8). The
   relative ankle angles that keep each foot's world orientation are found from the tibia's
   orientation. Contact timing is kinematic; where the foot lands is not.
2. **Forward** (dynamic): every joint but the root slides is a PD position servo on its
   planned angle and rate; nothing prescribes the root's x, y. The run goes through
   :func:`mujoco.rollout.rollout` in chunks between contact switches. At a touch-down the
   toe's anchor (a mocap body) is put exactly where the toe is, the ``connect`` equality is
   switched on, and the landing is a plastic impact with braced joints (:meth:`GaitSim.impact`:
   the root slides and the landing ankle y take the velocity jump that stops the toe). In
   stance the foot's ankle y servo is off: the pinned toe sets that angle. At lift-off the
   equality goes off. In flight no horizontal force acts, so the centre of mass coasts.
   The pelvis yaw is held by the ``root_yaw`` servo, the ground-reaction moment (GRM):
   all stride (``yaw_hold="always"``, the paper's prescription) or in stance only.
3. **Inverse**: :func:`mujoco.mj_inverse` (``mjENBL_INVDISCRETE``) over the measured period
   gives every joint torque and the stance toe's reaction force from the recorded
   qpos, qvel and qacc; it must reproduce the forward actuator forces (Eqs 10-20).
"""

from __future__ import annotations

import copy
import itertools
import math
import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import mujoco
import numpy as np
from mujoco import rollout

from lizard_mj.biomech.fk import batch_kinematics
from lizard_mj.biomech.gait import GaitConfig, GaitParams, joint_motion
from lizard_mj.biomech.model import (
    ACTUATED,
    COST_JOINTS,
    INTEGRATORS,
    MORPHOLOGIES,
    SERVO_BANDWIDTH,
    SERVO_DAMPING,
    SIDES,
    Morphology,
    compile_model,
    weld_stance_inertia,
)
from lizard_mj.errors import LizardInputError
from lizard_mj.mjutil import warning_counts

STATE_SPEC = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
_S = mujoco.mjtState
CONTROL_SPEC = int(
    _S.mjSTATE_CTRL | _S.mjSTATE_MOCAP_POS | _S.mjSTATE_MOCAP_QUAT | _S.mjSTATE_EQ_ACTIVE
)
#: A joint this far off its planned angle (rad) means the run is not the motion asked for.
MAX_TRACKING_ERROR = math.radians(20.0)

def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(a) -> np.ndarray:
    """Rotation about y by ``a``: (3, 3) for a number, (n, 3, 3) for an array of angles."""
    a = np.asarray(a, dtype=float)
    c, s = np.cos(a), np.sin(a)
    R = np.zeros((*a.shape, 3, 3))
    R[..., 0, 0], R[..., 0, 2], R[..., 1, 1], R[..., 2, 0], R[..., 2, 2] = c, s, 1.0, -s, c
    return R


def zxy_angles(R: np.ndarray) -> np.ndarray:
    """Angles (a, b, c) with R = Rz(a) Rx(b) Ry(c): the ankle's z, x, y hinges. R: (..., 3, 3)."""
    b = np.arcsin(np.clip(R[..., 2, 1], -1.0, 1.0))
    a = np.arctan2(-R[..., 0, 1], R[..., 1, 1])
    c = np.arctan2(-R[..., 2, 0], R[..., 2, 2])
    return np.stack([a, b, c], axis=-1)


@dataclass
class Plan:
    """Kinematic plan of one period on the step grid (section 3B).

    Attributes:
        q: Planned angle of every hinge joint (nstep_period, 31), in the order
            :data:`~lizard_mj.biomech.model.ACTUATED` (q3 .. q33, rad).
        qd: Planned rate (rad/s).
        stance: Hind-foot stance flags (nstep_period, 2), left then right.
        ground: Ground height below the body plane, negative (m).
        hip_height: Height of the body plane above the ground (m).
        swing_toe_z: Swing-posture hind toe height relative to the body plane (m), (n, 2).
    """

    q: np.ndarray
    qd: np.ndarray
    stance: np.ndarray
    ground: float
    hip_height: float
    swing_toe_z: np.ndarray


@dataclass
class GaitRun:
    """One forward run and its inverse dynamics over the measured (last) period.

    Per-step arrays over the whole run: ``t``, ``qpos``, ``qvel`` (at step starts),
    ``stance``, ``toe`` (hind toe world positions, (n, 2, 3)), ``com``, ``com_vel``,
    ``actuator_force`` (forward servo forces, N m), and over the measured window the inverse
    results ``tau`` (joint torques, nv: ``mj_inverse``'s generalized forces less the GRM's
    share; 0 on the slides and on root_yaw), ``grm`` (the external yaw moment holding the
    pelvis, N m), ``grf`` (toe reaction force on each hind foot, world frame, N) and
    ``window`` (slice of the run's steps). In a ``weld`` stance ``foot_moment`` is the moment
    the ground applies to each hind foot about its toe (world frame, N m; its z component is
    the GRM through that foot) and ``anchor_quat`` the anchors' orientations (the foot's at
    touch-down).
    """

    params: GaitParams
    plan: Plan
    t: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    qacc: np.ndarray
    ctrl: np.ndarray
    stance: np.ndarray
    anchors: np.ndarray
    anchor_quat: np.ndarray
    toe: np.ndarray
    com: np.ndarray
    com_vel: np.ndarray
    pelvis: np.ndarray
    actuator_force: np.ndarray
    window: slice
    tau: np.ndarray
    grm: np.ndarray
    grf: np.ndarray
    foot_moment: np.ndarray
    qfrc_inverse: np.ndarray
    touchdowns: list[dict] = field(default_factory=list)
    warnings: dict[str, int] = field(default_factory=dict)
    wall_s: float = 0.0


class GaitSim:
    """Forward simulator of the biomechanical lizard for one morphology and gait settings.

    Args:
        morph: Sizes and masses (Table 2 by default).
        cfg: Gait settings.
        integrator: ``discrete`` (default), ``implicitfast`` or ``implicit``
            (:data:`~lizard_mj.biomech.model.INTEGRATORS`); ``Euler`` is accepted but its
            explicit servo damping is unstable with these gains (the run then stops with an
            error). For all of them ``mjENBL_INVDISCRETE`` is exact.
        timestep: Step (s); None keeps the file's T / 3000 = 1e-5 s.
        servo_bandwidth: PD servo bandwidth (rad/s), ``mjcf/README.md``.
        stance_timeconst: Time constant of the stance constraint (s); None keeps the file's
            3e-5 s. MuJoCo needs it >= 2 timesteps.
        grm_at: Where the GRM acts: ``root`` (the paper's virtual yaw joint at the head) or
            ``pelvis`` (on body2, through the tendon root_yaw + waist).
        nthread: Threads of the inverse-dynamics pass (default: every core, at most 8).
    """

    def __init__(
        self,
        morph: Morphology = MORPHOLOGIES["paper"],
        cfg: GaitConfig | None = None,
        *,
        integrator: str = INTEGRATORS[0],
        timestep: float | None = None,
        servo_bandwidth: float = SERVO_BANDWIDTH,
        stance_timeconst: float | None = None,
        grm_at: str = "root",
        nthread: int | None = None,
    ) -> None:
        self.morph = morph.validate()
        self.cfg = (cfg or GaitConfig()).validate()
        self.integrator = integrator
        self.grm_at = grm_at
        self.model = compile_model(
            morph, integrator=integrator, timestep=timestep, servo_bandwidth=servo_bandwidth,
            grm_at=grm_at,
        )  # fmt: skip
        m = self.model
        m.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_INVDISCRETE)
        self.dt = float(m.opt.timestep)
        if stance_timeconst is not None:
            if not (math.isfinite(stance_timeconst) and stance_timeconst >= 2 * self.dt):
                raise LizardInputError(
                    f"stance_timeconst must be >= 2 timesteps ({2 * self.dt:g} s), "
                    f"got {stance_timeconst:g}"
                )
            m.eq_solref[:, 0] = stance_timeconst
        steps = self.cfg.period / self.dt
        if abs(steps - round(steps)) > 1e-6 * steps:
            raise LizardInputError(
                f"timestep {self.dt:g} s must divide the period {self.cfg.period:g} s into "
                "whole steps"
            )
        self.n_period = round(steps)
        self.nstep = self.n_period * self.cfg.periods
        self.window = slice(self.nstep - self.n_period, self.nstep)
        self.t = self.dt * np.arange(self.nstep)
        self.data = mujoco.MjData(m)
        self.rollout_data = mujoco.MjData(m)
        nthread = max(1, min(nthread or os.cpu_count() or 1, 8))
        models = [copy.copy(m) for _ in range(nthread)]
        self._inv = [(mm, mujoco.MjData(mm)) for mm in models]
        self._pool = ThreadPoolExecutor(nthread)
        self.root = m.body("anterior").id
        self._root_z0 = float(m.body_pos[self.root][2])
        self.act_names = [m.actuator(i).name for i in range(m.nu)]
        grm_name = "root_yaw" if grm_at == "root" else "pelvis_yaw"
        expected = sorted([*ACTUATED[1:], grm_name])
        if sorted(self.act_names) != expected:
            raise RuntimeError("mjcf/lizard.xml actuators do not match the naming scheme")
        # The plan is in joint space (every hinge, q3..q33); each actuator's length is a fixed
        # combination of them, C @ q (a joint's own angle, or the pelvis_yaw tendon).
        self.hinge_names = list(ACTUATED)
        self.hinge_qpos = np.array([m.jnt_qposadr[m.joint(j).id] for j in ACTUATED])
        self.hinge_dof = np.array([m.jnt_dofadr[m.joint(j).id] for j in ACTUATED])
        self.act_map = np.zeros((m.nu, len(ACTUATED)))
        for a in range(m.nu):
            if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT:
                pairs = [(int(m.actuator_trnid[a, 0]), 1.0)]
            else:  # fixed tendon: its joints and coefficients
                ten = int(m.actuator_trnid[a, 0])
                wraps = range(m.tendon_adr[ten], m.tendon_adr[ten] + m.tendon_num[ten])
                pairs = [(int(m.wrap_objid[w]), float(m.wrap_prm[w])) for w in wraps]
            for jid, coef in pairs:
                self.act_map[a, ACTUATED.index(m.joint(jid).name)] = coef * m.actuator_gear[a, 0]
        self.grm_map = self.act_map[self.act_names.index(grm_name)]
        self.slide_dof = np.array([m.jnt_dofadr[m.joint(j).id] for j in ("root_x", "root_y")])
        kp = m.actuator_gainprm[:, 0]
        kv = -m.actuator_biasprm[:, 2]
        self.servo_lead = kv / kp  # ctrl = q_d + (kv/kp) qdot_d: PD on both errors with one input
        self.toe_site = [m.site(f"hind_{s}_toe").id for s in SIDES]
        self.lateral_site = [m.site(f"hind_{s}_toe_lateral").id for s in SIDES]
        self.foot_body = [m.body(f"hind_{s}_foot").id for s in SIDES]
        self.eq = [m.equality(f"hind_{s}_stance").id for s in SIDES]
        self.eq_twist = [m.equality(f"hind_{s}_stance_twist").id for s in SIDES]
        self.weld = self.cfg.stance == "weld"
        self.ankle_y_dof = [m.jnt_dofadr[m.joint(f"hind_{s}_ankle_y").id] for s in SIDES]
        self.ankle_z_dof = [m.jnt_dofadr[m.joint(f"hind_{s}_ankle_z").id] for s in SIDES]
        self.yaw_dof = int(m.jnt_dofadr[m.joint("root_yaw").id])
        self.mocap = [m.body_mocapid[m.body(f"hind_{s}_anchor").id] for s in SIDES]
        self.hind_foot_len = self.morph.link("hind_foot")[0]
        # What the plan reads of the model for every evaluation: the legs' tibia bodies, the
        # foot offsets along them, and the ankle columns of the plan.
        self._legs = [(limb, side) for limb in ("fore", "hind") for side in SIDES]
        self._tibia = [m.body(f"{limb}_{side}_tibia").id for limb, side in self._legs]
        self._foot_off = [m.body_pos[m.body(f"{limb}_{side}_foot").id] for limb, side in self._legs]
        self._ankle_cols = {
            leg: [self.hinge_names.index(f"{leg[0]}_{leg[1]}_ankle_{a}") for a in "zxy"]
            for leg in self._legs
        }
        self.yaw_act = self.act_names.index(grm_name)
        self.ankle_y_act = [self.act_names.index(f"hind_{s}_ankle_y") for s in SIDES]
        self._gains = (m.actuator_gainprm.copy(), m.actuator_biasprm.copy())
        self._phase_cache: dict[tuple[bool, bool], tuple[np.ndarray, np.ndarray]] = {}
        # A welded leg carries the ground's moment to the body: its servos brace with the
        # gains of the whole animal's inertia about their axes where these are the larger
        # (model.weld_stance_inertia); its ankle z is passive, as its ankle y is.
        i_weld = weld_stance_inertia(m)
        self._weld_brace = [
            [self.act_names.index(f"hind_{s}_{j}")
             for j in ("hip_z", "hip_x", "hip_y", "knee", "ankle_x")] for s in SIDES
        ]  # fmt: skip
        self._weld_passive = [self.act_names.index(f"hind_{s}_ankle_z") for s in SIDES]
        kp0, kv0 = m.actuator_gainprm[:, 0], -m.actuator_biasprm[:, 2]
        self._weld_kp = np.maximum(kp0, servo_bandwidth**2 * i_weld)
        self._weld_kv = np.maximum(kv0, 2 * SERVO_DAMPING * servo_bandwidth * i_weld)
        sens = {m.sensor(i).name: (m.sensor_adr[i], m.sensor_dim[i]) for i in range(m.nsensor)}
        self._s = sens
        self._act_sensor = np.array([sens[f"{a}_torque"][0] for a in self.act_names])
        # Actuator columns of the cost joints' servo forces (actuators are named like joints).
        self._cost_cols = [self.act_names.index(j) for j in COST_JOINTS]
        # Control vector layout follows mjtState's bit order: ctrl, eq_active, mocap_pos,
        # mocap_quat.
        self._c_eq = slice(m.nu, m.nu + m.neq)
        self._c_mocap = slice(m.nu + m.neq, m.nu + m.neq + 3 * m.nmocap)
        self._c_quat = slice(self._c_mocap.stop, self._c_mocap.stop + 4 * m.nmocap)

    # ------------------------------------------------------------------ plan
    def plan(self, params: GaitParams) -> Plan:
        """Kinematic plan of one period (section 3B); raises on a joint driven past its range."""
        m, cfg = self.model, self.cfg
        n = self.n_period
        t = self.dt * np.arange(n)
        motion = joint_motion(params, cfg, t)
        q = np.zeros((n, len(self.hinge_names)))
        qd = np.zeros_like(q)
        for j, name in enumerate(self.hinge_names):
            if name in motion:
                q[:, j], qd[:, j] = motion[name]
        # Forward kinematics of every sample: tibia frames and ankle points (the ankles'
        # own angles do not move either).
        legs = self._legs
        qpos = np.zeros((n, m.nq))
        qpos[:, self.hinge_qpos] = q  # the ankle columns of q are still zero here
        # The body plane's height is set per gait (hip_height); plan from the file's, so that
        # a plan does not depend on the gait run before it, not even in the last bit.
        m.body_pos[self.root][2] = self._root_z0
        xpos, xmat = batch_kinematics(m, qpos, self._tibia)
        tib = {leg: xmat[:, j] for j, leg in enumerate(legs)}
        ankle = {leg: xpos[:, j] + xmat[:, j] @ self._foot_off[j] for j, leg in enumerate(legs)}
        body_z = float(m.body_pos[self.root][2])
        heading = _rz(math.pi)  # the authors' world frame in ours (x tailward -> headward)
        swing_abs = {"fore": heading, "hind": heading @ _ry(cfg.hind_ankle_angle)}
        lh = self.hind_foot_len
        toe_dz = lh * swing_abs["hind"][2, 0]  # the swing foot's toe below its ankle
        toe_z = np.stack([ankle[("hind", s)][:, 2] for s in SIDES], axis=1) - body_z + toe_dz
        ground = float(toe_z.min() + 0.5 * lh * math.sin(cfg.hind_ankle_angle))
        stance = toe_z <= ground
        share = stance.mean(axis=0)
        if np.any(share >= 1.0):
            raise LizardInputError(
                "the hind toes never leave the ground (stance all stride): the hip and knee "
                "motion is too small for a running gait"
            )
        for limb, side in legs:
            R_abs = np.broadcast_to(swing_abs[limb], (n, 3, 3)).copy()
            if limb == "hind":
                i = SIDES.index(side)
                za = ankle[(limb, side)][:, 2] - body_z
                s = np.clip((za - ground) / lh, -1.0, 1.0)
                theta = math.pi - np.arcsin(s)
                k = stance[:, i]
                R_abs[k] = heading @ _ry(theta[k])
            rel = np.einsum("nji,njk->nik", tib[(limb, side)], R_abs)
            ang = np.unwrap(zxy_angles(rel), axis=0)
            cols = self._ankle_cols[(limb, side)]
            q[:, cols] = ang
            qd[:, cols] = (np.roll(ang, -1, axis=0) - np.roll(ang, 1, axis=0)) / (2 * self.dt)
        self._check_ranges(q)
        return Plan(q=q, qd=qd, stance=stance, ground=ground, hip_height=-ground,
                    swing_toe_z=toe_z)  # fmt: skip

    def _check_ranges(self, q: np.ndarray) -> None:
        m = self.model
        for a, name in enumerate(self.hinge_names):
            jid = m.joint(name).id
            if not m.jnt_limited[jid]:
                continue
            lo, hi = m.jnt_range[jid]
            qmin, qmax = float(q[:, a].min()), float(q[:, a].max())
            if qmin < lo or qmax > hi:
                raise LizardInputError(
                    f"the gait drives {name} to [{math.degrees(qmin):.1f}, "
                    f"{math.degrees(qmax):.1f}] deg, past its range [{math.degrees(lo):.1f}, "
                    f"{math.degrees(hi):.1f}] deg"
                )

    # --------------------------------------------------------------- running
    def initial_state(
        self, plan: Plan, data: mujoco.MjData | None = None, model: mujoco.MjModel | None = None
    ) -> None:
        """Put ``data`` (default ``self.data``) on the plan at t = 0, COM at ``cfg.speed``.

        ``model`` is ``data``'s model when it is not this simulator's (the same structure:
        a copy, or a variant with actuator dynamics).
        """
        m, d = (self.model if model is None else model), (self.data if data is None else data)
        mujoco.mj_resetData(m, d)
        d.qpos[self.hinge_qpos] = plan.q[0]
        d.qvel[self.hinge_dof] = plan.qd[0]
        mujoco.mj_forward(m, d)
        jac = np.zeros((3, m.nv))
        mujoco.mj_jacSubtreeCom(m, d, jac, self.root)
        sx, sy = self.slide_dof
        others = [i for i in range(m.nv) if i not in (sx, sy)]
        # Slides move the COM one to one: solve for the slide rates that give the COM velocity.
        d.qvel[sx] = self.cfg.speed - jac[0, others] @ d.qvel[others]
        d.qvel[sy] = -jac[1, others] @ d.qvel[others]

    def switch_stance(
        self, want: list[bool], data: mujoco.MjData | None = None,
        model: mujoco.MjModel | None = None, robust: bool = False,
    ) -> tuple[list[int], list[int], tuple[np.ndarray, np.ndarray] | None]:  # fmt: skip
        """Touch-downs and lift-offs that take the stance (``eq_active``) of ``data`` to ``want``.

        A landing toe's anchor (its mocap body) goes exactly where the toe is, turned as the
        foot is, so the stance equalities start with no error (a toe found a hair below the
        ground at the first stance step stays there, rather than being pulled up by the
        constraint, an impulse that only the solver's stiffness would size); then every pinned
        toe takes the
        braced plastic impact of :meth:`impact`. The toe's equality holds the toe; in a ``weld``
        stance the second (``hind_{side}_stance_twist``) holds the foot's heading and roll too.
        A lift-off switches both off.
        The kinematics of ``data`` must be current. The servo set-up of the new phase is the
        caller's (:meth:`set_phase`).

        Args:
            want: Stance wanted for the left and right hind foot.
            data: The data to switch (default ``self.data``).
            model: ``data``'s model, as in :meth:`initial_state`.
            robust: As :meth:`impact`.

        Returns:
            ``(landing, pinned, hit)``: the feet that land now, every foot pinned after the
            switch, and :meth:`impact`'s result (None when no foot lands).
        """
        m, d = (self.model if model is None else model), (self.data if data is None else data)
        active = [bool(d.eq_active[e]) for e in self.eq]
        landing = [i for i in range(2) if want[i] and not active[i]]
        for i in range(2):
            if want[i] and not active[i]:
                d.mocap_pos[self.mocap[i]] = d.site_xpos[self.toe_site[i]]
                d.mocap_quat[self.mocap[i]] = d.xquat[self.foot_body[i]]
                d.eq_active[self.eq[i]] = 1
                d.eq_active[self.eq_twist[i]] = int(self.weld)
            elif active[i] and not want[i]:
                d.eq_active[self.eq[i]] = 0
                d.eq_active[self.eq_twist[i]] = 0
        pinned = [i for i in range(2) if want[i]]
        hit = self.impact(pinned, d, robust=robust, model=m) if landing else None
        return landing, pinned, hit

    def impact(
        self, active: list[int], data: mujoco.MjData | None = None, robust: bool = False,
        model: mujoco.MjModel | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
        """Plastic touch-down of the pinned toes ``active`` with braced joints.

        The joints hold their rates through the impact (the servos brace, as the paper's
        kinematic stance does); the root slides and the pinned feet's passive ankle y take the
        jump that stops each toe: with F those DOFs, ``M_FF dqdot_F = J_F^T lambda`` and
        ``J dqdot = -J qdot``. In a ``weld`` stance J also holds the rows of the foot's angular
        velocity about its long axis and its normal (the foot stops turning but for its pitch
        about the toe), and F also holds root_yaw (in stance the ground holds the yaw) and each
        pinned foot's passive ankle z. Returns the toe impulses (N s, (k, 3)) and the impulse each
        DOF's joint carries, ``(M dqdot - J^T lambda)`` (N m s; N s on the slides).

        In a singular landing posture (the free DOFs cannot stop every toe velocity
        component) this raises; with ``robust=True`` (the dm_control tasks, whose policies
        may land anyhow) it takes the least-squares impulse with directions weaker than 1e-7
        of the strongest left out (a welded landing's weakest is 8e-5: the light foot's
        passive ankle against the body), and leaves the rest to the stance constraint. ``model``:
        as :meth:`initial_state`.
        """
        m, d = (self.model if model is None else model), (self.data if data is None else data)
        mujoco.mj_forward(m, d)
        per = 5 if self.weld else 3  # constraint rows per pinned foot
        J = np.zeros((per * len(active), m.nv))
        free = list(self.slide_dof) + ([self.yaw_dof] if self.weld else [])
        jr = np.zeros((3, m.nv))
        for r, i in enumerate(active):
            mujoco.mj_jacSite(m, d, J[per * r : per * r + 3], None, self.toe_site[i])
            free.append(self.ankle_y_dof[i])  # the passive stance ankle y
            if self.weld:
                mujoco.mj_jacBody(m, d, None, jr, self.foot_body[i])
                axes = d.xmat[self.foot_body[i]].reshape(3, 3)[:, [0, 2]].T  # long axis, normal
                # rows as the velocity of a point one foot length out: one unit with the toe's
                J[per * r + 3 : per * r + 5] = self.hind_foot_len * (axes @ jr)
                free.append(self.ankle_z_dof[i])
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        JF = J[:, free]
        A = np.linalg.solve(M[np.ix_(free, free)], JF.T)
        if robust or JF.shape[0] > JF.shape[1]:
            # truncate near-singular directions (bounded impulses); with more rows than free
            # DOFs (both feet down) the least-squares impulse, the rest left to the constraint
            lam = -np.linalg.lstsq(JF @ A, J @ d.qvel, rcond=1e-7)[0]
        else:
            try:
                lam = -np.linalg.solve(JF @ A, J @ d.qvel)
            except np.linalg.LinAlgError:
                raise LizardInputError(
                    "a touch-down cannot stop the toe (singular leg posture at landing)"
                ) from None
        dq = np.zeros(m.nv)
        dq[free] = A @ lam
        d.qvel[:] = d.qvel + dq
        carried = M @ dq - J.T @ lam
        return lam.reshape(-1, per)[:, :3], carried

    def _forward(self, plan: Plan, nstep: int) -> tuple:
        """The forward run of ``nstep`` steps on ``plan``, chunked between contact switches.

        Returns ``(start, after, sensor, anchors, control, stance, touchdowns, warnings)``:
        the state at each step's start and end (mjSTATE_FULLPHYSICS), sensor data, stance
        anchors (positions, (n, 2, 3), and orientations, (n, 2, 4)), the control sequence
        (servo inputs, eq_active, mocap_pos, mocap_quat), stance flags.

        Raises:
            LizardInputError: the run diverges or a joint cannot follow its plan.
        """
        m, d = self.model, self.data
        m.body_pos[self.root][2] = plan.hip_height
        reps = -(-nstep // self.n_period)
        stance = np.tile(plan.stance, (reps, 1))[:nstep]
        # Servo inputs of one period, repeated: ctrl = target + (kv/kp) target rate.
        ctrl = plan.q @ self.act_map.T + self.servo_lead * (plan.qd @ self.act_map.T)

        self.initial_state(plan)
        nstate = mujoco.mj_stateSize(m, STATE_SPEC)
        start = np.empty((nstep, nstate))
        after = np.empty((nstep, nstate))
        sensor = np.empty((nstep, m.nsensordata))
        anchors = np.zeros((nstep, 2, 3))
        anchor_quat = np.zeros((nstep, 2, 4))
        control = np.zeros((nstep, self._c_quat.stop))
        control[:, : m.nu] = np.tile(ctrl, (reps, 1))[:nstep]
        switch = np.flatnonzero(np.any(stance[1:] != stance[:-1], axis=1)) + 1
        bounds = [0, *switch.tolist(), nstep]
        active = [False, False]
        touchdowns: list[dict] = []
        rd = self.rollout_data
        mujoco.mj_resetData(m, rd)
        for k0, k1 in itertools.pairwise(bounds):
            mujoco.mj_forward(m, d)
            want = [bool(v) for v in stance[k0]]
            for i in range(2):
                if want[i] and not active[i]:
                    touchdowns.append(
                        {"foot": SIDES[i], "step": k0, "t": k0 * self.dt,
                         "anchor": d.site_xpos[self.toe_site[i]].tolist(),
                         "toe_speed_m_s": self._toe_speed(i)}
                    )  # fmt: skip
            landing, pinned, hit = self.switch_stance(want)
            active = want
            if hit is not None:
                lam, carried = hit
                joint_impulse = {
                    n: float(carried[self.hinge_dof[j]]) for j, n in enumerate(self.hinge_names)
                }
                for td in touchdowns[-len(landing) :]:
                    td["toe_impulse_Ns"] = lam[pinned.index(SIDES.index(td["foot"]))].tolist()
                    td["joint_impulse_Nms"] = joint_impulse
            self.set_phase(active)
            anchors[k0:k1] = d.mocap_pos[self.mocap]
            anchor_quat[k0:k1] = d.mocap_quat[self.mocap]
            control[k0:k1, self._c_eq] = d.eq_active
            control[k0:k1, self._c_mocap] = d.mocap_pos.reshape(-1)
            control[k0:k1, self._c_quat] = d.mocap_quat.reshape(-1)
            mujoco.mj_getState(m, d, start[k0], STATE_SPEC)
            rollout.rollout(  # shapes are right by construction: skip the wrapper's checks
                [m], [rd], start[None, k0], control[None, k0:k1], control_spec=CONTROL_SPEC,
                nstep=k1 - k0, state=after[None, k0:k1], sensordata=sensor[None, k0:k1],
                skip_checks=True,
            )  # fmt: skip
            start[k0 + 1 : k1] = after[k0 : k1 - 1]
            mujoco.mj_setState(m, d, after[k1 - 1], STATE_SPEC)
            d.eq_active[:] = control[k1 - 1, self._c_eq]
            d.mocap_pos[:] = control[k1 - 1, self._c_mocap].reshape(-1, 3)
            d.mocap_quat[:] = control[k1 - 1, self._c_quat].reshape(-1, 4)
            if not np.all(np.isfinite(after[k1 - 1])):
                break
        self.set_phase((False, False))
        warnings = warning_counts([rd, d])
        finite = bool(np.all(np.isfinite(after)))
        if warnings or not finite:
            raised = ", ".join(f"{k} x{v}" for k, v in warnings.items()) or "none"
            raise LizardInputError(
                f"the simulation diverged ({'' if finite else 'non-finite state, '}MuJoCo "
                f"warnings: {raised}): the gait is too violent for the servos at this step; "
                "try a smaller --timestep"
            )
        every = np.arange(0, nstep, 5)  # every 5th step catches a joint that lost it
        qpos = start[every, 1 : 1 + m.nq]
        err = np.abs(qpos[:, self.hinge_qpos] - plan.q[every % self.n_period])
        if self.cfg.yaw_hold == "stance":  # the yaw is not held in flight: an outcome
            err[:, self.hinge_names.index("root_yaw")] = 0.0
        worst = int(np.argmax(err.max(axis=0)))
        if err[:, worst].max() > MAX_TRACKING_ERROR:
            raise LizardInputError(
                f"{self.hinge_names[worst]} cannot follow the gait: "
                f"{math.degrees(err[:, worst].max()):.1f} deg off its plan (limit "
                f"{math.degrees(MAX_TRACKING_ERROR):.0f} deg); the motion is too fast or the "
                "legs leave their workspace"
            )
        return start, after, sensor, (anchors, anchor_quat), control, stance, touchdowns, warnings

    def run(
        self, params: GaitParams, *, inverse: bool = True, inverse_window: str = "last"
    ) -> GaitRun:
        """Run the gait forward for ``cfg.periods`` periods and invert the last one.

        ``inverse_window="all"`` inverts every step instead (for videos: the toe forces of
        every frame); the metrics of :func:`~lizard_mj.biomech.study.measure` need "last".

        Raises:
            LizardInputError: the gait drives a joint past its range, the simulation diverges
                (MuJoCo warning or non-finite state), or a joint cannot follow its plan.
        """
        if inverse_window not in ("last", "all"):
            raise LizardInputError(
                f"inverse_window must be 'last' or 'all', got {inverse_window!r}"
            )
        t0 = time.perf_counter()
        m = self.model
        params.validate()
        plan = self.plan(params)
        fw = self._forward(plan, self.nstep)
        start, after, sensor, (anchors, anchor_quat), control, stance, touchdowns, warnings = fw
        ctrl = control[:, : m.nu]
        #: Initial state and the open-loop control sequence of the last run (for benchmarks).
        self.last_inputs = (start[0].copy(), control.copy())
        nq, nv = m.nq, m.nv
        qpos = start[:, 1 : 1 + nq]
        qvel = start[:, 1 + nq : 1 + nq + nv]
        w = self.window if inverse_window == "last" else slice(0, self.nstep)
        qacc = (after[:, 1 + nq : 1 + nq + nv] - qvel) / self.dt

        def sens(name: str) -> np.ndarray:
            adr, dim = self._s[name]
            return sensor[:, adr : adr + dim]

        toe = np.stack([sens(f"hind_{s}_toe") for s in SIDES], axis=1)
        # The servo forces that act over each step (implicit_share).
        act_force = sensor[:, self._act_sensor] - self.implicit_share(stance, qvel, qacc)
        out = GaitRun(
            params=params, plan=plan, t=self.t.copy(), qpos=qpos, qvel=qvel, qacc=qacc,
            ctrl=ctrl, stance=stance, anchors=anchors, anchor_quat=anchor_quat, toe=toe,
            com=sens("com").copy(),
            com_vel=sens("com_vel").copy(), pelvis=sens("pelvis").copy(),
            actuator_force=act_force, window=w,
            tau=np.zeros((0, nv)), grm=np.zeros(0), grf=np.zeros((0, 2, 3)),
            foot_moment=np.zeros((0, 2, 3)), qfrc_inverse=np.zeros((0, nv)),
            touchdowns=touchdowns, warnings=warnings,
        )  # fmt: skip
        if inverse:
            out.qfrc_inverse, out.grf, out.foot_moment = self.inverse(out)
            share = self.implicit_share(stance[w], qvel[w], qacc[w])
            out.tau, out.grm = self.joint_torques(out.qfrc_inverse, share)
        out.wall_s = time.perf_counter() - t0
        return out

    @staticmethod
    def settle_step(plan: Plan) -> int:
        """First step by which both hind feet have landed once, counting a stance at step 0.

        Each landing is a plastic impact that leaves the root's velocity set by the leg's
        rates (:meth:`impact`), so from the second foot's first landing on the run repeats
        with the period to within the servos' tracking transient: one period measured from
        there costs what the last of a 4-period run does to 2.6e-3 at worst over random gaits
        (a test holds it to 3e-3).
        """
        st = plan.stance
        # A foot's first stance step is its first landing (step 0 when it starts in stance).
        return max(int(np.argmax(st[:, i])) if st[:, i].any() else 0 for i in range(2))

    def evaluate(self, params: GaitParams) -> dict[str, float]:
        """Cost (Eq 21) and gait metrics from the shortest run that measures them.

        The run stops one period after :meth:`settle_step`, and there is no inverse pass:
        on every cost joint the inverse-dynamics torque equals the forward servo force
        (``mjENBL_INVDISCRETE``; ``measure`` reports their agreement, 1e-7, and a test holds
        this cost to :meth:`run`'s). This is the evaluation that optimisation and sweeps use.

        Returns:
            ``cost_eq21`` (mean over the period of the summed squared torques of q4..q33,
            N^2 m^2), ``cost_waist``, ``cost_tail``, ``cost_legs`` (its split),
            ``speed_m_s`` (mean horizontal centre-of-mass speed), ``stride_length_mm``
            (speed x period: the distance covered in one stride), ``stride_duration_ms``
            (the period: one touch-down of each foot per period), ``stride_frequency_hz``,
            ``duty_factor`` (stance share of one foot), ``hip_height_mm``, ``steps``.

        Raises:
            LizardInputError: as :meth:`run`.
        """
        params.validate()
        plan = self.plan(params)
        n = self.n_period
        k0 = self.settle_step(plan)
        start, after, sensor, _, _, stance, _, _ = self._forward(plan, k0 + n)
        m = self.model
        v0 = start[k0:, 1 + m.nq : 1 + m.nq + m.nv]
        acc = (after[k0:, 1 + m.nq : 1 + m.nq + m.nv] - v0) / self.dt
        acting = sensor[k0:, self._act_sensor] - self.implicit_share(stance[k0:], v0, acc)
        sensor = sensor[k0:]
        sq = acting[:, self._cost_cols] ** 2
        adr = self._s["com_vel"][0]
        speed = float(np.linalg.norm(sensor[:, adr : adr + 2].mean(axis=0)))
        per = dict(zip(COST_JOINTS, sq.mean(axis=0).tolist(), strict=True))
        return {
            "cost_eq21": float(sq.sum(axis=1).mean()),
            "cost_waist": per["waist"],
            "cost_tail": per["tail"],
            "cost_legs": sum(v for j, v in per.items() if j not in ("waist", "tail")),
            "speed_m_s": speed,
            "stride_length_mm": speed * self.cfg.period * 1e3,
            "stride_duration_ms": self.cfg.period * 1e3,
            "stride_frequency_hz": 1.0 / self.cfg.period,
            "duty_factor": float(plan.stance[:, 0].mean()),
            "hip_height_mm": plan.hip_height * 1e3,
            "steps": k0 + n,
        }

    def _toe_speed(self, i: int) -> float:
        m, d = self.model, self.data
        v = np.zeros(6)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, self.toe_site[i], v, 0)
        return float(np.linalg.norm(v[3:]))

    def head_holds_yaw(self, stance: tuple[bool, bool] | np.ndarray) -> bool:
        """Whether the GRM servo at the head acts in this contact phase (:meth:`set_phase`)."""
        if any(stance):
            return not self.weld
        return self.cfg.yaw_hold == "always"

    def set_phase(
        self, stance: tuple[bool, bool] | np.ndarray, model: mujoco.MjModel | None = None
    ) -> None:
        """Servo set-up for a contact phase: which servos act.

        A stance foot's ankle y servo is off (the ankle is passive and the pinned toe sets it,
        Fig 8b). The GRM servo on root_yaw (the external yaw moment at the head) is off in a
        ``weld`` stance (the ground holds the yaw through the foot) and in flight when
        ``yaw_hold="stance"``.
        """
        m = self.model if model is None else model
        gain, bias = self.phase_gains(stance)
        m.actuator_gainprm[:] = gain
        m.actuator_biasprm[:] = bias

    def phase_gains(self, stance: tuple[bool, bool] | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``actuator_gainprm`` and ``actuator_biasprm`` of a contact phase (:meth:`set_phase`)."""
        key = (bool(stance[0]), bool(stance[1]))
        if key not in self._phase_cache:
            gain, bias = (a.copy() for a in self._gains)
            off = [] if self.head_holds_yaw(key) else [self.yaw_act]
            off += [self.ankle_y_act[i] for i in range(2) if key[i]]
            if self.weld:
                off += [self._weld_passive[i] for i in range(2) if key[i]]
                brace = [a for i in range(2) if key[i] for a in self._weld_brace[i]]
                gain[brace, 0] = self._weld_kp[brace]
                bias[brace, 1] = -self._weld_kp[brace]
                bias[brace, 2] = -self._weld_kv[brace]
            gain[off] = 0.0
            bias[off] = 0.0
            self._phase_cache[key] = (gain, bias)
        return self._phase_cache[key]

    def implicit_share(
        self, stance: np.ndarray, qvel: np.ndarray, qacc: np.ndarray
    ) -> np.ndarray:  # fmt: skip
        """What the integrator takes off each servo force over a step (N m), (n, nu).

        MuJoCo's implicit integrators apply a position servo's force at the state the step
        ends in, not the one it starts in (``actuator_force`` and ``mj_inverse`` give the
        latter): ``discrete`` evaluates kp (ctrl - l) - kv l' at (q + h v', v'),
        ``implicitfast`` and ``implicit`` the damping at v' = v + h a. The force that acts
        over the step (and moves the body) is the start force less
        ``kp h (l' + h l'') + kv h l''`` (``discrete``) or ``kv h l''``; with Euler nothing.
        These acting forces do not depend on the integrator (to 0.5 % for the published
        gait) where the start forces of ``discrete`` are up to twice them, so every torque
        and cost of this package is an acting one.

        Args:
            stance: Stance flags per step (n, 2): the servo set-up of each step.
            qvel: Velocities at the steps' start (n, nv).
            qacc: The steps' accelerations, (v' - v) / h (n, nv).
        """
        h = self.dt
        integ = self.integrator.lower()
        share = np.zeros((len(qvel), self.model.nu))
        if integ == "euler":
            return share
        lv = qvel[:, self.hinge_dof] @ self.act_map.T
        la = qacc[:, self.hinge_dof] @ self.act_map.T
        codes = np.asarray(stance, dtype=int) @ np.array([1, 2])
        for code in np.unique(codes):
            rows = codes == code
            gain, bias = self.phase_gains((bool(code & 1), bool(code & 2)))
            kp, kv = gain[:, 0], -bias[:, 2]
            share[rows] = kv * h * la[rows]
            if integ == "discrete":
                share[rows] += kp * h * (lv[rows] + h * la[rows])
        return share

    # --------------------------------------------------------------- inverse
    def joint_torques(
        self, qfrc: np.ndarray, share: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
        """Split ``mj_inverse``'s generalized forces into joint torques and the GRM.

        ``share`` (:meth:`implicit_share`, per actuator) is taken off first, so that the
        torques are those that act over each step. Only the GRM acts on root_yaw (q3), so the
        GRM is qfrc[q3] over its coefficient there; the joint torques are what is left once
        the GRM's share (its coefficients on q3 and, for ``grm_at="pelvis"``, on the waist)
        is taken away.

        Returns:
            ``tau`` (n, nv), joint torques (N m; zero on the slides and on q3), and ``grm``
            (n,), the GRM servo's moment at the head (N m).
        """
        qfrc = qfrc.copy()
        if share is not None:
            qfrc[:, self.hinge_dof] -= share @ self.act_map
        q3 = self.hinge_names.index("root_yaw")
        grm = qfrc[:, self.hinge_dof[q3]] / self.grm_map[q3]
        tau = qfrc.copy()
        tau[:, self.hinge_dof] -= np.outer(grm, self.grm_map)
        tau[:, self.slide_dof] = 0.0
        return tau, grm

    def inverse(self, run: GaitRun) -> tuple[np.ndarray, np.ndarray]:
        """Inverse dynamics over the measured window (Eqs 10-20) with ``mj_inverse``.

        The window is split into contiguous blocks, one per thread (``mj_inverse`` releases
        the GIL), each with its own copy of the model: the discrete-time inverse of the
        implicit integrators depends on the servos' damping, so each block switches the servo
        set-up (:meth:`set_phase`) with the contact phase as the forward run did.

        Returns:
            ``qfrc_inverse`` (nwindow, nv): generalized forces that must act (N m; N for the
            slides, ideally zero), ``grf`` (nwindow, 2, 3): the reaction force on each hind
            foot (N, world frame; zero in swing) and ``foot_moment`` (nwindow, 2, 3): the
            ground's moment on each hind foot about its toe (N m, world frame; zero in swing
            and in a ``connect`` stance). :meth:`joint_torques` splits the first.
        """
        w = run.window
        n = w.stop - w.start
        tau = np.zeros((n, self.model.nv))
        grf = np.zeros((n, 2, 3))
        moment = np.zeros((n, 2, 3))
        cuts = np.linspace(0, n, len(self._inv) + 1).astype(int)
        blocks = [(mm, d, a, b) for (mm, d), a, b in zip(self._inv, cuts[:-1], cuts[1:],
                                                         strict=True)]  # fmt: skip
        list(self._pool.map(lambda blk: self._inverse_block(run, *blk, tau, grf, moment),
                            blocks))  # fmt: skip
        return tau, grf, moment

    def _inverse_block(
        self, run: GaitRun, m: mujoco.MjModel, d: mujoco.MjData, a: int, b: int,
        tau: np.ndarray, grf: np.ndarray, moment: np.ndarray,
    ) -> None:  # fmt: skip
        m.body_pos[:] = self.model.body_pos
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_SENSOR)  # not read here
        k0 = run.window.start
        mujoco.mj_resetData(m, d)
        phase = None
        for r in range(a, b):
            k = k0 + r
            d.qpos[:] = run.qpos[k]
            d.qvel[:] = run.qvel[k]
            d.qacc[:] = run.qacc[k]
            st = (bool(run.stance[k, 0]), bool(run.stance[k, 1]))
            if st != phase:  # servos and equalities change only at contact switches
                phase = st
                self.set_phase(st, m)
                d.eq_active[self.eq] = st
                d.eq_active[self.eq_twist] = [v and self.weld for v in st]
                d.mocap_pos[self.mocap] = run.anchors[k]
                d.mocap_quat[self.mocap] = run.anchor_quat[k]
            mujoco.mj_inverse(m, d)
            tau[r] = d.qfrc_inverse
            if any(st):
                grf[r], moment[r] = self.foot_wrench(m, d)

    def foot_wrench(self, m: mujoco.MjModel, d: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """The ground's force (N) and moment about the toe (N m) on each hind foot, world frame.

        From the stance equalities' forces in ``d`` (after ``mj_forward`` or ``mj_inverse``):
        each ``connect`` row triple is the force on its foot site. The toe's and the lateral
        point's forces add up to the GRF; the lateral point's force about the toe is the moment
        (along the line between the two points it has none: that component of the pair is the
        solver's, not the ground's).
        """
        force = np.zeros((2, 3))
        moment = np.zeros((2, 3))
        rows = np.flatnonzero(d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)
        ids = d.efc_id[rows]
        for i in range(2):
            f_toe = d.efc_force[rows[ids == self.eq[i]]]
            if f_toe.size == 0:
                continue
            force[i] = f_toe
            f_lat = d.efc_force[rows[ids == self.eq_twist[i]]]
            if f_lat.size:
                force[i] += f_lat
                arm = d.site_xpos[self.lateral_site[i]] - d.site_xpos[self.toe_site[i]]
                moment[i] = np.cross(arm, f_lat)
        return force, moment
