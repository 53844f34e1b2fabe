"""Named features of the lizard's dm_control physics: what the tasks observe and reward."""

from __future__ import annotations

import math

import mujoco
import numpy as np


class Features:
    """Feature methods of :class:`~lizard_mj.envs.physics.Physics` (a mixin over its data).

    The physics provides ``model``, ``data``, ``layout``, ``cfg`` and the ``userdata`` slot
    ``_ud_force`` of the servo forces that acted over the last step.
    """

    def forward_speed(self) -> float:
        """Horizontal centre-of-mass velocity along the running direction, +x (m/s)."""
        return float(self.com_velocity()[0])

    def com_velocity(self) -> np.ndarray:
        """Centre-of-mass velocity (m/s), world frame."""
        return self.layout.sensor(self.data.sensordata, "com_vel").copy()

    def pelvis_yaw(self) -> float:
        """Yaw of the posterior body (pelvis) relative to the running direction (rad)."""
        a, b = self.layout.pelvis_qpos
        return float(self.data.qpos[a] + self.data.qpos[b])

    def toe_heights(self) -> np.ndarray:
        """Height of each hind toe above the ground (m), left then right."""
        return self.data.site_xpos[self.layout.toe_site, 2].copy()

    def stance(self) -> np.ndarray:
        """1.0 for a hind foot pinned to the ground, left then right (``eq_active``)."""
        return self.data.eq_active[self.layout.eq].astype(float)

    def joint_angles(self) -> np.ndarray:
        """Angles of the 31 hinge joints q3..q33 (rad), actuator order."""
        return self.data.actuator_length.copy()

    def joint_velocities(self) -> np.ndarray:
        """Rates of the 31 hinge joints (rad/s), actuator order."""
        return self.data.actuator_velocity.copy()

    def acting_forces(self) -> np.ndarray:
        """The servo forces (N m) that acted over the last physics step, actuator order.

        Kept in ``userdata`` by ``step`` (so ``copy`` and ``set_state`` carry them), as
        :meth:`_law_forces` gave them at the end of the step, before a touch-down or lift-off
        changed the servo set-up.
        """
        return self.data.userdata[self._ud_force].copy()

    def _law_forces(self) -> np.ndarray:
        """The servo forces that acted over the step that ended in this state (N m).

        MuJoCo's ``discrete`` integrator applies a servo's force at the state a step ends in
        (:meth:`~lizard_mj.biomech.mechanics.Mechanics.implicit_share`): the force law at this
        state with the inputs of that step, clamped to the servo's strength. With another
        integrator these are ``actuator_force``.
        """
        m, d = self.model.ptr, self.data.ptr
        if m.opt.integrator != mujoco.mjtIntegrator.mjINT_DISCRETE:
            return d.actuator_force.copy()
        jnt = m.actuator_trnid[:, 0]
        gear = m.actuator_gear[:, 0]
        length = gear * d.qpos[m.jnt_qposadr[jnt]]
        rate = gear * d.qvel[m.jnt_dofadr[jnt]]
        inp = d.ctrl.copy()
        lim_ctrl = m.actuator_ctrllimited.astype(bool)
        inp[lim_ctrl] = np.clip(
            inp[lim_ctrl], m.actuator_ctrlrange[lim_ctrl, 0], m.actuator_ctrlrange[lim_ctrl, 1]
        )
        filt = m.actuator_actadr >= 0
        inp[filt] = d.act[m.actuator_actadr[filt]]
        f = (
            m.actuator_gainprm[:, 0] * inp
            + m.actuator_biasprm[:, 0]
            + m.actuator_biasprm[:, 1] * length
            + m.actuator_biasprm[:, 2] * rate
        )
        lim = m.actuator_forcelimited.astype(bool)
        f[lim] = np.clip(f[lim], m.actuator_forcerange[lim, 0], m.actuator_forcerange[lim, 1])
        return f

    def joint_torques(self) -> np.ndarray:
        """Servo torques of q4..q33 (N m) over the last step: the torques of Eq 21."""
        return self.acting_forces()[self.layout.cost_cols]

    def squared_torque(self) -> float:
        """Sum of the squared torques of q4..q33 (N^2 m^2), the integrand of Eq 21."""
        return float(np.sum(self.joint_torques() ** 2))

    def grm(self) -> float:
        """The GRM servo's moment on q3 (N m): in flight, and in a ``connect`` stance."""
        return float(self.acting_forces()[self.layout.yaw_act])

    def gait_phase(self) -> np.ndarray:
        """(sin, cos) of the stride phase 2 pi t / T."""
        w = 2 * math.pi * self.data.time / self.cfg.period
        return np.array([math.sin(w), math.cos(w)])
