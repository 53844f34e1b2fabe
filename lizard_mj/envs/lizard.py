"""dm_control tasks on the 33-DOF lizard (same MJCF, servos and stance contacts as the gait model).

In the style of ``dm_control/suite/swimmer.py``: a :class:`Physics` subclass with named
feature methods, :class:`base.Task` subclasses, and factory functions (:func:`run`,
:func:`undulate`) in a :class:`~dm_control.utils.containers.TaggedTasks` suite that return a
:class:`dm_control.rl.control.Environment`.

* ``run``: the actions are position targets (rad) for the 30 servoed joints q4..q33 (waist,
  tail, fore and hind legs); the pelvis yaw follows 20 deg sin(2 pi t / T), as in the paper:
  through the welded stance foot on the ground, through the GRM servo on q3 in flight. The
  targets reach the servos through a first-order activation filter (3 ms, a muscle's
  activation time) that is MuJoCo actuator dynamics
  (``dyntype="filterexact"``), as flybody does. Reward: forward speed near 4 m/s times a
  squared-torque term, in [0, 1].
* ``undulate``: the actions are the waist and tail targets only; the legs follow a sine gait
  (default: the ``optimum`` preset, the CMA-ES optimum of ``lizard-mj optimize``). Over a
  control step the targets follow the parabola through the last three actions, and the
  servos get that path's rate as their rate reference, as the gait model's servos get the
  sine's. Reward: the same product.

Stance contacts behave as in :class:`~lizard_mj.biomech.sim.GaitSim` and use its public
mechanics (:meth:`~lizard_mj.biomech.sim.GaitSim.initial_state`,
:meth:`~lizard_mj.biomech.sim.GaitSim.switch_stance` with its impact,
:meth:`~lizard_mj.biomech.sim.GaitSim.set_phase`):
a hind foot that lands is welded where it is (``undulate``: two ``connect`` equalities to a
mocap anchor turned as the foot; it keeps its place, heading and roll and pitches about the
toe; its ankle y and z servos go passive and the rest of its leg braces) or pinned at the toe
(``run``, whose random whole-body targets would drive a welded leg's light segments against
the weld), with a plastic, braced impact.
In ``undulate`` the stance schedule is the gait plan's (kinematic, as in the gait model); in
``run`` the gait model's rule is applied to the live state after every physics step: a hind
foot is in stance while
its toe, with the foot in the swing posture (135 deg), would be at or below the ground, i.e.
while its ankle is lower than that foot's drop.

Everything that decides the next step lives in ``MjData``: the plan's clock is
``data.time``, the stance is ``eq_active`` with the anchors in ``mocap_pos`` and
``mocap_quat``, the ``undulate`` action history and the servo forces of the last step are
``userdata`` and the ``run`` activation filter is ``act``; the
servo set-up of a contact phase is re-derived from ``eq_active`` before each step. So
``physics.copy()`` steps like the original and ``get_state()`` / ``set_state()`` (all of
``mjSTATE_INTEGRATION`` by default) round-trip bit for bit. A control step's physics steps
(0.5 ms = 50 steps of 1e-5 s) run through :func:`mujoco.rollout.rollout`, split only at
contact switches, which happen at the exact physics step they would in a step-by-step loop.
"""

from __future__ import annotations

import collections
import dataclasses
import functools
import math
from dataclasses import dataclass

import mujoco
import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.mujoco import wrapper
from dm_control.rl import control
from dm_control.suite import base
from dm_control.utils import containers, rewards
from mujoco import rollout

from lizard_mj import paper
from lizard_mj.biomech.gait import GaitConfig, GaitParams, preset
from lizard_mj.biomech.model import COST_JOINTS, INTEGRATORS, MORPHOLOGIES, SIDES, make_spec
from lizard_mj.biomech.sim import CONTROL_SPEC, GaitSim
from lizard_mj.mjutil import set_integration

