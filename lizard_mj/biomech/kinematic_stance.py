"""The authors' kinematic stance, as an independent reference for the forward model.

In the authors' code (``docs/authors_code_notes.md``) the body does exactly what the sine
joints and the pinned toe make it do: in stance the root is shifted so that the toe does not
move, in flight the centre of mass coasts. That is the limit of our forward model with
infinitely stiff servos, so its stride is what :class:`lizard_mj.biomech.sim.GaitSim`
should approach as the servo bandwidth grows (``tests/test_biomech.py`` checks it).

Everything here follows from the plan alone, in closed form per phase: in stance the centre
of mass moves by the change of (COM - toe) relative to the root, in flight by its lift-off
velocity times the flight time.
"""

from __future__ import annotations

import numpy as np

from lizard_mj.biomech.fk import batch_com, batch_kinematics


def kinematic_stride(sim, plan) -> dict[str, float]:
    """Stride and speed of the kinematic model for a plan (``GaitSim.plan``).

    Returns:
        ``stride_length_mm`` (centre-of-mass travel per period) and ``speed_m_s``.
    """
    m = sim.model
    n = sim.n_period
    qpos = np.zeros((n, m.nq))
    qpos[:, sim.hinge_qpos] = plan.q
    xpos, xmat = batch_kinematics(m, qpos)
    com = batch_com(m, xpos, xmat)  # relative to the root
    toe = np.zeros((n, 2, 3))
    for i, sid in enumerate(sim.toe_site):
        b = m.site_bodyid[sid]
        toe[:, i] = xpos[:, b] + np.einsum("nij,j->ni", xmat[:, b], m.site_pos[sid])
    stance = plan.stance
    # Walk one period from the start of a stance step, phase by phase (indices wrap).
    start = int(np.flatnonzero(stance[:, 0] & ~np.roll(stance[:, 0], 1))[0])
    k, travelled, v = start, np.zeros(2), None
    steps = 0
    while steps < n:
        feet = np.flatnonzero(stance[k % n])
        end = k
        if feet.size:  # stance: the toe stays put, the root follows
            i = int(feet[0])
            while end - k < n and stance[end % n, i]:
                end += 1
            a, b = k % n, (end - 1) % n
            travelled += (com[b, :2] - toe[b, i, :2]) - (com[a, :2] - toe[a, i, :2])
            pb = (end - 2) % n
            v = ((com[b, :2] - toe[b, i, :2]) - (com[pb, :2] - toe[pb, i, :2])) / sim.dt
            travelled += v * sim.dt  # the step from the last stance sample to the next
        else:  # flight: the centre of mass coasts at its lift-off velocity
            while end - k < n and not stance[end % n].any():
                end += 1
            travelled += v * sim.dt * (end - k)  # and the step onto the next stance
        steps += end - k
        k = end
    stride = float(np.linalg.norm(travelled))
    return {"stride_length_mm": stride * 1e3, "speed_m_s": stride / sim.cfg.period}
