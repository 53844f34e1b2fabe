"""The lizard's dm_control task: actions, observations, reward (``dm_control/suite`` style).

One task class, :class:`Lizard`, whose settings are arguments: which servos the agent drives
and how (:class:`~lizard_mj.envs.physics.Setup`); the factories of :mod:`.suite` make
``run`` and ``undulate`` from it.
"""

from __future__ import annotations

import collections
import math

import numpy as np
from dm_control.suite import base
from dm_control.utils import rewards
from dm_env import specs

from lizard_mj import paper
from lizard_mj.envs.physics import Physics, Setup

TARGET_SPEED = paper.RUN_SPEED  # m/s, section 4
#: Half-width of the speed band with full reward (m/s) and the margin to zero reward (m/s).
SPEED_BAND = 0.2
SPEED_MARGIN = 2.0
#: Scale of the squared-torque term (N^2 m^2): reward factor exp(-sum tau^2 / scale).
TORQUE_SCALE = 0.4
#: Initial joint angle noise (rad, uniform) that makes episodes differ by seed.
INIT_NOISE = 0.02
#: The lizard has failed when its centre of mass runs slower than this (m/s): backwards.
STALL_SPEED = 0.0


class Lizard(base.Task):
    """Run at 4 m/s with little squared torque, driving the servos that ``setup`` names.

    Args:
        setup: What the physics runs: the legs' gait, the controlled servos, the stance
            schedule and contact, the servos' rate reference and activation filter.
        random: Seed or ``numpy.random.RandomState`` of the initial joint noise.
        name: The task's name in the suite.
    """

    def __init__(self, setup: Setup, random=None, name: str = "lizard") -> None:
        super().__init__(random=random)
        self.setup = setup
        self.name = name

    @property
    def controlled(self) -> tuple[str, ...]:
        """Actuators the agent drives (names), in action order."""
        return self.setup.controlled

    def action_spec(self, physics: Physics) -> specs.BoundedArray:
        """Position targets (rad) within the model's action range of each controlled servo.

        The range is the gait's own range of each joint widened by 15 deg
        (:func:`~lizard_mj.envs.physics.action_bounds`), compiled into the model.
        """
        lo, hi = physics.action_bounds()
        return specs.BoundedArray(
            shape=lo.shape, dtype=np.float64, minimum=lo, maximum=hi, name="joint_targets_rad"
        )

    def initialize_episode(self, physics: Physics) -> None:
        """Start on the gait at t = 0 (4 m/s), joint angles jittered by the task's seed."""
        noise = self.random.uniform(-INIT_NOISE, INIT_NOISE, len(physics.layout.hinge_qpos))
        physics.start(noise)
        super().initialize_episode(physics)

    def before_step(self, action, physics: Physics) -> None:
        """Set the controlled servos' position targets (rad) for the end of this step.

        Raises:
            ValueError: an action of another shape than the action spec's, or not finite.
        """
        a = np.asarray(action, dtype=float)
        n = len(self.controlled)
        if a.shape != (n,):
            raise ValueError(
                f"action must have shape ({n},) (one target per controlled joint, rad), "
                f"got {a.shape}"
            )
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

    def get_termination(self, physics: Physics) -> float | None:
        """0 (a failed episode: discount 0) once the centre of mass moves backwards, else None.

        On the ``optimum`` legs the reference sines of :mod:`.policies` stay above 1 m/s;
        uniformly random targets fall below 0 within a stride.
        """
        return 0.0 if physics.forward_speed() < STALL_SPEED else None

    def get_reward(self, physics: Physics) -> float:
        """Speed near 4 m/s (tolerance, 1 within +-0.2 m/s) x exp(-sum tau^2 / 0.4 N^2 m^2)."""
        speed = rewards.tolerance(
            physics.forward_speed(),
            bounds=(TARGET_SPEED - SPEED_BAND, TARGET_SPEED + SPEED_BAND),
            margin=SPEED_MARGIN,
            sigmoid="linear",
            value_at_margin=0.0,
        )
        effort = math.exp(-physics.squared_torque() / TORQUE_SCALE)
        return float(speed * effort)