_CONTROL_TIMESTEP = 5e-4  # s
_DEFAULT_TIME_LIMIT = 0.3  # s: 10 strides
TARGET_SPEED = paper.RUN_SPEED  # m/s, section 4
#: Scale of the squared-torque term (N^2 m^2): reward factor exp(-sum tau^2 / scale).
TORQUE_SCALE = 0.4
#: Servo strength: this many times the largest torque the authors' and the task's gait need.
STRENGTH = 3.0
#: How far (rad) beyond the gait's own range of a joint its action may go.
ACTION_MARGIN = math.radians(15.0)
#: Initial joint angle noise (rad, uniform) that makes episodes differ by seed.
_INIT_NOISE = 0.02

_S = mujoco.mjtState
#: What ``get_state`` / ``set_state`` carry by default: everything that decides the next step.
STATE_SIG = int(_S.mjSTATE_INTEGRATION)
_FULL = int(_S.mjSTATE_FULLPHYSICS)
#: The inputs a rollout sets per step: the gait model's (ctrl, eq_active, mocap_pos,
#: mocap_quat).
_INPUTS = CONTROL_SPEC

SUITE = containers.TaggedTasks()


@dataclass(frozen=True)
class Setup:
    """What a :class:`Physics` runs (not where it is: that is all in ``MjData``).

    Attributes:
        gait: The sine gait of the legs and the stance plan (rad).
        controlled: Actuators the agent drives (names).
        schedule: ``plan`` (the gait plan's stance) or ``events`` (the stance rule on the
            live state).
        stance: Stance contact of the gait model (``weld``, the default, or ``connect``).
        rate_reference: Controlled servos get the target path's rate as their rate reference.
        activation_s: Time constant of the controlled servos' activation filter (s); 0: none.
        substeps: Physics steps of one control step (the span of an action's target path).
    """

    gait: GaitParams
    controlled: tuple[str, ...]
    schedule: str = "plan"
    stance: str = "weld"
    rate_reference: bool = True
    activation_s: float = 0.0
    substeps: int = 50


def _gait_sim(stance: str = "weld") -> GaitSim:
    """The gait model the environments use: paper morphology, 2 periods, no inverse pool."""
    return GaitSim(MORPHOLOGIES["paper"], GaitConfig(periods=2, stance=stance), nthread=1)


@functools.lru_cache(maxsize=16)
def _peak_forces(gait: GaitParams, stance: str = "weld") -> np.ndarray:
    """Largest |servo force| of each actuator over a 2-period run of ``gait`` (N m).

    Cached: every environment of the same gait would run the same simulation again.
    """
    out = np.abs(_gait_sim(stance).run(gait, inverse=False).actuator_force).max(axis=0)
    out.setflags(write=False)
    return out


def _compile(sim: GaitSim, setup: Setup) -> mujoco.MjModel:
    """The task's model: the gait model's, with what the task adds.

    The activation filter of the controlled servos, slots for the action history and the
    servo forces of the last step (``userdata``) and hind-foot position sensors for the
    stance rule.
    """
    tau = setup.activation_s
    filt = tuple((n, tau) for n in setup.controlled) if tau else ()
    spec = make_spec(sim.morph, activation_filter=filt)
    set_integration(spec, sim.integrator, None, INTEGRATORS)
    spec.nuserdata = 3 * len(setup.controlled) + 1 + sim.model.nu
    for s in SIDES:
        spec.add_sensor(name=f"hind_{s}_foot_pos", type=mujoco.mjtSensor.mjSENS_FRAMEPOS,
                        objtype=mujoco.mjtObj.mjOBJ_XBODY, objname=f"hind_{s}_foot")  # fmt: skip
    m = spec.compile()
    m.opt.timestep = sim.model.opt.timestep
    m.opt.enableflags = sim.model.opt.enableflags
    return m


