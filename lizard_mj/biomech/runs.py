"""What a gait run records: its forward run and its inverse dynamics."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from lizard_mj.biomech.gait import GaitParams
from lizard_mj.biomech.plan import Plan


class ForwardRun(NamedTuple):
    """A forward run of ``n`` steps, as :meth:`GaitSim.forward` records it.

    Attributes:
        start: State at each step's start (n, mjSTATE_FULLPHYSICS size).
        after: State at each step's end.
        sensor: Sensor data after each step (n, nsensordata).
        anchors: Stance anchor positions (n, 2, 3).
        anchor_quat: Stance anchor orientations (n, 2, 4).
        control: The rollout inputs (n, CONTROL_SPEC size): servo inputs, eq_active,
            mocap_pos, mocap_quat.
        stance: Stance flags (n, 2).
        touchdowns: One record per touch-down (foot, step, anchor, toe speed and impulses).
        warnings: MuJoCo warnings raised, by name.
    """

    start: np.ndarray
    after: np.ndarray
    sensor: np.ndarray
    anchors: np.ndarray
    anchor_quat: np.ndarray
    control: np.ndarray
    stance: np.ndarray
    touchdowns: list[dict]
    warnings: dict[str, int]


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
