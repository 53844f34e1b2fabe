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
  close to the rail, 0 takes them away and the yaw too is left to the body and the feet;
  :attr:`FreeSim.free_yaw` takes the GRM servo away at any scale (no moment prescribes yaw);
* :attr:`FreeSim.stance` (:class:`~.compliant.Stance`) can make the planned stance compliant
  (a share of the leg servos' gains) and pressed (the toe planned below the floor); then each
  contact phase of the plan is its own rollout;
* :attr:`FreeSim.balance` (:class:`~.balance.Balance`) closes a loop through the hind legs
  instead of the residuals: every tick the stance leg's targets shift with the trunk's height,
  roll, pitch and speed, the swing leg's hips with its roll, pitch and speed.

A run that tips the trunk past :data:`~lizard_mj.defaults.FREE_FALL_TILT_DEG` in roll or
pitch, or puts a trunk segment on the ground (or an end of one below it), has fallen; it stops
there.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field, replace

import mujoco
import numpy as np
from mujoco import rollout

from lizard_mj import defaults
from lizard_mj.biomech.balance import Balance, Feedback
from lizard_mj.biomech.compliant import Stance, set_phase_gains
from lizard_mj.biomech.gait import GaitConfig, GaitParams
from lizard_mj.biomech.inertias import weld_stance_inertia
from lizard_mj.biomech.mechanics import servo_share
from lizard_mj.biomech.model import (
    INTEGRATORS,
    MORPHOLOGIES,
    SERVO_BANDWIDTH,
    SERVO_DAMPING,
    SIDES,
    TRUNK_HELD,
    Morphology,
    make_spec,
)
from lizard_mj.biomech.sim import GaitSim
from lizard_mj.errors import LizardInputError
from lizard_mj.mjutil import (
    compile_spec,
    on_one_blas_thread,
    set_integration,
    warning_counts,
)

#: What a free run's rollout carries: the full physics state, and the servo inputs.
STATE = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
CTRL = int(mujoco.mjtState.mjSTATE_CTRL)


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
    run (or what there is of it); ``gain_scale`` (n, nu) each step's share of every servo's
    gains where a compliant stance (:class:`~.compliant.Stance`) changed them, else None.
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
    gain_scale: np.ndarray | None = None


class FreeSim:
    """The free-trunk lizard on a floor: a gait of the paper's family run forward.

    Args:
        morph: Sizes and masses.
        cfg: Gait settings (period, periods run, start speed); the stance and yaw-hold
            settings are the rail's, used for its plan and start state.
        integrator: MuJoCo integrator (:data:`~lizard_mj.biomech.model.INTEGRATORS`).
        timestep: Step (s); the model's 1e-5 s when None.
        mu: Friction coefficient of the ground (> 0).
        contact_timeconst: The contact's time constant (s, two steps to
            :data:`~lizard_mj.defaults.FREE_TIMECONST_MAX_S`; a foot pad or a yielding
            ground); the default's (:data:`~lizard_mj.defaults.FREE_GROUND`) when None.
        periods: Periods a free run takes from the rail's state, the last measured (2 to
            1000); the config's when None (the rail's run to its start keeps the config's).
        free_yaw: The GRM servo off at every residual scale: the residuals hold the trunk's
            height, roll and pitch only, and no external moment holds its yaw.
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
        periods: int | None = None,
        free_yaw: bool = False,
    ) -> None:
        self.rail = GaitSim(morph, cfg, integrator=integrator, timestep=timestep)
        if periods is not None:  # the config's own check of a number of periods
            replace(self.rail.cfg, periods=periods).validate()
        self.periods = periods if periods is not None else self.rail.cfg.periods
        self.morph, self.cfg, self.mu = self.rail.morph, self.rail.cfg, float(mu)
        #: The GRM servo off at every residual scale (the yaw left to the body and the feet).
        self.free_yaw = bool(free_yaw)
        spec = make_spec(morph, trunk="free", mu=mu)
        set_integration(spec, integrator, timestep, INTEGRATORS)
        self.model = m = compile_spec(spec)
        self.sole = np.array([m.geom(f"hind_{s}_sole").id for s in SIDES])
        self.floor = m.geom("floor").id
        if contact_timeconst is not None:
            lo, hi = 2 * m.opt.timestep, defaults.FREE_TIMECONST_MAX_S
            if not (math.isfinite(contact_timeconst) and lo <= contact_timeconst <= hi):
                raise LizardInputError(
                    f"contact time constant must be in [{lo:g}, {hi:g}] s (2 steps to a "
                    f"stance), got {contact_timeconst:g}"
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
        self.root = lay.root
        self.origin_q = np.array(
            [m.jnt_qposadr[m.joint(n).id] for n in ("root_x", "root_y", TRUNK_HELD[0])]
        )
        self.yaw_q = int(m.jnt_qposadr[m.joint("root_yaw").id])
        self._trunk_found = np.array(
            [m.sensor_adr[m.sensor(f"{b}_ground").id] for b in ("anterior", "posterior", "tail")]
        )
        names = [m.actuator(a).name for a in range(m.nu)]
        self._act_sensor = np.array(
            [
                m.sensor_adr[m.sensor(f"{a}_torque" if a not in TRUNK_HELD else f"{a}_force").id]
                for a in names
            ]
        )
        # every servo drives one joint with gear 1: its length rate is that DOF's velocity
        if not (
            np.all(m.actuator_trntype == mujoco.mjtTrn.mjTRN_JOINT)
            and np.all(m.actuator_gear[:, 0] == 1.0)
        ):
            raise LizardInputError("the free model's servos must each drive a joint, gear 1")
        self._act_dof = m.jnt_dofadr[m.actuator_trnid[:, 0]]
        self._hind_act = [
            np.array([a for a in range(nu) if m.actuator(a).name.startswith(f"hind_{s}_")])
            for s in SIDES
        ]
        #: The hind legs' stance set-up of the runs (:class:`~.compliant.Stance`; the default:
        #: braced, the toe planned on the floor).
        self.stance = Stance()
        #: A balance feedback through the hind legs (:class:`~.balance.Balance`; None: none).
        self.balance: Balance | None = None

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
        yaw_scale = 0.0 if self.free_yaw else scale
        m.actuator_gainprm[lay.yaw_act] *= yaw_scale
        m.actuator_biasprm[lay.yaw_act] *= yaw_scale
        m.actuator_gainprm[self.residual_act] = self._base_residual[0] * scale
        m.actuator_biasprm[self.residual_act] = self._base_residual[1] * scale

    def start_state(self, params: GaitParams):
        """The rail's plan of the gait and its run's state at its last period's first step.

        Returns the plan, that step ``k0`` and the free model's qpos and qvel there. The
        rail's run stops at ``k0``: the steps before it are those of its whole run, bit for bit.
        """
        params.validate()
        stance = self.stance.validate()
        plan = self.rail.plan(params, stance.depth_m, stance.sweep_phase)
        k0 = self.rail.window.start
        start = self.rail.forward(plan, k0 + 1).start[k0]
        nq, nv = self.rail.model.nq, self.rail.model.nv
        qpos = np.zeros(self.model.nq)
        qvel = np.zeros(self.model.nv)
        qpos[self.qmap] = start[1 : 1 + nq]
        qvel[self.vmap] = start[1 + nq : 1 + nq + nv]
        return plan, k0, qpos, qvel

    @on_one_blas_thread
    def run(
        self, params: GaitParams, *, residual_scale: float = 1.0, periods: int | None = None
    ) -> FreeRun:
        """Run ``params`` for ``periods`` (:attr:`periods` when None) from the rail's state.

        One :func:`mujoco.rollout.rollout` a period; the run stops after the period in which
        it fell, at the step it fell.
        """
        t0 = time.perf_counter()
        plan, k0, qpos0, qvel0 = self.start_state(params)
        return self.run_from(plan, k0, qpos0, qvel0, params, residual_scale, periods, t0)

    def run_from(
        self,
        plan,
        k0: int,
        qpos0: np.ndarray,
        qvel0: np.ndarray,
        params: GaitParams,
        residual_scale: float = 1.0,
        periods: int | None = None,
        t0: float | None = None,
    ) -> FreeRun:
        """Run a plan from a state (qpos, qvel of the free model) at the plan's step ``k0``.

        :meth:`run` starts it on the rail's periodic state; the rail simulator's period and
        hip height must be the plan's (its last run's). :attr:`last_inputs` keeps the start
        state and the servo inputs (for benchmarks).
        """
        t0 = time.perf_counter() if t0 is None else t0
        rm, m, d, lay = self.rail.model, self.model, self.data, self.rail.layout
        m.opt.timestep = rm.opt.timestep  # the gait's own period, if it has one
        m.body_pos[:] = rm.body_pos  # the body plane at the plan's hip height
        self.set_residuals(residual_scale)
        n_period = self.rail.n_period
        nstep = n_period * (periods or self.periods)
        ctrl = np.zeros((nstep, m.nu))
        one = lay.servo_inputs(plan.q, plan.qd)
        ctrl[:, : rm.nu] = one[(k0 + np.arange(nstep)) % n_period]  # residual targets: 0
        mujoco.mj_resetData(m, d)
        d.qpos[:], d.qvel[:] = qpos0, qvel0
        state0 = np.empty(mujoco.mj_stateSize(m, STATE))
        mujoco.mj_getState(m, d, state0, STATE)
        self.last_inputs = (state0, ctrl)
        states = np.empty((nstep, len(state0)))
        sensor = np.empty((nstep, m.nsensordata))
        fell, reason, n = None, "", nstep
        soft = self.stance.validate().stiffness < 1.0
        scale = flags = switch = None
        if soft:  # a compliant stance: a rollout from each switch of the planned stance on
            scale = np.ones((nstep, m.nu))
            base = (m.actuator_gainprm[:, 0].copy(), m.actuator_biasprm[:, 1:3].copy())
            # a period's flags from the run's first step; every period runs from such a step
            flags = plan.stance[(k0 + np.arange(n_period)) % n_period]
            switch = np.flatnonzero((flags[1:] != flags[:-1]).any(axis=1)) + 1
        feedback = tick = None
        if self.balance is not None:  # the stance of every step of the run, as planned
            planned = plan.stance[(k0 + np.arange(nstep)) % n_period]
            feedback = Feedback(self, self.balance, planned, qpos0)
            tick = self.balance.ticks(m.opt.timestep)
        for c0 in range(0, nstep, n_period):
            c1 = min(c0 + n_period, nstep)
            cuts = [c0, c1] if not soft else [c0, *(c0 + switch[switch < c1 - c0]).tolist(), c1]
            if feedback is not None:
                cuts = sorted({*cuts, *range(c0, c1, tick)})
            for a, b in itertools.pairwise(cuts):
                if soft:
                    set_phase_gains(m, base, self._hind_act, flags[a - c0], self.stance, scale[a:b])
                # the solver goes on warm across a cut within a period
                warm = d.qacc_warmstart[None].copy() if a > c0 else None
                start = state0 if a == 0 else states[a - 1]
                if feedback is not None:
                    feedback.shift(a, b, start, ctrl)
                rollout.rollout(
                    [m],
                    [d],
                    start[None],
                    ctrl[None, a:b],
                    control_spec=CTRL,
                    nstep=b - a,
                    state=states[None, a:b],
                    sensordata=sensor[None, a:b],
                    initial_warmstart=warm,
                )
                fell, reason = self._fall(states[a:b], sensor[a:b])
                if fell is not None:
                    fell += a
                    n = fell + 1
                    break
            if fell is not None:
                break
        if soft:
            m.actuator_gainprm[:, 0], m.actuator_biasprm[:, 1:3] = base
            scale = scale[:n]
        return self._record(
            params, residual_scale, state0, states[:n], sensor[:n], fell, reason, t0, scale
        )

    def _fall(self, states: np.ndarray, sensor: np.ndarray) -> tuple[int | None, str]:
        """The first step of a chunk that ends in a fall, and why (None: none)."""
        q = states[:, 1 : 1 + self.model.nq]
        tilt = math.radians(defaults.FREE_FALL_TILT_DEG)
        checks = (
            (~np.isfinite(states).all(axis=1), "the simulation diverged"),
            (sensor[:, self._trunk_found].any(axis=1), "the trunk touched the ground"),
            (
                (np.abs(q[:, self.held_q[1:]]) > tilt).any(axis=1),
                "the trunk tipped past the fall bound",
            ),
        )
        first = [(int(np.argmax(hit)), why) for hit, why in checks if hit.any()]
        return min(first) if first else (None, "")

    def _record(
        self, params, scale, state0, states, sensor, fell, reason, t0, gain_scale=None
    ) -> FreeRun:
        """A :class:`FreeRun` from a rollout's states (after each step) and sensors.

        ``gain_scale`` (n, nu): each step's share of every servo's gains (a compliant stance).
        """
        m = self.model
        n = len(states)
        start = np.concatenate([state0[None], states[:-1]])
        qpos = start[:, 1 : 1 + m.nq]
        qvel = start[:, 1 + m.nq : 1 + m.nq + m.nv]
        after = states[:, 1 + m.nq : 1 + m.nq + m.nv]
        act = sensor[:, self._act_sensor] - self.implicit_share(qvel, after, gain_scale)
        toe = np.stack([self._sensor(sensor, f"hind_{s}_toe") for s in SIDES], axis=1)
        grf = np.zeros((n, 2, 3))
        moment = np.zeros((n, 2, 3))
        for i, side in enumerate(SIDES):
            a = m.sensor_adr[m.sensor(f"hind_{side}_ground").id]
            found = sensor[:, a] > 0
            # the sensor gives the sole's force on the floor: the floor's on the sole is minus it
            f, tq = -sensor[:, a + 1 : a + 4], -sensor[:, a + 4 : a + 7]
            pos = sensor[:, a + 7 : a + 10]
            grf[found, i] = f[found]
            moment[found, i] = np.cross(pos[found] - toe[found, i], f[found]) + tq[found]
        origin = m.body_pos[self.root] + qpos[:, self.origin_q]
        yaw, roll = qpos[:, self.yaw_q], qpos[:, self.held_q[1]]
        fwd = np.stack([np.cos(yaw), np.sin(yaw), np.zeros(n)], axis=1)
        left = np.stack([-np.sin(yaw), np.cos(yaw), np.zeros(n)], axis=1)
        up = np.array([0.0, 0.0, 1.0])
        pitch_axis = np.cos(roll)[:, None] * left + np.sin(roll)[:, None] * up
        return FreeRun(
            params=params,
            residual_scale=scale,
            t=self.dt * np.arange(n),
            qpos=qpos,
            qvel=qvel,
            act_force=act,
            grf=grf,
            foot_moment=moment,
            stance=np.linalg.norm(grf, axis=-1) > 0,
            toe=toe,
            pelvis=self._sensor(sensor, "pelvis"),
            com=self._sensor(sensor, "com"),
            com_vel=self._sensor(sensor, "com_vel"),
            origin=origin,
            axes=np.stack([fwd, pitch_axis], axis=1),
            window=slice(max(0, n - self.rail.n_period), n),
            fell_at=fell,
            fall_reason=reason,
            gain_scale=gain_scale,
            warnings=warning_counts([self.data]),
            wall_s=time.perf_counter() - t0,
        )

    def implicit_share(
        self, qvel: np.ndarray, qvel_after: np.ndarray, gain_scale: np.ndarray | None = None
    ) -> np.ndarray:
        """What the integrator takes off each servo's start force over a step (N m), (n, nu).

        As the rail's :meth:`~lizard_mj.biomech.mechanics.Mechanics.implicit_share`, with the
        free model's own gains (those of the run just made): ``discrete`` applies a servo's
        force at the state the step ends in, so the force that acts over the step is the
        start force (the actuator sensor's) less ``kp h (l' + h l'') + kv h l''``; the
        implicit integrators take off ``kv h l''``, Euler nothing. Without it the braced
        hind ankles' start forces swing from step to step and their squares, not the motion,
        make the Eq 21 cost, in proportion to the step.

        Args:
            qvel: Velocities at the steps' start (n, nv).
            qvel_after: Velocities at their end (n, nv).
            gain_scale: Each step's share of every servo's gains (n, nu), where the run
                changed them (a compliant stance); the model's gains as they are when None.
        """
        m = self.model
        h = float(m.opt.timestep)
        lv = qvel[:, self._act_dof]
        la = (qvel_after[:, self._act_dof] - lv) / h
        kp, kv = -m.actuator_biasprm[:, 1], -m.actuator_biasprm[:, 2]
        if gain_scale is not None:
            kp, kv = kp * gain_scale, kv * gain_scale
        return servo_share(self.rail.integrator, kp, kv, lv, la, h)

    def _sensor(self, sensor: np.ndarray, name: str) -> np.ndarray:
        i = self.model.sensor(name).id
        a, dim = self.model.sensor_adr[i], self.model.sensor_dim[i]
        return sensor[:, a : a + dim].copy()