class Physics(dm_mujoco.Physics):
    """The lizard's physics: named features and the gait model's stance contacts.

    Build with :meth:`make`. :meth:`step` runs its physics steps in rollouts between contact
    switches; a step of ``n`` physics steps spans ``n / substeps`` of the current action's
    target path.
    """

    @classmethod
    def make(cls, setup: Setup) -> Physics:
        """Physics of the paper morphology for ``setup``."""
        sim = _gait_sim(setup.stance)
        plan = sim.plan(setup.gait)
        m = _compile(sim, setup)
        # An action's target path spans one control step of the model's physics steps.
        setup = dataclasses.replace(setup, substeps=round(_CONTROL_TIMESTEP / m.opt.timestep))
        m.body_pos[sim.root][2] = plan.hip_height
        _limit_strength(m, [setup.gait, preset("authors")], setup.stance)
        physics = cls.from_model(wrapper.MjModel(m))
        physics._configure(sim, plan, setup)
        return physics

    def copy(self, share_model: bool = False) -> Physics:
        """A copy that steps like this one (the configuration is shared, the state copied)."""
        new = super().copy(share_model=share_model)
        new._configure(self.sim, self.plan, self.setup)
        return new

    def get_state(self, sig: int | None = None) -> np.ndarray:
        """The state that decides the next step (``mjSTATE_INTEGRATION`` unless ``sig``)."""
        return super().get_state(STATE_SIG if sig is None else sig)

    def set_state(self, physics_state: np.ndarray, sig: int | None = None) -> None:
        """Restore :meth:`get_state`'s vector (or ``sig``'s), servo set-up included."""
        super().set_state(physics_state, STATE_SIG if sig is None else sig)
        self._sync()

    def _configure(self, sim: GaitSim, plan, setup: Setup) -> None:
        """Static set-up: indices and the plan's servo inputs (nothing that changes in a run)."""
        self.sim, self.plan, self.setup = sim, plan, setup
        m = self.model.ptr
        self._act = {m.actuator(i).name: i for i in range(m.nu)}
        self._cost_act = np.array([self._act[j] for j in COST_JOINTS])
        self._yaw, self._waist = self._act["root_yaw"], self._act["waist"]
        self._plan_q = plan.q @ sim.act_map.T  # planned actuator positions (rad)
        self._plan_ctrl = self._plan_q + sim.servo_lead * (plan.qd @ sim.act_map.T)
        self._ctrl_idx = np.array([self._act[n] for n in setup.controlled], dtype=int)
        # Per servo: twice its fastest rate in the gait, at least 20 rad/s (rad/s).
        self._rate_cap = np.maximum(2.0 * np.abs(plan.qd @ sim.act_map.T).max(axis=0), 20.0)
        self._dt = float(m.opt.timestep)
        self._n_period = sim.n_period
        nc = len(setup.controlled)
        self._ud_target, self._ud_prev, self._ud_prev2 = (slice(i * nc, (i + 1) * nc)
                                                          for i in range(3))  # fmt: skip
        self._ud_k = 3 * nc  # the plan step at which the current action was set
        self._ud_force = slice(3 * nc + 1, 3 * nc + 1 + m.nu)  # servo forces of the last step
        self._actadr = m.actuator_actadr[self._ctrl_idx] if setup.activation_s else None
        self._foot_body = [m.body(f"hind_{s}_foot").id for s in SIDES]
        com_vel = m.sensor("com_vel").id
        self._com_vel = slice(m.sensor_adr[com_vel], m.sensor_adr[com_vel] + 3)
        self._yaw_qpos = [m.jnt_qposadr[m.joint(j).id] for j in ("root_yaw", "waist")]
        self._toe_site = [m.site(f"hind_{s}_toe").id for s in SIDES]
        self._foot_z = [m.sensor_adr[m.sensor(f"hind_{s}_foot_pos").id] + 2 for s in SIDES]
        # How far a hind toe in its swing posture (135 deg, toe forward and down) is below
        # its ankle: the gait model's stance rule compares that toe with the ground.
        self._swing_drop = sim.hind_foot_len * math.sin(sim.cfg.hind_ankle_angle)
        self._nfull = mujoco.mj_stateSize(m, _FULL)  # the rollouts' start state
        self._ninputs = mujoco.mj_stateSize(m, _INPUTS)

    # ------------------------------------------------------------ features
    def forward_speed(self) -> float:
        """Horizontal centre-of-mass velocity along the running direction, +x (m/s)."""
        return float(self.data.sensordata[self._com_vel][0])

    def com_velocity(self) -> np.ndarray:
        """Centre-of-mass velocity (m/s), world frame."""
        return self.data.sensordata[self._com_vel].copy()

    def pelvis_yaw(self) -> float:
        """Yaw of the posterior body (pelvis) relative to the running direction (rad)."""
        a, b = self._yaw_qpos
        return float(self.data.qpos[a] + self.data.qpos[b])

    def toe_heights(self) -> np.ndarray:
        """Height of each hind toe above the ground (m), left then right."""
        return self.data.site_xpos[self._toe_site, 2].copy()

    def stance(self) -> np.ndarray:
        """1.0 for a hind foot pinned to the ground, left then right (``eq_active``)."""
        return self.data.eq_active[self.sim.eq].astype(float)

    def joint_angles(self) -> np.ndarray:
        """Angles of the 31 hinge joints q3..q33 (rad), actuator order."""
        return self.data.actuator_length.copy()

    def joint_velocities(self) -> np.ndarray:
        """Rates of the 31 hinge joints (rad/s), actuator order."""
        return self.data.actuator_velocity.copy()

    def acting_forces(self) -> np.ndarray:
        """The servo forces (N m) that acted over the last physics step, actuator order.

        Kept in ``userdata`` by :meth:`step` (so ``copy`` and ``set_state`` carry them), as
        :meth:`_law_forces` gave them at the end of the step, before a touch-down or lift-off
        changed the servo set-up.
        """
        return self.data.userdata[self._ud_force].copy()

    def _law_forces(self) -> np.ndarray:
        """The servo forces that acted over the step that ended in this state (N m).

        MuJoCo's ``discrete`` integrator applies a servo's force at the state a step ends in
        (:meth:`~lizard_mj.biomech.sim.GaitSim.implicit_share`): the force law at this state
        with the inputs of that step, clamped to the servo's strength. With another integrator
        these are ``actuator_force``.
        """
        m, d = self.model.ptr, self.data.ptr
        if m.opt.integrator != mujoco.mjtIntegrator.mjINT_DISCRETE:
            return d.actuator_force.copy()
        jnt = m.actuator_trnid[:, 0]
        gear = m.actuator_gear[:, 0]
        length = gear * d.qpos[m.jnt_qposadr[jnt]]
        rate = gear * d.qvel[m.jnt_dofadr[jnt]]
        inp = d.ctrl.copy()
        filt = m.actuator_actadr >= 0
        inp[filt] = d.act[m.actuator_actadr[filt]]
        f = (m.actuator_gainprm[:, 0] * inp + m.actuator_biasprm[:, 0]
             + m.actuator_biasprm[:, 1] * length + m.actuator_biasprm[:, 2] * rate)  # fmt: skip
        lim = m.actuator_forcelimited.astype(bool)
        f[lim] = np.clip(f[lim], m.actuator_forcerange[lim, 0], m.actuator_forcerange[lim, 1])
        return f

    def joint_torques(self) -> np.ndarray:
        """Servo torques of q4..q33 (N m) over the last step: the torques of Eq 21."""
        return self.acting_forces()[self._cost_act]

    def squared_torque(self) -> float:
        """Sum of the squared torques of q4..q33 (N^2 m^2), the integrand of Eq 21."""
        return float(np.sum(self.joint_torques() ** 2))

    def grm(self) -> float:
        """The GRM servo's moment on q3 (N m): in flight, and in a ``connect`` stance."""
        return float(self.acting_forces()[self._yaw])

    def gait_phase(self) -> np.ndarray:
        """(sin, cos) of the stride phase 2 pi t / T."""
        w = 2 * math.pi * self.data.time / self.sim.cfg.period
        return np.array([math.sin(w), math.cos(w)])

    def plan_step(self) -> int:
        """Index of the physics step about to run, counted from t = 0 (from ``data.time``)."""
        return round(self.data.time / self._dt)

    def targets(self) -> np.ndarray:
        """The controlled servos' current action: their targets at the control step's end (rad)."""
        return self.data.userdata[self._ud_target].copy()

    # ------------------------------------------------------------ running
    def start(self, noise: np.ndarray) -> None:
        """Put the lizard on the gait plan at t = 0 (COM at 4 m/s), joints offset by ``noise``."""
        m, d = self.model.ptr, self.data.ptr
        self.sim.initial_state(self.plan, d, model=m)
        d.qpos[self.sim.hinge_qpos] += noise
        d.eq_active[:] = 0
        q0 = self._plan_q[0, self._ctrl_idx]
        for part in (self._ud_target, self._ud_prev, self._ud_prev2):
            d.userdata[part] = q0
        d.userdata[self._ud_k] = 0.0
        if self._actadr is not None:
            d.act[self._actadr] = q0
        self._sync()
        mujoco.mj_forward(m, d)
        d.userdata[self._ud_force] = d.actuator_force
        self._switch(self._want(0))  # a foot in stance at t = 0 lands now

    def set_action(self, action: np.ndarray) -> None:
        """Targets (rad) of the controlled servos for the end of the next control step."""
        u = self.data.userdata
        u[self._ud_prev2] = u[self._ud_prev]
        u[self._ud_prev] = u[self._ud_target]
        u[self._ud_target] = action
        u[self._ud_k] = self.plan_step()

    def _sync(self) -> None:
        """Servo set-up of the contact phase that ``eq_active`` holds."""
        self.sim.set_phase(tuple(bool(v) for v in self.data.eq_active[self.sim.eq]),
                           self.model.ptr)  # fmt: skip

    def _down(self, foot_z: np.ndarray) -> np.ndarray:
        """The gait model's stance rule on ankle heights ``foot_z`` (m).

        A hind foot is down while its ankle is no higher than the foot's swing-posture drop,
        i.e. while its toe in the swing posture would touch the ground.
        """
        return foot_z - self._swing_drop <= 0.0

    def _want(self, k: int) -> list[bool]:
        """Stance wanted at plan step ``k``: the plan's, or the rule on the live kinematics."""
        if self.setup.schedule == "plan":
            return [bool(v) for v in self.plan.stance[k % self._n_period]]
        return [bool(v) for v in self._down(self.data.xpos[self._foot_body, 2])]

    def _switch(self, want: list[bool]) -> None:
        """Touch-downs and lift-offs to reach ``want`` (kinematics must be current)."""
        m, d = self.model.ptr, self.data.ptr
        if want == [bool(v) for v in d.eq_active[self.sim.eq]]:
            return
        self.sim.switch_stance(want, d, model=m, robust=True)
        self._sync()

    def _controls(self, nstep: int) -> np.ndarray:
        """Servo inputs of the next ``nstep`` physics steps (nstep, nu)."""
        d, st = self.data, self.setup
        k = self.plan_step()
        ks = (k + np.arange(nstep)) % self._n_period
        ctrl = self._plan_ctrl[ks]
        idx = self._ctrl_idx
        if len(idx) == 0:
            return ctrl
        u = d.userdata
        a2, a1, a0 = u[self._ud_target], u[self._ud_prev], u[self._ud_prev2]
        if self._actadr is not None:
            # The servos act on the filtered targets; the filter runs in MuJoCo (act).
            ctrl[:, idx] = a2
        else:
            # Position along the control step: 0 when the action was set, 1 at its end.
            j = k - u[self._ud_k] + np.arange(-1, nstep)
            s = np.clip((j + 1) / st.substeps, 0.0, 1.0)[:, None]
            if st.rate_reference:  # the parabola through the last three actions
                path = a1 + s * (a2 - a0) / 2 + s * s * (a2 - 2 * a1 + a0) / 2
            else:  # a straight ramp
                path = a1 + s * (a2 - a1)
            # A rate reference no faster than twice the joint's fastest in the gait: random
            # actions must not turn into the lead of a rate the lizard never moves at.
            cap = self._rate_cap[idx]
            rate = np.clip(np.diff(path, axis=0) / self._dt, -cap, cap)
            lead = self.sim.servo_lead[idx] if st.rate_reference else 0.0
            ctrl[:, idx] = path[1:] + lead * rate
        if "waist" in st.controlled:
            # The GRM servo keeps the pelvis on 20 deg sin(wt): root_yaw = pelvis - waist.
            w = list(st.controlled).index("waist")
            waist = ctrl[:, self._waist] if self._actadr is None else self._act_path(w, nstep)
            ctrl[:, self._yaw] = (self._plan_ctrl[ks, self._yaw] + self._plan_ctrl[ks, self._waist]
                                  - waist)  # fmt: skip
        return ctrl

    def _act_path(self, i: int, nstep: int) -> np.ndarray:
        """The filtered target of controlled servo ``i`` at the start of each of ``nstep`` steps.

        MuJoCo's exact filter step (``mju_nextActivation`` for ``filterexact``), operation for
        operation: the same numbers a step-by-step run reads from ``act``.
        """
        tau = self.setup.activation_s
        f = 1 - math.exp(-self._dt / tau)
        c = float(self.data.userdata[self._ud_target][i])
        a = float(self.data.act[self._actadr[i]])
        out = np.empty(nstep)
        for j in range(nstep):
            out[j] = a
            a = a + (c - a) / tau * tau * f
        return out

    def _rollout(self, start: np.ndarray, warm: np.ndarray, inputs: np.ndarray,
                 sensors: bool = False) -> np.ndarray | None:  # fmt: skip
        """Run ``inputs`` from ``start`` in this physics' data; each step's sensors if asked.

        The states along the way are not kept: the data holds the last one.
        """
        m, d = self.model.ptr, self.data.ptr
        n = len(inputs)
        sens = np.empty((1, n, m.nsensordata)) if sensors else None
        rollout.rollout([m], [d], start[None], inputs[None], control_spec=_INPUTS, nstep=n,
                        initial_warmstart=warm[None], state=None, sensordata=sens,
                        skip_checks=True)  # fmt: skip
        return None if sens is None else sens[0]

    def step(self, nstep: int = 1) -> None:
        """``nstep`` physics steps, split only where a foot lands or lifts off."""
        m, d = self.model.ptr, self.data.ptr
        with self.check_invalid_state():
            self._sync()
            ctrl = self._controls(nstep)
            j = 0
            while j < nstep:
                k = self.plan_step()
                start = np.empty(self._nfull)
                mujoco.mj_getState(m, d, start, _FULL)
                warm = d.qacc_warmstart.copy()
                active = [bool(v) for v in d.eq_active[self.sim.eq]]
                n = nstep - j
                flips: list[int] = []
                if self.setup.schedule == "plan":  # the switches are known before the steps
                    after = self.plan.stance[(k + 1 + np.arange(n)) % self._n_period]
                    flips = np.flatnonzero(np.any(after != active, axis=1)).tolist()
                    n = flips[0] + 1 if flips else n
                inputs = np.empty((n, self._ninputs))
                mujoco.mj_getState(m, d, inputs[0], _INPUTS)  # this stance and its anchors
                inputs[1:] = inputs[0]
                inputs[:, : m.nu] = ctrl[j : j + n]
                events = self.setup.schedule == "events"
                sens = self._rollout(start, warm, inputs, sensors=events)
                if events:
                    # Foot heights after each step: the next step's sensors, and for the last
                    # step the kinematics of the state the rollout ended in.
                    mujoco.mj_kinematics(m, d)
                    z = np.vstack([sens[1:, self._foot_z],
                                   d.xpos[self._foot_body, 2][None]])  # fmt: skip
                    flips = np.flatnonzero(np.any(self._down(z) != active, axis=1)).tolist()
                    if flips and flips[0] + 1 < n:  # redo up to that step: exact continuation
                        n = flips[0] + 1
                        self._rollout(start, warm, inputs[:n])
                        mujoco.mj_kinematics(m, d)
                elif flips:
                    mujoco.mj_kinematics(m, d)
                d.userdata[self._ud_force] = self._law_forces()
                if flips:
                    self._switch(self._want(self.plan_step()))
                j += n


