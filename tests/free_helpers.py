"""What the free-trunk tests share: mj_inverse against a free run's recorded servo forces."""

from __future__ import annotations

import copy

import mujoco
import numpy as np


def assert_inverse_reproduces_servo_forces(free, r) -> None:
    """mj_inverse (discrete-time) on ``r``'s motion gives its servos' forces, contacts on.

    mj_inverse gives a servo's force at the step's start; the run records the force that acts
    over the step, the start force less the integrator's share. Where the run changed the
    servo gains step by step (``r.gain_scale``, a compliant stance), the discrete-time inverse
    takes the servos' implicit part from each step's gains.
    """
    after = np.concatenate([r.qvel[1:], r.qvel[-1:]])  # the last row's end is not kept
    start_force = r.act_force + free.implicit_share(r.qvel, after, r.gain_scale)
    m = copy.copy(free.model)
    m.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_INVDISCRETE)
    d = mujoco.MjData(m)
    dof = np.array([m.jnt_dofadr[m.actuator_trnid[a, 0]] for a in range(m.nu)])
    touching = np.flatnonzero(r.stance[:-1].any(axis=1))
    assert len(touching), "the feet never touched"
    steps = [*range(50, len(r.t) - 1, 211), *touching[:: max(1, len(touching) // 20)]]
    peak = np.abs(r.act_force).max()
    kp, bias = m.actuator_gainprm[:, 0].copy(), m.actuator_biasprm[:, 1:3].copy()
    for k in steps:
        if r.gain_scale is not None:
            m.actuator_gainprm[:, 0] = kp * r.gain_scale[k]
            m.actuator_biasprm[:, 1:3] = bias * r.gain_scale[k][:, None]
        d.qpos[:], d.qvel[:] = r.qpos[k], r.qvel[k]
        d.qacc[:] = (r.qvel[k + 1] - r.qvel[k]) / free.dt
        mujoco.mj_inverse(m, d)
        fwd = np.zeros(m.nv)
        np.add.at(fwd, dof, start_force[k])
        assert np.abs(d.qfrc_inverse - fwd).max() < 1e-6 * peak, k
