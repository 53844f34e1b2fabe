"""The authors' kinematic stance, as an independent reference for the forward model.

In the authors' code (``docs/authors_code_notes.md``) the body does exactly what the sine
joints and the pinned toe make it do: in stance the root is shifted so that the toe does not
move, in flight the centre of mass coasts. That is the limit of our forward model with
infinitely stiff servos, so its stride is what :class:`lizard_mj.biomech.sim.GaitSim`
should approach as the servo bandwidth grows (``tests/test_biomech.py`` checks it).

Everything here follows from the plan alone, in closed form per phase: in stance the centre
of mass moves by the change of (COM - toe) relative to the root, in flight by its lift-off
velocity times the flight time.

``pin="sliding"`` is the authors' code as it runs (``docs/authors_code_notes.md``): their loop
pins the toe as it would be with the foot in its swing posture (ankle at 135 deg) and the
previous step's yaw, and then draws the foot at its stance angle, so the drawn toe slides by
up to 3 mm per stance and leaves the ground moving backward. That rule reproduces their
stride (``lizard-mj crosscheck``); the fixed pin is the paper's (section 3B, Fig 9: the
tiptoe is fixed while the foot is on the ground) and our default.
"""

from __future__ import annotations

import math

import numpy as np

from lizard_mj.biomech.fk import batch_com, batch_kinematics
from lizard_mj.errors import LizardInputError

#: Stance pins of the kinematic reference: ``fixed`` (the paper's) or ``sliding`` (the
#: authors' code).
PINS = ("fixed", "sliding")


def kinematic_stride(sim, plan, pin: str = "fixed") -> dict[str, float]:
    """Stride and speed of the kinematic model for a plan (``GaitSim.plan``).

    Args:
        sim: The :class:`~lizard_mj.biomech.sim.GaitSim` of the plan.
        plan: Its :class:`~lizard_mj.biomech.sim.Plan`.
        pin: ``fixed`` (the stance toe does not move) or ``sliding`` (the authors' rule,
            :func:`sliding_pin`, run for ``sim.cfg.periods`` periods, the last measured).

    Returns:
        ``stride_length_mm`` (centre-of-mass travel per period) and ``speed_m_s``.
    """
    if pin not in PINS:
        raise LizardInputError(f"pin must be 'fixed' or 'sliding', got {pin!r}")
    if pin == "sliding":
        run = sliding_pin(sim, plan, sim.cfg.periods)
        n = sim.n_period
        stride = float(np.linalg.norm(run["com"][-1, :2] - run["com"][-1 - n, :2]))
        return {"stride_length_mm": stride * 1e3, "speed_m_s": stride / sim.cfg.period}
    m = sim.model
    n = sim.n_period
    qpos = np.zeros((n, m.nq))
    qpos[:, sim.layout.hinge_qpos] = plan.q
    xpos, xmat = batch_kinematics(m, qpos)
    com = batch_com(m, xpos, xmat)  # relative to the root
    toe = np.zeros((n, 2, 3))
    for i, sid in enumerate(sim.layout.toe_site):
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


def sliding_pin(sim, plan, periods: int) -> dict[str, np.ndarray]:
    """The authors' kinematic loop (RunLizard.m) on the plan, step by step, our coordinates.

    Their steps run at t = i T / n, i = 1, 2, ... (our steps 1, 2, ...; a plan is periodic),
    and their first two steps are set, not checked (the body stays at the origin). A hind
    foot is on the ground while its swing-posture toe is at or below the ground, the left
    one first (their ``cont``). In stance the root is moved so that the toe computed with the
    foot in its swing posture and with the previous step's yaw stays where it first touched;
    in flight the centre of mass goes on at the velocity of its last two steps. The centre of
    mass is that of the plan's posture (stance feet at their Fig 8 angle).

    Returns:
        ``com`` (nstep, 3, world, the root's start at the origin), ``cont`` (1 left, -1 right,
        0 flight) and ``root`` (nstep, 2), for ``nstep = periods * n`` steps at t = i T / n.
    """
    m = sim.model
    n = sim.n_period
    nstep = periods * n
    k = np.arange(1, nstep + 1) % n  # their step i is our plan step i (mod n)
    q = np.zeros((n, m.nq))
    q[:, sim.layout.hinge_qpos] = plan.q
    xpos, xmat = batch_kinematics(m, q)
    com_off = batch_com(m, xpos, xmat)[k]  # the final posture's centre of mass, root-relative
    # Swing-posture toes with the previous step's yaw: the ankle turned back about the root
    # axis by this step's yaw change, plus the world-fixed swing foot.
    yaw = plan.q[:, sim.layout.hinge_names.index("root_yaw")]
    dyaw = yaw[k] - yaw[(k - 1) % n]
    c, s = np.cos(-dyaw), np.sin(-dyaw)
    lh = sim.hind_foot_len
    a = sim.cfg.hind_ankle_angle
    foot = np.array([-math.cos(a), 0.0]) * lh  # heading Rz(pi) Ry(a) e_x, horizontal part
    toe_old = np.zeros((nstep, 2, 2))
    root_xy = xpos[k, sim.layout.root, :2]
    _, ankles = sim.leg_frames(q)
    for i, side in enumerate(("left", "right")):
        rel = ankles[("hind", side)][k, :2] - root_xy
        turned = np.stack([c * rel[:, 0] - s * rel[:, 1], s * rel[:, 0] + c * rel[:, 1]], 1)
        toe_old[:, i] = root_xy + turned + foot
    st = plan.stance[k]
    cont = np.where(st[:, 0], 1, np.where(st[:, 1], -1, 0))
    cont[:2] = 0
    x = np.zeros(2)
    root = np.zeros((nstep, 2))
    com = np.zeros((nstep, 3))
    anchor: dict[int, np.ndarray | None] = {1: None, -1: None}
    for j in range(nstep):
        cj = int(cont[j])
        if j < 2:
            pass
        elif cj:
            toe = toe_old[j, 0 if cj == 1 else 1]
            if anchor[cj] is None:
                anchor[cj] = x + toe
            x = anchor[cj] - toe
        else:
            anchor = {1: None, -1: None}
            x = com[j - 1, :2] + (com[j - 1, :2] - com[j - 2, :2]) - com_off[j, :2]
        root[j] = x
        com[j, :2] = x + com_off[j, :2]
        com[j, 2] = com_off[j, 2]
    return {"com": com, "cont": cont, "root": root}