def _limit_strength(m: mujoco.MjModel, gaits: list[GaitParams], stance: str = "weld") -> None:
    """Give every servo a force range: its strength.

    ``STRENGTH`` times the largest torque it needs in ``gaits`` (the forward servo forces of a
    2-period run, :func:`_peak_forces`), and at least its force at a 0.1 rad error. The gaits
    run as before (never clipped); a policy cannot ask a 10 g lizard for arbitrary torques.
    """
    peak = np.max([_peak_forces(g, stance) for g in gaits], axis=0)
    limit = np.maximum(STRENGTH * peak, 0.1 * m.actuator_gainprm[:, 0])
    m.actuator_forcelimited[:] = 1
    m.actuator_forcerange[:, 0] = -limit
    m.actuator_forcerange[:, 1] = limit


class _Lizard(base.Task):
    """Common parts of the lizard tasks."""

    #: Actuators the agent drives (names), set by the subclass.
    controlled: tuple[str, ...] = ()
    schedule = "plan"
    stance = "weld"
    rate_reference = True
    activation_s = 0.0

    @classmethod
    def setup(cls, gait: GaitParams) -> Setup:
        """The physics set-up this task runs on."""
        return Setup(gait=gait, controlled=tuple(cls.controlled), schedule=cls.schedule,
                     stance=cls.stance,
                     rate_reference=cls.rate_reference, activation_s=cls.activation_s)  # fmt: skip

    def action_spec(self, physics: Physics):
        """Position targets (rad): the gait's own range of each joint widened by 15 deg.

        Targets anywhere in a joint's full range, changed every 0.5 ms, fling the 0.03 g feet
        into postures where the stiff servos' fastest mode is faster than the 1e-5 s step
        allows; within 15 deg of the gait's range (and with the activation filter and servo
        strength of :class:`Run`) a random policy runs without a warning (a test runs 1,000
        steps).
        """
        from dm_env import specs

        m = physics.model.ptr
        idx = physics._ctrl_idx
        jnt = m.actuator_trnid[idx, 0]
        cols = [physics.sim.hinge_names.index(n) for n in self.controlled]
        q = physics.plan.q[:, cols]
        lo = np.maximum(q.min(axis=0) - ACTION_MARGIN, m.jnt_range[jnt, 0])
        hi = np.minimum(q.max(axis=0) + ACTION_MARGIN, m.jnt_range[jnt, 1])
        return specs.BoundedArray(shape=(len(idx),), dtype=float, minimum=lo, maximum=hi,
                                  name="joint_targets_rad")  # fmt: skip

    def initialize_episode(self, physics: Physics) -> None:
        """Start on the gait at t = 0 (4 m/s), joint angles jittered by the task's seed."""
        noise = self.random.uniform(-_INIT_NOISE, _INIT_NOISE, len(physics.sim.hinge_qpos))
        physics.start(noise)
        super().initialize_episode(physics)

    def before_step(self, action, physics: Physics) -> None:
        """Set the controlled servos' position targets (rad) for the end of this step.

        Raises:
            ValueError: an action of another shape than the action spec's, or not finite.
        """
        a = np.asarray(action, dtype=float)
        if a.shape != (len(self.controlled),):
            raise ValueError(f"action must have shape ({len(self.controlled)},) (one target "
                             f"per controlled joint, rad), got {a.shape}")  # fmt: skip
        if not np.all(np.isfinite(a)):
            raise ValueError("action must be finite")
        physics.set_action(a)

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        """Joint angles and rates, pelvis yaw, COM velocity, toes, stance, phase, torques."""
        obs = collections.OrderedDict()
        obs["joint_angles"] = physics.joint_angles()
        obs["joint_velocities"] = physics.joint_velocities()
        obs["pelvis_yaw"] = np.array([physics.pelvis_yaw()])
        obs["com_velocity"] = physics.com_velocity()
        obs["toe_heights"] = physics.toe_heights()
        obs["stance"] = physics.stance()
        obs["gait_phase"] = physics.gait_phase()
        obs["joint_torques"] = physics.joint_torques()
        return obs

    def get_reward(self, physics: Physics) -> float:
        """Speed near 4 m/s (tolerance, 1 within +-0.2 m/s) x exp(-sum tau^2 / 0.4 N^2 m^2)."""
        speed = rewards.tolerance(physics.forward_speed(), bounds=(3.8, 4.2), margin=2.0,
                                  sigmoid="linear", value_at_margin=0.0)  # fmt: skip
        effort = math.exp(-physics.squared_torque() / TORQUE_SCALE)
        return float(speed * effort)


