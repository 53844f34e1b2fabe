"""The free lizard standing on both hind feet: its servos hold a posture, nothing else helps.

A check of the free trunk's ground (tests/test_free.py, ``experiments/free_trunk_study.py``):
standing still, the feet's vertical force is the animal's weight.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from lizard_mj.biomech.free import FreeSim
from lizard_mj.biomech.model import SIDES
from lizard_mj.mjutil import warning_counts


def standing_qpos(sim: FreeSim) -> np.ndarray:
    """A posture standing on both hind feet, soles flat on the floor (qpos, 36).

    Hips y at 90 deg (the tibiae hang down), ankles y at 90 deg (each foot flat, toe
    forward), every other joint at zero, the trunk lowered until the soles are 0.05 mm
    above the floor. The centre of mass lies over the feet: between them across, within
    their length along (the hind feet reach forward from the ankles under it).
    """
    m = sim.model
    d = mujoco.MjData(m)
    d.qpos[:] = 0.0
    for side in SIDES:
        for joint in ("hip_y", "ankle_y"):
            d.qpos[m.jnt_qposadr[m.joint(f"hind_{side}_{joint}").id]] = math.pi / 2
    m.body_pos[:] = sim.rail.model.body_pos
    mujoco.mj_forward(m, d)
    bottom = min(float(d.xpos[m.body(f"hind_{s}_foot").id][2]) for s in SIDES)
    d.qpos[sim.held_q[0]] = -bottom + 5e-5
    return d.qpos.copy()


def stand(sim: FreeSim, duration_s: float = 0.2, qpos: np.ndarray | None = None) -> dict:
    """Let the lizard stand: servos hold :func:`standing_qpos`, nothing else helps.

    No residual servo and no GRM act. Returns, over the last fifth of the run, the feet's
    mean vertical force (N) and the body weight (N), and over all of it the least contact
    normal force (N), the trunk's largest roll and pitch (rad) and MuJoCo's warnings.
    """
    m, d, lay = sim.model, sim.data, sim.rail.layout
    q0 = standing_qpos(sim) if qpos is None else qpos
    sim.set_residuals(0.0)
    mujoco.mj_resetData(m, d)
    d.qpos[:] = q0
    hinge = np.array([m.jnt_qposadr[m.joint(n).id] for n in lay.hinge_names])
    d.ctrl[: sim.rail.model.nu] = lay.act_map @ q0[hinge]
    nstep = round(duration_s / sim.dt)
    fz = np.zeros(nstep)
    least, tilt = math.inf, 0.0
    f6 = np.zeros(6)
    for k in range(nstep):
        mujoco.mj_step(m, d)
        for c in range(d.ncon):
            mujoco.mj_contactForce(m, d, c, f6)
            least = min(least, float(f6[0]))
            fz[k] += float((d.contact[c].frame.reshape(3, 3).T @ f6[:3])[2])
        tilt = max(tilt, float(np.abs(d.qpos[sim.held_q[1:]]).max()))
    tail = fz[-max(1, nstep // 5) :]
    return {
        "vertical_force_N": float(tail.mean()),
        "body_weight_N": sim.morph.total_mass * float(-m.opt.gravity[2]),
        "least_normal_force_N": least,
        "tilt_max_rad": tilt,
        "warnings": warning_counts([d]),
        "qpos": d.qpos.copy(),
    }
