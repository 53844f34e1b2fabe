"""dm_control tasks on the 33-DOF lizard (same MJCF, servos and stance contacts as the gait model).

In the style of ``dm_control/suite/swimmer.py``: a :class:`Physics` subclass with named
feature methods, :class:`base.Task` subclasses, and factory functions (:func:`run`,
:func:`undulate`) that return a :class:`dm_control.rl.control.Environment`.

* ``run``: the actions are position targets (rad) for the 30 servoed joints q4..q33 (waist,
  tail, fore and hind legs); the pelvis yaw follows 20 deg sin(2 pi t / T) through the GRM
  servo on q3, as in the paper. Reward: forward speed near 4 m/s times a squared-torque term,
  in [0, 1].
* ``undulate``: the actions are the waist and tail targets only; the legs follow a sine gait
  (default: the ``optimum`` preset, the CMA-ES optimum of ``lizard-mj optimize``). Reward:
  the same product, so it pays for holding 4 m/s with little squared torque.

Stance contacts behave as in :class:`~lizard_mj.biomech.sim.GaitSim`: a hind toe that lands
is pinned where it is (a ``connect`` equality to a mocap anchor) with a plastic, braced
impact, and its ankle y servo goes passive. In ``undulate`` the stance schedule is the gait
plan's (kinematic, as in the gait model); in ``run`` the gait model's rule is applied to the
live state: a hind foot is in stance while its toe, with the foot in the swing posture (135
deg), would be at or below the ground, i.e. while its ankle is lower than that foot's drop.
The physics step is the model's 1e-5 s; one control step is 0.5 ms (60 a stride).
"""

from __future__ import annotations

import collections
import functools
import math

import mujoco
import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.mujoco import wrapper
from dm_control.rl import control
from dm_control.suite import base
from dm_control.utils import rewards

from lizard_mj.biomech.gait import GaitConfig, GaitParams, preset
from lizard_mj.biomech.model import COST_JOINTS, MORPHOLOGIES, SIDES
from lizard_mj.biomech.sim import GaitSim

_CONTROL_TIMESTEP = 5e-4  # s
_DEFAULT_TIME_LIMIT = 0.3  # s: 10 strides
TARGET_SPEED = 4.0  # m/s, section 4
#: Scale of the squared-torque term (N^2 m^2): reward factor exp(-sum tau^2 / scale).
TORQUE_SCALE = 0.4
#: Servo strength: this many times the largest torque the authors' and the task's gait need.
STRENGTH = 3.0
#: How far (rad) beyond the gait's own range of a joint its action may go.
ACTION_MARGIN = math.radians(15.0)
#: Initial joint angle noise (rad, uniform) that makes episodes differ by seed.
_INIT_NOISE = 0.02

SUITE = {}


def _register(fn):
    SUITE[fn.__name__] = fn
    return fn


def _make(task: base.Task, gait: GaitParams | None, time_limit: float,
          environment_kwargs: dict | None) -> control.Environment:  # fmt: skip
    physics = Physics.make(gait or preset("optimum"))
    return control.Environment(physics, task, time_limit=time_limit,
                               control_timestep=_CONTROL_TIMESTEP,
                               **(environment_kwargs or {}))  # fmt: skip


@_register
def run(time_limit: float = _DEFAULT_TIME_LIMIT, random=None, gait: GaitParams | None = None,
        environment_kwargs: dict | None = None) -> control.Environment:  # fmt: skip
    """All joint targets are actions; reward: 4 m/s with little squared torque."""
    return _make(Run(random=random), gait, time_limit, environment_kwargs)


@_register
def undulate(time_limit: float = _DEFAULT_TIME_LIMIT, random=None,
             gait: GaitParams | None = None,
             environment_kwargs: dict | None = None) -> control.Environment:  # fmt: skip
    """Waist and tail targets are actions, the legs follow ``gait``; same reward as ``run``."""
    return _make(Undulate(random=random), gait, time_limit, environment_kwargs)


def _gait_sim() -> GaitSim:
    """The gait model the environments use: paper morphology, 2 periods, no inverse pool."""
    return GaitSim(MORPHOLOGIES["paper"], GaitConfig(periods=2), nthread=1)


