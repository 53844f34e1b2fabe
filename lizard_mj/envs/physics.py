"""The dm_control physics of the lizard tasks: the gait model's MJCF, servos and stance contacts.

A :class:`Physics` holds the model's layout (:class:`~lizard_mj.biomech.layout.Layout`), the
contact and servo mechanics (:class:`~lizard_mj.biomech.mechanics.Mechanics`) and the legs'
kinematic plan; nothing of a gait simulator. Its model is compiled with what the task needs
(:func:`compile_task_model`): the controlled servos' activation filter, control ranges and the
servos' strength (:mod:`.strength`), so building one runs no simulation.

Everything that decides the next step lives in ``MjData``: the plan's clock is ``data.time``,
the stance is ``eq_active`` with the anchors in ``mocap_pos`` and ``mocap_quat``, the action
history and the servo forces of the last step are ``userdata`` and the ``run`` activation
filter is ``act``; the servo set-up of a contact phase is re-derived from ``eq_active`` before
each step. So ``copy()`` steps like the original and ``get_state()`` / ``set_state()`` (all of
``mjSTATE_INTEGRATION`` by default) round-trip bit for bit. A control step's physics steps run
through :func:`mujoco.rollout.rollout`, split only at contact switches, which happen at the
exact physics step they would in a step-by-step loop; a closing ``mj_forward`` leaves every
derived quantity (sensors, sites, actuator lengths) consistent with the state, as dm_control's
``legacy_step`` does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.mujoco import wrapper
from mujoco import rollout

from lizard_mj.biomech.gait import GaitConfig, GaitParams
from lizard_mj.biomech.layout import CONTROL_SPEC, Layout
from lizard_mj.biomech.mechanics import Mechanics
from lizard_mj.biomech.model import INTEGRATORS, MORPHOLOGIES, SIDES, make_spec
from lizard_mj.biomech.plan import Plan, make_plan
from lizard_mj.envs.features import Features
from lizard_mj.envs.strength import FORCE_LIMITS
from lizard_mj.mjutil import compile_spec, set_integration

#: Control step (s): one action per 0.5 ms, 50 physics steps of 1e-5 s.
CONTROL_TIMESTEP = 5e-4
#: How far (rad) beyond the gait's own range of a joint its action may go.
ACTION_MARGIN = math.radians(15.0)
#: A controlled servo's target moves no faster than this many times the joint's fastest rate
#: in the gait (and at least :data:`MIN_RATE_CAP`): the action's rate limit.
RATE_FACTOR = 2.0
MIN_RATE_CAP = 20.0  # rad/s
_S = mujoco.mjtState
#: What ``get_state`` / ``set_state`` carry by default: everything that decides the next step.
STATE_SIG = int(_S.mjSTATE_INTEGRATION)
_FULL = int(_S.mjSTATE_FULLPHYSICS)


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
    """

    gait: GaitParams
    controlled: tuple[str, ...]
    schedule: str = "plan"
    stance: str = "weld"
    rate_reference: bool = True
    activation_s: float = 0.0


def action_bounds(lay: Layout, plan: Plan, m: mujoco.MjModel, names: tuple[str, ...]):
    """Each controlled joint's action range (rad): the gait's own range widened by 15 deg.

    Targets anywhere in a joint's full range, changed every 0.5 ms, fling the 0.03 g feet into
    postures where the stiff servos' fastest mode is faster than the 1e-5 s step allows;
    within 15 deg of the gait's range (with the action's rate limit, the activation filter and
    servo strength) no action in the range raises a MuJoCo warning (tests: a random policy
    and bang-bang actions at the bounds).
    """
    cols = [lay.hinge_names.index(n) for n in names]
    jnt = [m.joint(n).id for n in names]
    q = plan.q[:, cols]
    lo = np.maximum(q.min(axis=0) - ACTION_MARGIN, m.jnt_range[jnt, 0])
    hi = np.minimum(q.max(axis=0) + ACTION_MARGIN, m.jnt_range[jnt, 1])
    return lo, hi


def rate_caps(lay: Layout, plan: Plan) -> np.ndarray:
    """Per actuator: twice its fastest rate in the gait, at least 20 rad/s (rad/s)."""
    fastest = np.abs(lay.on_actuators(plan.qd)).max(axis=0)
    return np.maximum(RATE_FACTOR * fastest, MIN_RATE_CAP)


