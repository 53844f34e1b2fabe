"""The lizard carrying its own weight: the trunk free in six DOFs, the feet on ground that pushes.

``make_spec(trunk="free")`` frees the trunk's height, roll and pitch, turns MuJoCo's own
frictional contacts on between the floor and a sole box on each hind foot (elliptic cone,
torsional friction) and adds residual servos on the three freed DOFs (OpenSim's residual
reduction; the GRM servo on root_yaw is the fourth). :class:`FreeSim` runs a gait of the
paper's family on it:

* every hinge servo follows the same plan as on the rail (section 3B), with the swing set-up
  at all times: the stance ankle is driven as Fig 8 prescribes, not left passive;
* nothing pins a foot: touch-down and lift-off are the contact's, and the ground can only
  push, within the friction cone;
* the run starts on the rail model's periodic state of the same gait (its last period's
  first step), the held DOFs at their rail values;
* the residual servos (and the GRM servo) act at ``residual_scale`` times their gains: 1 is
  close to the rail, 0 takes them away and the yaw too is left to the body and the feet.

A run that tips the trunk past :data:`~lizard_mj.defaults.FREE_FALL_TILT_DEG` in roll or
pitch, or puts a trunk segment on the ground (or an end of one below it), has fallen; it stops
there.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from lizard_mj import defaults
from lizard_mj.biomech.gait import GaitConfig, GaitParams
from lizard_mj.biomech.model import (
    INTEGRATORS,
    MORPHOLOGIES,
    SERVO_BANDWIDTH,
    SERVO_DAMPING,
    SIDES,
    TRUNK_HELD,
    Morphology,
    make_spec,
    weld_stance_inertia,
)
from lizard_mj.biomech.sim import GaitSim
from lizard_mj.errors import LizardInputError
from lizard_mj.mjutil import compile_spec, set_integration, warning_counts

#: Trunk body ends checked against the ground for a fall: body name, point in its frame.
_TRUNK_ENDS = ("anterior", "posterior", "tail")


@dataclass
class FreeRun:
    """One forward run of the free lizard (per step, at the step's start unless said).

    ``qpos``, ``qvel`` (n, 36); ``act_force`` (n, nu) the servo forces over the step (the
    residual servos last); ``grf`` (n, 2, 3) the ground's force on each hind foot (world
    frame, N); ``foot_moment`` (n, 2, 3) its moment about the toe (N m); ``stance`` (n, 2)
    whether the foot touches; ``toe``, ``pelvis``, ``com``, ``com_vel``, ``origin`` (the
    head, the root body's origin; world frame); ``axes`` (n, 2, 3) root_roll's and
    root_pitch's axes;
    ``fell_at`` the step the run fell at (None: it did not); ``window`` the last whole period
    run (or what there is of it).
    """

    params: GaitParams
    residual_scale: float
    t: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    act_force: np.ndarray
    grf: np.ndarray
    foot_moment: np.ndarray
    stance: np.ndarray
    toe: np.ndarray
    pelvis: np.ndarray
    com: np.ndarray
    com_vel: np.ndarray
    origin: np.ndarray
    axes: np.ndarray
    window: slice
    fell_at: int | None = None
    fall_reason: str = ""
    warnings: dict[str, int] = field(default_factory=dict)
    wall_s: float = 0.0


class FreeSim:
    """The free-trunk lizard on a floor: a gait of the paper's family run forward.

    Args:
        morph: Sizes and masses.
        cfg: Gait settings (period, periods run, start speed); the stance and yaw-hold
            settings are the rail's, used for its plan and start state.
        integrator: MuJoCo integrator (:data:`~lizard_mj.biomech.model.INTEGRATORS`).
        timestep: Step (s); the model's 1e-5 s when None.
        mu: Friction coefficient of the ground (> 0).
        contact_timeconst: The contact's time constant (s, at least two steps); the
            default's (:data:`~lizard_mj.defaults.FREE_GROUND`) when None.
    """

    def __init__(
        self,
        morph: Morphology = MORPHOLOGIES["paper"],
        cfg: GaitConfig | None = None,
        *,
        integrator: str = INTEGRATORS[0],
        timestep: float | None = None,
        mu: float = defaults.FREE_GROUND["mu"],
        contact_timeconst: float | None = None,
    ) -> None:
        self.rail = GaitSim(morph, cfg, integrator=integrator, timestep=timestep)
        self.morph, self.cfg, self.mu = self.rail.morph, self.rail.cfg, float(mu)
        spec = make_spec(morph, trunk="free", mu=mu)
        set_integration(spec, integrator, timestep, INTEGRATORS)
        self.model = m = compile_spec(spec)
        self.sole = np.array([m.geom(f"hind_{s}_sole").id for s in SIDES])
        self.floor = m.geom("floor").id
        if contact_timeconst is not None:
            if not (math.isfinite(contact_timeconst) and contact_timeconst >= 2 * m.opt.timestep):
                raise LizardInputError(
                    f"contact time constant must be >= 2 steps ({2 * m.opt.timestep:g} s), "
                    f"got {contact_timeconst:g}"
                )
            m.geom_solref[[*self.sole, self.floor], 0] = contact_timeconst
        self.contact_timeconst = float(m.geom_solref[self.floor, 0])
        self.data = mujoco.MjData(m)
        rm = self.rail.model
        self.qmap = np.zeros(rm.nq, dtype=int)
        self.vmap = np.zeros(rm.nv, dtype=int)
        for j in range(rm.njnt):
            jf = m.joint(rm.joint(j).name).id
            self.qmap[rm.jnt_qposadr[j]] = m.jnt_qposadr[jf]
            self.vmap[rm.jnt_dofadr[j]] = m.jnt_dofadr[jf]
        self.held_q = np.array([m.jnt_qposadr[m.joint(n).id] for n in TRUNK_HELD])
        self.held_dof = np.array([m.jnt_dofadr[m.joint(n).id] for n in TRUNK_HELD])
        self.tilt_joints = np.array([m.joint(n).id for n in TRUNK_HELD[1:]])
        self.residual_act = np.array([m.actuator(n).id for n in TRUNK_HELD])
        self._base_residual = (
            m.actuator_gainprm[self.residual_act].copy(),
            m.actuator_biasprm[self.residual_act].copy(),
        )
        # A hind leg carries the whole animal: each of its servos (the ankles' too) braces with
        # the gains of the whole animal's inertia about its axis, where these are the larger.
        nu = rm.nu
        i_leg = weld_stance_inertia(m, ankle_y=True)[:nu]
        self._leg_kp = SERVO_BANDWIDTH**2 * i_leg
        self._leg_kv = 2 * SERVO_DAMPING * SERVO_BANDWIDTH * i_leg
        lay = self.rail.layout
        self.trunk_bodies = np.array([m.body(b).id for b in _TRUNK_ENDS])
        self.trunk_geoms = {m.geom(b).id for b in _TRUNK_ENDS}
        self.tail_len = morph.link("body3")[0]
        self.toe_site, self.pelvis_site = lay.toe_site, m.site("pelvis").id
        self.root = lay.root

    @property
    def dt(self) -> float:
        """The step (s) of the last gait run."""
        return float(self.model.opt.timestep)

    def set_residuals(self, scale: float) -> None:
        """Every servo's set-up: the residual and GRM servos at ``scale`` times their gains.

        The rail's swing set-up (every servo on, the ankles driven), the hind legs braced
        with the whole animal's inertia about each joint's axis (they carry its weight).
        """
        if not (math.isfinite(scale) and 0.0 <= scale <= 1.0):
            raise LizardInputError(f"residual scale must be in [0, 1], got {scale}")
        m, mech, lay = self.model, self.rail.mech, self.rail.layout
        gain, bias = mech.phase_gains((False, False))  # every servo on: the swing set-up
        nu = self.rail.model.nu
        kp = np.maximum(gain[:, 0], self._leg_kp)
        kv = np.maximum(-bias[:, 2], self._leg_kv)
        m.actuator_gainprm[:nu] = gain
        m.actuator_biasprm[:nu] = bias
        m.actuator_gainprm[:nu, 0] = kp
        m.actuator_biasprm[:nu, 1] = -kp
        m.actuator_biasprm[:nu, 2] = -kv
        m.actuator_gainprm[lay.yaw_act] *= scale
        m.actuator_biasprm[lay.yaw_act] *= scale
        m.actuator_gainprm[self.residual_act] = self._base_residual[0] * scale
        m.actuator_biasprm[self.residual_act] = self._base_residual[1] * scale

    def start_state(self, params: GaitParams):
        """The rail's run of the gait, and its state at its last period's first step."""
        rail = self.rail.run(params, inverse=False)
        k0 = rail.window.start
        qpos = np.zeros(self.model.nq)
        qvel = np.zeros(self.model.nv)
        qpos[self.qmap] = rail.qpos[k0]
        qvel[self.vmap] = rail.qvel[k0]
        return rail, k0, qpos, qvel

    def run(
        self, params: GaitParams, *, residual_scale: float = 1.0, periods: int | None = None
    ) -> FreeRun:
        """Run ``params`` for ``periods`` (the config's when None) from the rail's state."""
        t0 = time.perf_counter()
        rail, k0, qpos0, qvel0 = self.start_state(params)
        rm, m, d, lay = self.rail.model, self.model, self.data, self.rail.layout
        m.opt.timestep = rm.opt.timestep  # the gait's own period, if it has one
        m.body_pos[:] = rm.body_pos  # the body plane at the plan's hip height
        self.set_residuals(residual_scale)
        plan = rail.plan
        n_period = self.rail.n_period
        nstep = n_period * (periods or self.cfg.periods)
        ctrl = plan.q @ lay.act_map.T + lay.servo_lead * (plan.qd @ lay.act_map.T)
        mujoco.mj_resetData(m, d)
        d.qpos[:], d.qvel[:] = qpos0, qvel0
        nu_rail = rm.nu
        rec = {
            "qpos": np.zeros((nstep, m.nq)),
            "qvel": np.zeros((nstep, m.nv)),
            "act": np.zeros((nstep, m.nu)),
            "grf": np.zeros((nstep, 2, 3)),
            "moment": np.zeros((nstep, 2, 3)),
            "toe": np.zeros((nstep, 2, 3)),
            "pelvis": np.zeros((nstep, 3)),
            "com": np.zeros((nstep, 3)),
            "com_vel": np.zeros((nstep, 3)),
            "origin": np.zeros((nstep, 3)),
            "axes": np.zeros((nstep, 2, 3)),
        }
        jac = np.zeros((3, m.nv))
        tilt = math.radians(defaults.FREE_FALL_TILT_DEG)
        fell, reason = None, ""
        f6 = np.zeros(6)
        k = 0
        for k in range(nstep):
            d.ctrl[:nu_rail] = ctrl[(k0 + k) % n_period]
            d.ctrl[nu_rail:] = 0.0
            rec["qpos"][k], rec["qvel"][k] = d.qpos, d.qvel
            mujoco.mj_step1(m, d)
            rec["toe"][k] = d.site_xpos[self.toe_site]
            rec["pelvis"][k] = d.site_xpos[self.pelvis_site]
            rec["com"][k] = d.subtree_com[self.root]
            rec["origin"][k] = d.xpos[self.root]
            rec["axes"][k] = d.xaxis[self.tilt_joints]
            mujoco.mj_jacSubtreeCom(m, d, jac, self.root)
            rec["com_vel"][k] = jac @ d.qvel
            mujoco.mj_step2(m, d)
            rec["act"][k] = d.actuator_force
            for c in range(d.ncon):
                con = d.contact[c]
                pair = (int(con.geom1), int(con.geom2))
                if self.trunk_geoms.intersection(pair):
                    fell, reason = k, "the trunk touched the ground"
                for i in range(2):
                    if self.sole[i] in pair and self.floor in pair:
                        mujoco.mj_contactForce(m, d, c, f6)
                        frame = con.frame.reshape(3, 3)
                        sign = 1.0 if pair[1] == self.sole[i] else -1.0
                        f = sign * frame.T @ f6[:3]
                        rec["grf"][k, i] += f
                        rec["moment"][k, i] += np.cross(con.pos - rec["toe"][k, i], f)
                        rec["moment"][k, i] += sign * frame.T @ f6[3:]
            q = d.qpos[self.held_q]
            if fell is not None:
                pass
            elif abs(q[1]) > tilt or abs(q[2]) > tilt:
                fell, reason = k, "the trunk tipped past the fall bound"
            elif self._trunk_low(d):
                fell, reason = k, "a trunk segment went below the ground"
            elif not np.isfinite(d.qpos).all():
                fell, reason = k, "the simulation diverged"
            if fell is not None:
                break
        n = k + 1 if fell is not None else nstep
        for key in rec:
            rec[key] = rec[key][:n]
        stance = np.linalg.norm(rec["grf"], axis=-1) > 0
        w0 = max(0, n - n_period)
        return FreeRun(
            params=params,
            residual_scale=residual_scale,
            t=self.dt * np.arange(n),
            qpos=rec["qpos"],
            qvel=rec["qvel"],
            act_force=rec["act"],
            grf=rec["grf"],
            foot_moment=rec["moment"],
            stance=stance,
            toe=rec["toe"],
            pelvis=rec["pelvis"],
            com=rec["com"],
            com_vel=rec["com_vel"],
            origin=rec["origin"],
            axes=rec["axes"],
            window=slice(w0, n),
            fell_at=fell,
            fall_reason=reason,
            warnings=warning_counts([d]),
            wall_s=time.perf_counter() - t0,
        )

    def standing_qpos(self) -> np.ndarray:
        """A posture standing on both hind feet, soles flat on the floor (qpos, 36).

        Hips y at 90 deg (the tibiae hang down), ankles y at 90 deg (each foot flat, toe
        forward), every other joint at zero, the trunk lowered until the soles are 0.05 mm
        above the floor. The centre of mass lies over the feet: between them across, within
        their length along (the hind feet reach forward from the ankles under it).
        """
        m = self.model
        d = mujoco.MjData(m)
        d.qpos[:] = 0.0
        for side in SIDES:
            for joint in ("hip_y", "ankle_y"):
                d.qpos[m.jnt_qposadr[m.joint(f"hind_{side}_{joint}").id]] = math.pi / 2
        m.body_pos[:] = self.rail.model.body_pos
        mujoco.mj_forward(m, d)
        bottom = min(float(d.xpos[m.body(f"hind_{s}_foot").id][2]) for s in SIDES)
        d.qpos[self.held_q[0]] = -bottom + 5e-5
        return d.qpos.copy()

    def stand(self, duration_s: float = 0.2, qpos: np.ndarray | None = None) -> dict:
        """Let the lizard stand: servos hold :meth:`standing_qpos`, nothing else helps.

        No residual servo and no GRM act. Returns, over the last fifth of the run, the feet's
        mean vertical force (N) and the body weight (N), and over all of it the least contact
        normal force (N), the trunk's largest roll and pitch (rad) and MuJoCo's warnings.
        """
        m, d, lay = self.model, self.data, self.rail.layout
        q0 = self.standing_qpos() if qpos is None else qpos
        self.set_residuals(0.0)
        mujoco.mj_resetData(m, d)
        d.qpos[:] = q0
        hinge = np.array([m.jnt_qposadr[m.joint(n).id] for n in lay.hinge_names])
        d.ctrl[: self.rail.model.nu] = lay.act_map @ q0[hinge]
        nstep = round(duration_s / self.dt)
        fz = np.zeros(nstep)
        least, tilt = math.inf, 0.0
        f6 = np.zeros(6)
        for k in range(nstep):
            mujoco.mj_step(m, d)
            for c in range(d.ncon):
                mujoco.mj_contactForce(m, d, c, f6)
                least = min(least, float(f6[0]))
                fz[k] += float((d.contact[c].frame.reshape(3, 3).T @ f6[:3])[2])
            tilt = max(tilt, float(np.abs(d.qpos[self.held_q[1:]]).max()))
        tail = fz[-max(1, nstep // 5) :]
        return {
            "vertical_force_N": float(tail.mean()),
            "body_weight_N": self.morph.total_mass * float(-m.opt.gravity[2]),
            "least_normal_force_N": least,
            "tilt_max_rad": tilt,
            "warnings": warning_counts([d]),
            "qpos": d.qpos.copy(),
        }

    def _trunk_low(self, d: mujoco.MjData) -> bool:
        """Whether a trunk segment's end (its origin, or the tail's tip) is below the ground."""
        z = d.xpos[self.trunk_bodies, 2]
        tip = (
            d.xpos[self.trunk_bodies[-1]] + self.tail_len * d.xmat[self.trunk_bodies[-1]][[0, 3, 6]]
        )
        return bool((z < 0).any() or tip[2] < 0)