@functools.lru_cache(maxsize=16)
def _peak_forces(gait: GaitParams) -> np.ndarray:
    """Largest |servo force| of each actuator over a 2-period run of ``gait`` (N m).

    Cached: every environment of the same gait would run the same simulation again.
    """
    out = np.abs(_gait_sim().run(gait, inverse=False).actuator_force).max(axis=0)
    out.setflags(write=False)
    return out


class Physics(dm_mujoco.Physics):
    """The lizard's physics: named features and the gait model's stance contacts.

    Build with :meth:`make`. ``step`` runs physics steps one by one so that a touch-down or a
    lift-off happens at the exact step, as in the gait model.
    """

    @classmethod
    def make(cls, gait: GaitParams) -> Physics:
        """Physics of the paper morphology, set up for the sine gait ``gait`` (rad)."""
        sim = _gait_sim()
        cls._limit_strength(sim, [gait, preset("authors")])
        plan = sim.plan(gait)
        sim.model.body_pos[sim.root][2] = plan.hip_height
        physics = cls.from_model(wrapper.MjModel(sim.model))
        physics._setup(sim, plan, gait)
        return physics

    @staticmethod
    def _limit_strength(sim: GaitSim, gaits: list[GaitParams]) -> None:
        """Give every servo a force range: its strength.

        ``STRENGTH`` times the largest torque it needs in ``gaits`` (the forward servo
        forces of a 2-period run, :func:`_peak_forces`), and at least its force at a 0.1 rad
        error. The gaits run as before (never clipped); a policy cannot ask a 10 g lizard for
        arbitrary torques.
        """
        m = sim.model
        peak = np.max([_peak_forces(g) for g in gaits], axis=0)
        limit = np.maximum(STRENGTH * peak, 0.1 * m.actuator_gainprm[:, 0])
        m.actuator_forcelimited[:] = 1
        m.actuator_forcerange[:, 0] = -limit
        m.actuator_forcerange[:, 1] = limit

    def _setup(self, sim: GaitSim, plan, gait: GaitParams) -> None:
        self.sim, self.plan, self.gait = sim, plan, gait
        m = self.model.ptr
        self._act = {m.actuator(i).name: i for i in range(m.nu)}
        self._cost_act = np.array([self._act[j] for j in COST_JOINTS])
        self._plan_ctrl = plan.q @ sim.act_map.T + sim._lead * (plan.qd @ sim.act_map.T)
        self._yaw = self._act["root_yaw"]
        self.schedule = "plan"  # or "events"
        self._plan_q = plan.q @ sim.act_map.T  # planned actuator positions (rad)
        # Per servo: twice its fastest rate in the gait, at least 20 rad/s (rad/s).
        self._rate_cap = np.maximum(2.0 * np.abs(plan.qd @ sim.act_map.T).max(axis=0), 20.0)
        self.targets = self._plan_q[0].copy()  # position targets the task sets (rad)
        self.previous = self.targets.copy()  # the targets of the control step before
        self.previous2 = self.targets.copy()  # and of the one before that
        self.filtered = self.targets.copy()  # the ramped targets after the action filter
        self.action_filter_s = 0.0  # time constant of the first-order action filter (s)
        self.rate_reference = True  # servo rate reference: the target path's rate, or zero
        self.from_plan = np.ones(m.nu, dtype=bool)  # actuators that follow the plan
        self.step_index = 0
        self.active = [False, False]
        self.last_touchdowns: list[int] = []
        self._foot_body = [m.body(f"hind_{s}_foot").id for s in SIDES]
        # How far a hind toe in its swing posture (135 deg, toe forward and down) is below
        # its ankle: the gait model's stance rule compares that toe with the ground.
        self._swing_drop = sim.hind_foot_len * math.sin(sim.cfg.hind_ankle_angle)

    # ------------------------------------------------------------ features
    def forward_speed(self) -> float:
        """Horizontal centre-of-mass velocity along the running direction, +x (m/s)."""
        return float(self.named.data.sensordata["com_vel"][0])

    def com_velocity(self) -> np.ndarray:
        """Centre-of-mass velocity (m/s), world frame."""
        return self.named.data.sensordata["com_vel"].copy()

    def pelvis_yaw(self) -> float:
        """Yaw of the posterior body (pelvis) relative to the running direction (rad)."""
        q = self.named.data.qpos
        return float(q["root_yaw"][0] + q["waist"][0])

    def toe_heights(self) -> np.ndarray:
        """Height of each hind toe above the ground (m), left then right."""
        return np.array([self.named.data.site_xpos[f"hind_{s}_toe", "z"] for s in SIDES])

    def stance(self) -> np.ndarray:
        """1.0 for a hind foot pinned to the ground, left then right."""
        return np.array(self.active, dtype=float)

    def joint_angles(self) -> np.ndarray:
        """Angles of the 31 hinge joints q3..q33 (rad), actuator order."""
        return self.data.actuator_length.copy()

    def joint_velocities(self) -> np.ndarray:
        """Rates of the 31 hinge joints (rad/s), actuator order."""
        return self.data.actuator_velocity.copy()

    def joint_torques(self) -> np.ndarray:
        """Servo torques of q4..q33 (N m): the inverse-dynamics torques of Eq 21."""
        return self.data.actuator_force[self._cost_act].copy()

    def squared_torque(self) -> float:
        """Sum of the squared torques of q4..q33 (N^2 m^2), the integrand of Eq 21."""
        return float(np.sum(self.joint_torques() ** 2))

    def grm(self) -> float:
        """Ground-reaction yaw moment: the GRM servo's torque on q3 (N m)."""
        return float(self.data.actuator_force[self._yaw])

    def gait_phase(self) -> np.ndarray:
        """(sin, cos) of the stride phase 2 pi t / T."""
        w = 2 * math.pi * self.data.time / self.sim.cfg.period
        return np.array([math.sin(w), math.cos(w)])

    # ------------------------------------------------------------ running
    def start(self, noise: np.ndarray) -> None:
        """Put the lizard on the gait plan at t = 0 (COM at 4 m/s), joints offset by ``noise``."""
        m, d = self.model.ptr, self.data.ptr
        self.sim._initial_state(self.plan, d)
        d.qpos[self.sim.hinge_qpos] += noise
        mujoco.mj_forward(m, d)
        self.step_index = 0
        self.active = [False, False]
        self.last_touchdowns = []
        d.eq_active[:] = 0
        self.sim._set_phase((False, False), m)
        self._switch()  # a foot in stance at t = 0 lands now

    def _switch(self) -> None:
        """Touch-downs and lift-offs due at this step (schedule or events)."""
        m, d = self.model.ptr, self.data.ptr
        sim = self.sim
        if self.schedule == "plan":
            want = [bool(v) for v in self.plan.stance[self.step_index % sim.n_period]]
        else:  # the gait model's rule on the live state: the swing-posture toe reaches ground
            mujoco.mj_kinematics(m, d)
            want = [bool(d.xpos[b][2] - self._swing_drop <= 0.0) for b in self._foot_body]
        if want == self.active:
            return
        landing = [i for i in range(2) if want[i] and not self.active[i]]
        if landing and self.schedule == "plan":
            mujoco.mj_kinematics(m, d)  # the toes where they are now
        for i in landing:
            d.mocap_pos[sim.mocap[i]] = d.site_xpos[sim.toe_site[i]]
            d.eq_active[sim.eq[i]] = 1
            self.last_touchdowns.append(i)
        for i in range(2):
            if self.active[i] and not want[i]:
                d.eq_active[sim.eq[i]] = 0
        self.active = want
        if landing:
            sim._impact([i for i in range(2) if want[i]], d, robust=True)
        sim._set_phase(tuple(self.active), m)

    def step(self, nstep: int = 1) -> None:
        """``nstep`` physics steps, with the servo inputs and contact switches of each."""
        m, d = self.model.ptr, self.data.ptr
        with self.check_invalid_state():
            dt = float(m.opt.timestep)
            tau = self.action_filter_s
            alpha = 1.0 if tau <= 0 else 1.0 - math.exp(-dt / tau)
            lead = self.sim._lead if self.rate_reference else 0.0
            for j in range(nstep):
                k = self.step_index % self.sim.n_period
                # Over the control step the targets follow the parabola through the last three
                # actions (from the previous action to this one), then the action filter; the
                # servo's rate reference is that path's rate, so the PD acts on both errors as
                # in the gait model (a sine policy is followed to second order in the step).
                # (Without a rate reference, as in `run`, a straight ramp: no overshoot.)
                s = (j + 1) / nstep
                a0, a1, a2 = self.previous2, self.previous, self.targets
                if self.rate_reference:
                    ramp = a1 + s * (a2 - a0) / 2 + s * s * (a2 - 2 * a1 + a0) / 2
                else:
                    ramp = a1 + s * (a2 - a1)
                new = self.filtered + alpha * (ramp - self.filtered)
                # A rate reference no faster than twice the joint's fastest in the gait: random
                # actions must not turn into the lead of a rate the lizard never moves at.
                rate = np.clip((new - self.filtered) / dt, -self._rate_cap, self._rate_cap)
                self.filtered = new
                ctrl = np.where(self.from_plan, self._plan_ctrl[k], new + lead * rate)
                # The GRM servo keeps the pelvis on 20 deg sin(wt): root_yaw = pelvis - waist.
                w = self._act["waist"]
                ctrl[self._yaw] = self._plan_ctrl[k, self._yaw] + self._plan_ctrl[k, w] - ctrl[w]
                d.ctrl[:] = ctrl
                mujoco.mj_step(m, d)
                self.step_index += 1
                self._switch()
            self.previous2 = self.previous
            self.previous = self.targets.copy()