def compile_task_model(setup: Setup) -> tuple[mujoco.MjModel, Layout, GaitConfig, Plan]:
    """The task's model: the gait model's, with what the task adds, and the legs' plan.

    Added: the activation filter of the controlled servos; ``userdata`` slots for the action
    history and the servo forces of the last step; hind-foot position sensors for the stance
    rule; every servo's force range (:data:`~lizard_mj.envs.strength.FORCE_LIMITS`); each
    controlled servo's action range as ``actuator_user`` (lo, hi) and, as its ``ctrlrange``,
    the largest input an action in that range gives it (the target path between three
    actions reaches 1/8 of the range past it, the rate lead ``kv/kp`` times the rate cap
    more). The ranges come from the plan, which is made on the compiled model (kinematics
    only), so they are written into its arrays. The body plane sits at the plan's hip height.
    """
    cfg = GaitConfig(periods=2, stance=setup.stance).validate()
    morph = MORPHOLOGIES["paper"]
    tau = setup.activation_s
    filt = tuple((n, tau) for n in setup.controlled) if tau else ()
    spec = make_spec(morph, activation_filter=filt)
    set_integration(spec, INTEGRATORS[0], None, INTEGRATORS)
    spec.nuserdata = 3 * len(setup.controlled) + 1 + len(spec.actuators)
    spec.nuser_actuator = 2
    for s in SIDES:
        spec.add_sensor(
            name=f"hind_{s}_foot_pos",
            type=mujoco.mjtSensor.mjSENS_FRAMEPOS,
            objtype=mujoco.mjtObj.mjOBJ_XBODY,
            objname=f"hind_{s}_foot",
        )
    m = compile_spec(spec)
    m.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_INVDISCRETE)
    lay = Layout.from_model(m)
    dt = float(m.opt.timestep)
    plan = make_plan(
        m, lay, setup.gait, cfg, dt, round(cfg.period / dt), morph.link("hind_foot")[0]
    )
    limits = np.array([FORCE_LIMITS[setup.stance][n] for n in lay.act_names])
    m.actuator_forcelimited[:] = 1
    m.actuator_forcerange[:] = np.stack([-limits, limits], axis=1)
    idx = [lay.act_names.index(n) for n in setup.controlled]
    lo, hi = action_bounds(lay, plan, m, setup.controlled)
    if setup.rate_reference:  # the path's reach past the actions, then the rate lead
        reach, lead = (hi - lo) / 8, lay.servo_lead[idx] * rate_caps(lay, plan)[idx]
    else:
        reach = lead = np.zeros_like(lo)
    m.actuator_user[idx] = np.stack([lo, hi], axis=1)
    m.actuator_ctrllimited[idx] = 1
    m.actuator_ctrlrange[idx] = np.stack([lo - reach - lead, hi + reach + lead], axis=1)
    m.body_pos[lay.root][2] = plan.hip_height
    return m, lay, cfg, plan


