"""Contact and servo mechanics of the lizard: start state, stance switches, impact, servo set-up.

Shared by the gait simulator (:class:`~lizard_mj.biomech.sim.GaitSim`) and the dm_control
physics (:mod:`lizard_mj.envs.physics`); every method takes the model and data it works on.

* At a touch-down the foot's anchor (a mocap body) is put exactly where the toe is, turned as
  the foot is, and the stance equalities are switched on; the landing is a plastic impact with
  braced joints (:meth:`Mechanics.impact`). In the ``weld`` stance (the default, the paper's
  Eq 11) the toe and a point beside it on the foot's transverse axis are held: the foot
  neither slides nor turns about the vertical nor rolls, and pitches about the toe as Fig 8
  has it. The stance leg's servos brace with the gains of the whole animal's inertia about
  their axes, its ankle y and z are passive, and the GRM servo at the head is off. In the
  ``connect`` stance the toe alone is pinned and the GRM servo holds the yaw.
* :meth:`Mechanics.implicit_share` is what the implicit integrators take off each servo force
  over a step, so that every torque is the one that acts over the step.
"""

from __future__ import annotations

import mujoco
import numpy as np

from lizard_mj.biomech.gait import GaitConfig
from lizard_mj.biomech.inertias import weld_stance_inertia
from lizard_mj.biomech.layout import Layout
from lizard_mj.biomech.model import SERVO_BANDWIDTH, SERVO_DAMPING
from lizard_mj.biomech.plan import Plan
from lizard_mj.errors import LizardInputError

Stance = tuple[bool, bool]


def servo_share(
    integrator: str, kp: np.ndarray, kv: np.ndarray, lv: np.ndarray, la: np.ndarray, h: float
) -> np.ndarray:
    """What the integrator takes off position servos' start forces over a step (N m).

    ``discrete``: ``kp h (l' + h l'') + kv h l''``; ``implicitfast`` and ``implicit``:
    ``kv h l''``; Euler: nothing (:meth:`Mechanics.implicit_share` says why).

    Args:
        integrator: MuJoCo integrator name (any case).
        kp: Position gains (N m / rad), broadcast against ``lv``.
        kv: Damping gains (N m s / rad), likewise.
        lv: The servos' length rates at the steps' start (n, k).
        la: Their accelerations over the steps (n, k).
        h: The step (s).
    """
    integ = integrator.lower()
    share = np.zeros(np.shape(lv))
    if integ == "euler":
        return share
    share[:] = kv * h * la
    if integ == "discrete":
        share += kp * h * (lv + h * la)
    return share