class Run(_Lizard):
    """Every servoed joint (q4..q33) is an action; the pelvis yaw follows the paper's sine."""

    controlled = COST_JOINTS
    schedule = "events"
    #: The toe alone pinned: random targets on every joint of a welded foot's leg drive its
    #: light segments against the weld (accelerations past 1e10 rad/s^2 within 20 control
    #: steps of uniform random actions; tests/test_envs.py). ``undulate``'s legs follow the
    #: gait and stand on the paper's weld.
    stance = "connect"
    #: Actions reach the servos through a first-order activation filter (s), MuJoCo actuator
    #: dynamics: without it a policy's 0.5 ms target steps over the whole range excite the
    #: stiff hip servos past what the 1e-5 s step resolves.
    activation_s = 3e-3
    #: Pure position servos on the filtered target, kp (q* - q) - kv qdot.
    rate_reference = False


class Undulate(_Lizard):
    """The waist and tail are the actions; the legs follow the sine gait and its stance plan."""

    controlled = ("waist", "tail")
    schedule = "plan"
    activation_s = 0.0
    #: The servos follow the targets' path and its rate, as the gait model's servos follow
    #: the sine and its rate: a sine policy reproduces the gait model's torques.
    rate_reference = True


def _make(task_cls: type[_Lizard], random, gait: GaitParams | None, time_limit: float,
          environment_kwargs: dict | None) -> control.Environment:  # fmt: skip
    if not (isinstance(time_limit, int | float) and math.isfinite(time_limit)
            and time_limit > 0):  # fmt: skip
        raise ValueError(f"time_limit must be a finite number of seconds > 0, got {time_limit!r}")
    physics = Physics.make(task_cls.setup(gait or preset("optimum")))
    return control.Environment(physics, task_cls(random=random), time_limit=time_limit,
                               control_timestep=_CONTROL_TIMESTEP,
                               **(environment_kwargs or {}))  # fmt: skip


@SUITE.add("benchmarking")
def run(time_limit: float = _DEFAULT_TIME_LIMIT, random=None, gait: GaitParams | None = None,
        environment_kwargs: dict | None = None) -> control.Environment:  # fmt: skip
    """All joint targets are actions; reward: 4 m/s with little squared torque."""
    return _make(Run, random, gait, time_limit, environment_kwargs)


@SUITE.add("benchmarking")
def undulate(time_limit: float = _DEFAULT_TIME_LIMIT, random=None,
             gait: GaitParams | None = None,
             environment_kwargs: dict | None = None) -> control.Environment:  # fmt: skip
    """Waist and tail targets are actions, the legs follow ``gait``; same reward as ``run``."""
    return _make(Undulate, random, gait, time_limit, environment_kwargs)