class Physics(Features, dm_mujoco.Physics):
    """The lizard's physics: named features (:class:`.Features`) and the stance contacts.

    Build with :meth:`make`. :meth:`step` runs its physics steps in rollouts between contact
    switches; a step of ``n`` physics steps spans ``n / substeps`` of the current action's
    target path.
    """

    @classmethod
    def make(cls, setup: Setup) -> Physics:
        """Physics of the paper morphology for ``setup``."""
        m, lay, cfg, plan = compile_task_model(setup)
        physics = cls.from_model(wrapper.MjModel(m))
        physics._configure(setup, lay, cfg, plan)
        return physics

    def copy(self, share_model: bool = False) -> Physics:
        """A copy that steps like this one, with a model of its own.

        The servo set-up of a contact phase is written into the model before each step, so
        two physics never share one: ``share_model`` is accepted for dm_control's signature
        and the model is copied all the same.
        """
        del share_model
        new = super().copy(share_model=False)
        new._configure(self.setup, self.layout, self.cfg, self.plan, self.mech)
        return new

    def get_state(self, sig: int | None = None) -> np.ndarray:
        """The state that decides the next step (``mjSTATE_INTEGRATION`` unless ``sig``)."""
        return super().get_state(STATE_SIG if sig is None else sig)

    def set_state(self, physics_state: np.ndarray, sig: int | None = None) -> None:
        """Restore :meth:`get_state`'s vector (or ``sig``'s), servo set-up included.

        Raises:
            ValueError: a state of another size, or one that is not finite.
        """
        sig = STATE_SIG if sig is None else sig
        x = np.asarray(physics_state, dtype=float)
        size = mujoco.mj_stateSize(self.model.ptr, sig)
        if x.shape != (size,):
            raise ValueError(f"physics_state must have shape ({size},), got {x.shape}")
        if not np.all(np.isfinite(x)):
            raise ValueError("physics_state must be finite (it holds a NaN or an infinity)")
        super().set_state(x, sig)
        self._sync()
        self._refresh()

    def _configure(
        self, setup: Setup, lay: Layout, cfg: GaitConfig, plan: Plan, mech: Mechanics | None = None
    ) -> None:
        """Static set-up: indices and the plan's servo inputs (nothing that changes in a run).

        ``mech``: the mechanics of the physics this one copies (built from the model's gains
        as compiled, which a copied model no longer holds).
        """
        self.setup, self.layout, self.cfg, self.plan = setup, lay, cfg, plan
        m = self.model.ptr
        foot = MORPHOLOGIES["paper"].link("hind_foot")[0]
        self.mech = mech or Mechanics(m, lay, cfg, integrator=INTEGRATORS[0], hind_foot_len=foot)
        self._dt = float(m.opt.timestep)
        self._n_period = round(cfg.period / self._dt)
        self.substeps = round(CONTROL_TIMESTEP / self._dt)
        self._plan_q = lay.on_actuators(plan.q)  # planned actuator positions (rad)
        self._plan_ctrl = lay.servo_inputs(plan.q, plan.qd)
        self._ctrl_idx = np.array([lay.act_names.index(n) for n in setup.controlled], dtype=int)
        self._rate_cap = rate_caps(lay, plan)
        self._yaw, self._waist = lay.act_names.index("root_yaw"), lay.act_names.index("waist")
        nc = len(setup.controlled)
        self._ud_target, self._ud_prev, self._ud_prev2 = (
            slice(i * nc, (i + 1) * nc) for i in range(3)
        )
        self._ud_k = 3 * nc  # the plan step at which the current action was set
        self._ud_force = slice(3 * nc + 1, 3 * nc + 1 + m.nu)  # servo forces of the last step
        self._actadr = m.actuator_actadr[self._ctrl_idx] if setup.activation_s else None
        self._foot_z = [lay.sensors[f"hind_{s}_foot_pos"][0] + 2 for s in SIDES]
        # How far a hind toe in its swing posture (135 deg, toe forward and down) is below
        # its ankle: the gait model's stance rule compares that toe with the ground.
        self._swing_drop = self.mech.hind_foot_len * math.sin(cfg.hind_ankle_angle)
        self._nfull = mujoco.mj_stateSize(m, _FULL)  # the rollouts' start state

    # ------------------------------------------------------------ running
    def controlled_actuators(self) -> np.ndarray:
        """Actuator indices of the joints the agent drives, in action order."""
        return self._ctrl_idx.copy()

    def action_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The controlled servos' action range (rad), as the model holds it (``actuator_user``)."""
        user = self.model.ptr.actuator_user[self._ctrl_idx]
        return user[:, 0].copy(), user[:, 1].copy()

    def planned_targets(self, k: int) -> np.ndarray:
        """The gait plan's angles of the controlled joints at plan step ``k`` (rad)."""
        return self._plan_q[k % self._n_period, self._ctrl_idx].copy()

    def plan_step(self) -> int:
        """Index of the physics step about to run, counted from t = 0 (from ``data.time``)."""
        return round(self.data.time / self._dt)

    def targets(self) -> np.ndarray:
        """The controlled servos' current action: their targets at the control step's end (rad)."""
        return self.data.userdata[self._ud_target].copy()

    def start(self, noise: np.ndarray) -> None:
        """Put the lizard on the gait plan at t = 0 (COM at 4 m/s), joints offset by ``noise``."""
        m, d = self.model.ptr, self.data.ptr
        self.mech.initial_state(m, d, self.plan, self.cfg.speed)
        d.qpos[self.layout.hinge_qpos] += noise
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
        self._refresh()

    def set_action(self, action: np.ndarray) -> None:
        """Targets (rad) of the controlled servos for the end of the next control step.

        The target moves at most the servo's rate cap (:func:`rate_caps`) over a control step
        toward the action: the action's rate limit, so that bang-bang actions become a
        triangle wave the servos can follow.
        """
        u = self.data.userdata
        step = self._rate_cap[self._ctrl_idx] * self.substeps * self._dt
        prev = u[self._ud_target].copy()
        u[self._ud_prev2] = u[self._ud_prev]
        u[self._ud_prev] = prev
        u[self._ud_target] = np.clip(action, prev - step, prev + step)
        u[self._ud_k] = self.plan_step()

    def _refresh(self) -> None:
        """Derived quantities (sensors, sites, actuator lengths) of the current state.

        ``mj_forward`` leaves the state as it is but for the solver's warm start, which it
        overwrites; that is put back, so that the next step is the one it would have been.
        """
        m, d = self.model.ptr, self.data.ptr
        warm = d.qacc_warmstart.copy()
        mujoco.mj_forward(m, d)
        d.qacc_warmstart[:] = warm

    def _sync(self) -> None:
        """Servo set-up of the contact phase that ``eq_active`` holds."""
        eq = self.layout.eq
        self.mech.set_phase(self.model.ptr, tuple(bool(v) for v in self.data.eq_active[eq]))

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
        return [bool(v) for v in self._down(self.data.xpos[self.layout.foot_body, 2])]

    def _switch(self, want: list[bool]) -> None:
        """Touch-downs and lift-offs to reach ``want`` (kinematics must be current)."""
        m, d = self.model.ptr, self.data.ptr
        if want == [bool(v) for v in d.eq_active[self.layout.eq]]:
            return
        self.mech.switch_stance(m, d, want, robust=True)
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
            s = np.clip((j + 1) / self.substeps, 0.0, 1.0)[:, None]
            if st.rate_reference:  # the parabola through the last three actions
                path = a1 + s * (a2 - a0) / 2 + s * s * (a2 - 2 * a1 + a0) / 2
            else:  # a straight ramp
                path = a1 + s * (a2 - a1)
            # A rate reference no faster than twice the joint's fastest in the gait: random
            # actions must not turn into the lead of a rate the lizard never moves at.
            cap = self._rate_cap[idx]
            rate = np.clip(np.diff(path, axis=0) / self._dt, -cap, cap)
            lead = self.layout.servo_lead[idx] if st.rate_reference else 0.0
            ctrl[:, idx] = path[1:] + lead * rate
        if "waist" in st.controlled:
            # The GRM servo keeps the pelvis on 20 deg sin(wt): root_yaw = pelvis - waist.
            w = list(st.controlled).index("waist")
            waist = ctrl[:, self._waist] if self._actadr is None else self._act_path(w, nstep)
            ctrl[:, self._yaw] = (
                self._plan_ctrl[ks, self._yaw] + self._plan_ctrl[ks, self._waist] - waist
            )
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

    def _rollout(
        self, start: np.ndarray, warm: np.ndarray, inputs: np.ndarray, sensors: bool = False
    ) -> np.ndarray | None:
        """Run ``inputs`` from ``start`` in this physics' data; each step's sensors if asked.

        The states along the way are not kept: the data holds the last one.
        """
        m, d = self.model.ptr, self.data.ptr
        n = len(inputs)
        sens = np.empty((1, n, m.nsensordata)) if sensors else None
        rollout.rollout(
            [m],
            [d],
            start[None],
            inputs[None],
            control_spec=CONTROL_SPEC,
            nstep=n,
            initial_warmstart=warm[None],
            state=None,
            sensordata=sens,
            skip_checks=True,
        )
        return None if sens is None else sens[0]

    def step(self, nstep: int = 1) -> None:
        """``nstep`` physics steps, split only where a foot lands or lifts off."""
        m, d = self.model.ptr, self.data.ptr
        eq = self.layout.eq
        with self.check_invalid_state():
            self._sync()
            ctrl = self._controls(nstep)
            j = 0
            while j < nstep:
                k = self.plan_step()
                start = np.empty(self._nfull)
                mujoco.mj_getState(m, d, start, _FULL)
                warm = d.qacc_warmstart.copy()
                active = [bool(v) for v in d.eq_active[eq]]
                n = nstep - j
                flips: list[int] = []
                if self.setup.schedule == "plan":  # the switches are known before the steps
                    after = self.plan.stance[(k + 1 + np.arange(n)) % self._n_period]
                    flips = np.flatnonzero(np.any(after != active, axis=1)).tolist()
                    n = flips[0] + 1 if flips else n
                inputs = np.empty((n, self.layout.ncontrol))
                mujoco.mj_getState(m, d, inputs[0], CONTROL_SPEC)  # this stance, its anchors
                inputs[1:] = inputs[0]
                inputs[:, : m.nu] = ctrl[j : j + n]
                events = self.setup.schedule == "events"
                sens = self._rollout(start, warm, inputs, sensors=events)
                if events:
                    # Foot heights after each step: the next step's sensors, and for the last
                    # step the kinematics of the state the rollout ended in.
                    mujoco.mj_kinematics(m, d)
                    feet = d.xpos[self.layout.foot_body, 2]
                    z = np.vstack([sens[1:, self._foot_z], feet[None]])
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
            self._refresh()