class Mechanics:
    """The servo set-up of each contact phase and the stance contact events of one model.

    Args:
        model: The model whose servo gains are the base set-up (it is not changed here).
        layout: Its layout.
        cfg: Gait settings (``stance``: ``weld`` or ``connect``; ``yaw_hold``).
        integrator: MuJoCo integrator name (for :meth:`implicit_share`).
        hind_foot_len: Length of the hind foot (m).
        servo_bandwidth: PD servo bandwidth (rad/s) of the braced weld gains.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        layout: Layout,
        cfg: GaitConfig,
        *,
        integrator: str,
        hind_foot_len: float,
        servo_bandwidth: float = SERVO_BANDWIDTH,
    ) -> None:
        self.layout = layout
        self.weld = cfg.stance == "weld"
        self.yaw_hold = cfg.yaw_hold
        self.integrator = integrator
        self.hind_foot_len = hind_foot_len
        self._gains = (model.actuator_gainprm.copy(), model.actuator_biasprm.copy())
        # A welded leg carries the ground's moment to the body: its servos brace with the
        # gains of the whole animal's inertia about their axes where these are the larger
        # (inertias.weld_stance_inertia); its ankle z is passive, as its ankle y is.
        i_weld = weld_stance_inertia(model)
        kp0, kv0 = model.actuator_gainprm[:, 0], -model.actuator_biasprm[:, 2]
        self._weld_kp = np.maximum(kp0, servo_bandwidth**2 * i_weld)
        self._weld_kv = np.maximum(kv0, 2 * SERVO_DAMPING * servo_bandwidth * i_weld)
        self._phase_cache: dict[Stance, tuple[np.ndarray, np.ndarray]] = {}
        self._servo_table: tuple[np.ndarray, np.ndarray] | None = None  # kp, kv by phase code

    # ---------------------------------------------------------------- servos
    def head_holds_yaw(self, stance: Stance | np.ndarray) -> bool:
        """Whether the GRM servo at the head acts in this contact phase (:meth:`phase_gains`)."""
        if any(stance):
            return not self.weld
        return self.yaw_hold == "always"

    def phase_gains(self, stance: Stance | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``actuator_gainprm`` and ``actuator_biasprm`` of a contact phase (read-only arrays).

        A stance foot's ankle y servo is off (the ankle is passive and the pinned toe sets it,
        Fig 8b). The GRM servo (the external yaw moment at the head) is off in a ``weld``
        stance (the ground holds the yaw through the foot) and in flight when
        ``yaw_hold="stance"``; a welded leg's ankle z is off and the rest of it braces.
        """
        key = (bool(stance[0]), bool(stance[1]))
        if key not in self._phase_cache:
            lay = self.layout
            gain, bias = (a.copy() for a in self._gains)
            off = [] if self.head_holds_yaw(key) else [lay.yaw_act]
            off += [lay.ankle_y_act[i] for i in range(2) if key[i]]
            if self.weld:
                off += [lay.ankle_z_act[i] for i in range(2) if key[i]]
                brace = [a for i in range(2) if key[i] for a in lay.weld_brace[i]]
                gain[brace, 0] = self._weld_kp[brace]
                bias[brace, 1] = -self._weld_kp[brace]
                bias[brace, 2] = -self._weld_kv[brace]
            gain[off] = 0.0
            bias[off] = 0.0
            gain.setflags(write=False)
            bias.setflags(write=False)
            self._phase_cache[key] = (gain, bias)
        return self._phase_cache[key]

    def set_phase(self, model: mujoco.MjModel, stance: Stance | np.ndarray) -> None:
        """Write the servo set-up of a contact phase (:meth:`phase_gains`) into ``model``."""
        gain, bias = self.phase_gains(stance)
        model.actuator_gainprm[:] = gain
        model.actuator_biasprm[:] = bias

    def implicit_share(
        self,
        stance: np.ndarray,
        qvel: np.ndarray,
        qacc: np.ndarray,
        h: float,
        cols: np.ndarray | None = None,
    ) -> np.ndarray:
        """What the integrator takes off each servo force over a step (N m), (n, nu).

        MuJoCo's implicit integrators apply a position servo's force at the state the step
        ends in, not the one it starts in (``actuator_force`` and ``mj_inverse`` give the
        latter): ``discrete`` evaluates kp (ctrl - l) - kv l' at (q + h v', v'),
        ``implicitfast`` and ``implicit`` the damping at v' = v + h a. The force that acts
        over the step (and moves the body) is the start force less
        ``kp h (l' + h l'') + kv h l''`` (``discrete``) or ``kv h l''``; with Euler nothing.
        These acting forces hardly depend on the integrator (``mjcf/README.md``), so every
        torque and cost of this package is an acting one.

        Args:
            stance: Stance flags per step (n, 2): the servo set-up of each step.
            qvel: Velocities at the steps' start (n, nv).
            qacc: The steps' accelerations, (v' - v) / h (n, nv).
            h: The step (s).
            cols: Only these actuators' columns (n, len(cols)), the same numbers as theirs
                in the whole; every actuator when None.
        """
        lay = self.layout
        want = np.arange(len(lay.act_names)) if cols is None else np.asarray(cols)
        if lay.act_identity:  # each servo on its own hinge: its columns alone
            lv, la = qvel[:, lay.hinge_dof[want]], qacc[:, lay.hinge_dof[want]]
        else:
            lv = lay.on_actuators(qvel[:, lay.hinge_dof])[:, want]
            la = lay.on_actuators(qacc[:, lay.hinge_dof])[:, want]
        codes = np.asarray(stance, dtype=int) @ np.array([1, 2])
        # each step's gains by its contact phase (code: left 1, right 2), gathered per row
        if self._servo_table is None:
            phases = [self.phase_gains((bool(c & 1), bool(c & 2))) for c in range(4)]
            self._servo_table = (
                np.stack([g[:, 0] for g, _ in phases]),
                np.stack([-b[:, 2] for _, b in phases]),
            )
        kp, kv = (t[:, want][codes] for t in self._servo_table)
        return servo_share(self.integrator, kp, kv, lv, la, h)

    # -------------------------------------------------------------- contacts
    def initial_state(self, m: mujoco.MjModel, d: mujoco.MjData, plan: Plan, speed: float) -> None:
        """Put ``d`` on the plan at t = 0 with the centre of mass moving at ``speed`` (m/s)."""
        lay = self.layout
        mujoco.mj_resetData(m, d)
        d.qpos[lay.hinge_qpos] = plan.q[0]
        d.qvel[lay.hinge_dof] = plan.qd[0]
        mujoco.mj_forward(m, d)
        jac = np.zeros((3, m.nv))
        mujoco.mj_jacSubtreeCom(m, d, jac, lay.root)
        sx, sy = lay.slide_dof
        others = [i for i in range(m.nv) if i not in (sx, sy)]
        # Slides move the COM one to one: solve for the slide rates that give the COM velocity.
        d.qvel[sx] = speed - jac[0, others] @ d.qvel[others]
        d.qvel[sy] = -jac[1, others] @ d.qvel[others]

    def toe_speed(self, m: mujoco.MjModel, d: mujoco.MjData, i: int) -> float:
        """Speed of hind toe ``i`` (m/s); the kinematics of ``d`` must be current."""
        v = np.zeros(6)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, int(self.layout.toe_site[i]), v, 0)
        return float(np.linalg.norm(v[3:]))

    def switch_stance(
        self, m: mujoco.MjModel, d: mujoco.MjData, want: list[bool], robust: bool = False
    ) -> tuple[list[int], list[int], tuple[np.ndarray, np.ndarray] | None]:
        """Touch-downs and lift-offs that take the stance (``eq_active``) of ``d`` to ``want``.

        A landing toe's anchor (its mocap body) goes exactly where the toe is, turned as the
        foot is, so the stance equalities start with no error (a toe found a hair below the
        ground at the first stance step stays there, rather than being pulled up by the
        constraint, an impulse that only the solver's stiffness would size); then every
        pinned toe takes the braced plastic impact of :meth:`impact`. The toe's equality holds
        the toe; in a ``weld`` stance the second (``hind_{side}_stance_twist``) holds the
        foot's heading and roll too. A lift-off switches both off. The kinematics of ``d``
        must be current. The servo set-up of the new phase is the caller's
        (:meth:`set_phase`).

        Args:
            m: ``d``'s model.
            d: The data to switch.
            want: Stance wanted for the left and right hind foot.
            robust: As :meth:`impact`.

        Returns:
            ``(landing, pinned, hit)``: the feet that land now, every foot pinned after the
            switch, and :meth:`impact`'s result (None when no foot lands).
        """
        lay = self.layout
        active = [bool(d.eq_active[e]) for e in lay.eq]
        landing = [i for i in range(2) if want[i] and not active[i]]
        for i in range(2):
            if want[i] and not active[i]:
                d.mocap_pos[lay.mocap[i]] = d.site_xpos[lay.toe_site[i]]
                d.mocap_quat[lay.mocap[i]] = d.xquat[lay.foot_body[i]]
                d.eq_active[lay.eq[i]] = 1
                d.eq_active[lay.eq_twist[i]] = int(self.weld)
            elif active[i] and not want[i]:
                d.eq_active[lay.eq[i]] = 0
                d.eq_active[lay.eq_twist[i]] = 0
        pinned = [i for i in range(2) if want[i]]
        hit = self.impact(m, d, pinned, robust=robust) if landing else None
        return landing, pinned, hit

    def impact(
        self, m: mujoco.MjModel, d: mujoco.MjData, active: list[int], robust: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """Plastic touch-down of the pinned toes ``active`` with braced joints.

        The joints hold their rates through the impact (the servos brace, as the paper's
        kinematic stance does); the root slides and the pinned feet's passive ankle y take the
        jump that stops each toe: with F those DOFs, ``M_FF dqdot_F = J_F^T lambda`` and
        ``J dqdot = -J qdot``. In a ``weld`` stance J also holds the rows of the foot's angular
        velocity about its long axis and its normal (the foot stops turning but for its pitch
        about the toe), and F also holds root_yaw (in stance the ground holds the yaw) and each
        pinned foot's passive ankle z. Returns the toe impulses (N s, (k, 3)) and the impulse
        each DOF's joint carries, ``(M dqdot - J^T lambda)`` (N m s; N s on the slides).

        In a singular landing posture (the free DOFs cannot stop every toe velocity
        component) this raises; with ``robust=True`` (the dm_control tasks, whose policies
        may land anyhow) it takes the least-squares impulse with directions weaker than 1e-7
        of the strongest left out (a welded landing's weakest is 8e-5: the light foot's
        passive ankle against the body), and leaves the rest to the stance constraint.
        """
        lay = self.layout
        mujoco.mj_forward(m, d)
        per = 5 if self.weld else 3  # constraint rows per pinned foot
        J = np.zeros((per * len(active), m.nv))
        free = list(lay.slide_dof) + ([lay.yaw_dof] if self.weld else [])
        jr = np.zeros((3, m.nv))
        for r, i in enumerate(active):
            mujoco.mj_jacSite(m, d, J[per * r : per * r + 3], None, int(lay.toe_site[i]))
            free.append(lay.ankle_y_dof[i])  # the passive stance ankle y
            if self.weld:
                mujoco.mj_jacBody(m, d, None, jr, int(lay.foot_body[i]))
                axes = d.xmat[lay.foot_body[i]].reshape(3, 3)[:, [0, 2]].T  # long axis, normal
                # rows as the velocity of a point one foot length out: one unit with the toe's
                J[per * r + 3 : per * r + 5] = self.hind_foot_len * (axes @ jr)
                free.append(lay.ankle_z_dof[i])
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