class _Lizard(base.Task):
    """Common parts of the lizard tasks."""

    #: Actuators the agent drives (names), set by the subclass.
    controlled: tuple[str, ...] = ()

    def __init__(self, random=None) -> None:
        super().__init__(random=random)

    def _indices(self, physics: Physics) -> np.ndarray:
        return np.array([physics._act[n] for n in self.controlled])

    def action_spec(self, physics: Physics):
        """Position targets (rad): the gait's own range of each joint widened by 15 deg.

        Targets anywhere in a joint's full range, changed every 0.5 ms, fling the 0.03 g feet
        into postures where the stiff servos' fastest mode is faster than the 1e-5 s step
        allows; within 15 deg of the gait's range (and with the action filter and servo
        strength of :class:`Run`) a random policy runs without a warning
        (a test runs 1,000 steps).
        """
        from dm_env import specs

        m = physics.model.ptr
        idx = self._indices(physics)
        jnt = m.actuator_trnid[idx, 0]
        cols = [physics.sim.hinge_names.index(n) for n in self.controlled]
        q = physics.plan.q[:, cols]
        lo = np.maximum(q.min(axis=0) - ACTION_MARGIN, m.jnt_range[jnt, 0])
        hi = np.minimum(q.max(axis=0) + ACTION_MARGIN, m.jnt_range[jnt, 1])
        return specs.BoundedArray(shape=(len(idx),), dtype=float, minimum=lo, maximum=hi,
                                  name="joint_targets_rad")  # fmt: skip

    def initialize_episode(self, physics: Physics) -> None:
        """Start on the gait at t = 0 (4 m/s), joint angles jittered by the task's seed."""
        physics.from_plan[:] = True
        physics.from_plan[self._indices(physics)] = False
        noise = self.random.uniform(-_INIT_NOISE, _INIT_NOISE, len(physics.sim.hinge_qpos))
        physics.schedule = self.schedule
        physics.start(noise)
        physics.targets = physics._plan_q[0].copy()
        physics.previous = physics.targets.copy()
        physics.previous2 = physics.targets.copy()
        physics.filtered = physics.targets.copy()
        physics.action_filter_s = self.action_filter_s
        physics.rate_reference = self.rate_reference
        super().initialize_episode(physics)

    def before_step(self, action, physics: Physics) -> None:
        """Set the controlled servos' position targets (rad) for the end of this step.

        Over the step the targets move from the previous action to this one along the
        parabola through the last three actions, and the servo's rate reference is that
        path's rate.
        """
        physics.targets[self._indices(physics)] = np.asarray(action, dtype=float)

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
    #: Actions reach the servos through a first-order filter (s): a muscle's activation
    #: time; without it a policy's 0.5 ms target steps over the whole range excite the
    #: stiff hip servos past what the 1e-5 s step resolves.
    action_filter_s = 3e-3
    #: Pure position servos, kp (q* - q) - kv qdot: a rate reference taken from a random
    #: policy's targets makes the servos violent (the random-policy test diverges).
    rate_reference = False


class Undulate(_Lizard):
    """The waist and tail are the actions; the legs follow the sine gait and its stance plan."""

    controlled = ("waist", "tail")
    schedule = "plan"
    action_filter_s = 0.0
    #: The servos follow the targets' path and its rate, as the gait model's servos follow
    #: the sine and its rate: a sine policy reproduces the gait model's torques.
    rate_reference = True
