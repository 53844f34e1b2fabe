"""Our 33-DOF model against the authors' code: their coordinates, kinematics and stride.

Conventions (``docs/authors_code_notes.md``): our joint vector is theirs, q1..q33 in their
order, except the ankles. Their ankle angles are the foot's orientation in the world,
``R = Rz(q24) Rx(q25) Ry(q26)`` in their frame; ours are relative to the tibia. Their world
frame is ours turned by pi about z (``HEADING``), with our body plane at the gait's hip
height. :func:`their_to_ours` maps their joint vectors to ours; torques map back by virtual
work, ``tau_theirs = Jm^T tau_ours`` with ``Jm = d q_ours / d q_theirs``.

* :func:`sliding_pin` is their kinematic stance algorithm (RunLizard.m) on our model's
  kinematics: the root shifted each stance step so that the toe *computed with the swing
  ankle angle and the previous step's yaw* returns to where it touched down, the centre of
  mass extrapolated linearly in flight. Their drawn stance toe (with the stance ankle angle
  pi - asin(...)) therefore moves by ``L_foot (cos(theta_stance) - cos(135 deg))`` along the
  foot: the slide.
* MuJoCo's dynamics in these coordinates and their torque rules on them are
  :mod:`.dynamics`; their inertia slips as a model option, :mod:`.slips`.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from lizard_mj.biomech.fk import batch_com, batch_kinematics
from lizard_mj.biomech.gait import joint_motion
from lizard_mj.biomech.model import SIDES
from lizard_mj.biomech.sim import zxy_angles

#: The stride measures compared side by side, each a number (the tiptoe extent is per axis).
STRIDE_METRICS = (
    "stride_length_mm",
    "speed_m_s",
    "stride_width_mm",
    "duty_factor",
    "both_feet_up",
    "hip_height_mm",
)

HEADING = np.array([[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]])
LEGS = (("fore", "left"), ("fore", "right"), ("hind", "left"), ("hind", "right"))
#: Their q1..q33, by our joint names.
THEIR_JOINTS = (
    "root_x",
    "root_y",
    "root_yaw",
    "waist",
    "tail",
    *[
        f"{limb}_{side}_{j}"
        for limb, side in LEGS
        for j in (
            (
                ("shoulder_z", "shoulder_x", "shoulder_y")
                if limb == "fore"
                else ("hip_z", "hip_x", "hip_y")
            )
            + ("knee", "ankle_z", "ankle_x", "ankle_y")
        )
    ],
)
#: Sign of each of their coordinates in ours: the root slides' axes are HEADING's.
SIGN = np.array([-1.0, -1.0] + [1.0] * 31)
#: Their q index (0-based) of each leg's ankle z (x, y follow).
ANKLE_Q = {("fore", "left"): 9, ("fore", "right"): 16, ("hind", "left"): 23, ("hind", "right"): 30}
#: Their joint points J1..J20 as our bodies and sites: ("body"|"site"|"tail_end", name).
POINTS = (
    ("site", "head"),
    ("body", "posterior"),
    ("body", "tail"),
    ("tail_end", "tail"),
    *[
        (kind, f"{limb}_{side}_{part}")
        for limb, side in LEGS
        for kind, part in (("body", "femur"), ("body", "tibia"), ("body", "foot"), ("site", "toe"))
    ],
)


def _rzxy(a, b, c) -> np.ndarray:
    """Rz(a) Rx(b) Ry(c) for arrays of angles: (n, 3, 3)."""
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    R = np.empty((len(a), 3, 3))
    R[:, 0, 0] = ca * cc - sa * sb * sc
    R[:, 0, 1] = -sa * cb
    R[:, 0, 2] = ca * sc + sa * sb * cc
    R[:, 1, 0] = sa * cc + ca * sb * sc
    R[:, 1, 1] = ca * cb
    R[:, 1, 2] = sa * sc - ca * sb * cc
    R[:, 2, 0] = -cb * sc
    R[:, 2, 1] = sb
    R[:, 2, 2] = cb * cc
    return R


def their_order(model: mujoco.MjModel) -> np.ndarray:
    """Our qpos address of each of their q1..q33 (our file nests the hind legs first)."""
    return np.array([model.jnt_qposadr[model.joint(n).id] for n in THEIR_JOINTS])


#: The joints of a foot's spin carrier (:mod:`.slips`), by leg and ankle axis: where a model
#: has them, they take their ankle angles as angles relative to the tibia.
SPIN_JOINT = "{limb}_{side}_spin_ankle_{axis}"
#: A foot's spin carrier body (:mod:`.slips`): it, not the foot, turns as their feet do.
SPIN_BODY = "{limb}_{side}_foot_spin"


def spin_ankles(model: mujoco.MjModel) -> dict[tuple[str, str], np.ndarray]:
    """The qpos addresses of each leg's spin-carrier joints (z, x, y), where the model has them."""
    out = {}
    for limb, side in LEGS:
        names = [SPIN_JOINT.format(limb=limb, side=side, axis=a) for a in "zxy"]
        ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names]
        if min(ids) >= 0:
            out[(limb, side)] = model.jnt_qposadr[ids]
    return out


def their_to_ours(model: mujoco.MjModel, q_theirs: np.ndarray) -> np.ndarray:
    """Our qpos (n, nq) for their joint vectors (n, 33): reordered, the ankles made relative.

    A model with spin carriers (:mod:`.slips`) gets their ankle angles on those as they are.
    """
    qt = np.atleast_2d(np.asarray(q_theirs, dtype=float))
    order = their_order(model)
    q = np.zeros((len(qt), model.nq))
    q[:, order] = qt * SIGN  # our root slides point along their -x, -y (HEADING)
    tib = [model.body(f"{limb}_{side}_tibia").id for limb, side in LEGS]
    _, xmat = batch_kinematics(model, q, tib)
    for j, leg in enumerate(LEGS):
        k = ANKLE_Q[leg]
        R_abs = HEADING @ _rzxy(qt[:, k], qt[:, k + 1], qt[:, k + 2])
        rel = np.einsum("nji,njk->nik", xmat[:, j], R_abs)
        q[:, order[k : k + 3]] = zxy_angles(rel)
    for leg, adr in spin_ankles(model).items():
        q[:, adr] = qt[:, ANKLE_Q[leg] : ANKLE_Q[leg] + 3]
    return q


def their_plan(params, cfg, n: int) -> np.ndarray:
    """Their prescribed joint vectors at t = i T / n, i = 1..n (their loop), (n, 33).

    Root x, y zero; hind feet at the swing angle, fore feet level (world-fixed angles).
    """
    t = cfg.period / n * np.arange(1, n + 1)
    motion = joint_motion(params, cfg, t)
    q = np.zeros((n, 33))
    for k, name in enumerate(THEIR_JOINTS):
        if name in motion:
            q[:, k] = motion[name][0]
    for side in SIDES:
        q[:, ANKLE_Q[("hind", side)] + 2] = cfg.hind_ankle_angle
    return q


def our_points(model: mujoco.MjModel, qpos: np.ndarray) -> np.ndarray:
    """Their joint points J1..J20 from our model (n, 20, 3).

    In their world frame, with the body plane at z = 0.
    """
    bodies = sorted(
        {model.body(n).id for k, n in POINTS if k == "body"}
        | {model.site_bodyid[model.site(n).id] for k, n in POINTS if k == "site"}
        | {model.body("tail").id}
    )
    xpos, xmat = batch_kinematics(model, qpos, bodies)
    idx = {b: i for i, b in enumerate(bodies)}
    z0 = float(model.body_pos[model.body("anterior").id][2])
    g = model.geom("tail").id
    half = 2 if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX else 1
    tail_len = float(model.geom_size[g][half] * 2)
    out = []
    for kind, name in POINTS:
        if kind == "body":
            p = xpos[:, idx[model.body(name).id]]
        elif kind == "site":
            s = model.site(name).id
            b = idx[model.site_bodyid[s]]
            p = xpos[:, b] + xmat[:, b] @ model.site_pos[s]
        else:
            b = idx[model.body(name).id]
            p = xpos[:, b] + xmat[:, b] @ np.array([tail_len, 0.0, 0.0])
        out.append(p)
    P = np.stack(out, axis=1)
    P[..., 2] -= z0
    return P @ HEADING.T


def com_offset(model: mujoco.MjModel, qpos: np.ndarray) -> np.ndarray:
    """Centre of mass relative to the root (head), their world frame, (n, 3)."""
    q = np.array(qpos, dtype=float, copy=True)
    q[:, :2] = 0.0
    c = batch_com(model, *batch_kinematics(model, q))
    c[:, 2] -= float(model.body_pos[model.body("anterior").id][2])
    return c @ HEADING.T


def sliding_pin(
    model: mujoco.MjModel, q_plan: np.ndarray, foot_len: float, ankle_swing: float, periods: int
) -> dict:
    """Their kinematic run (RunLizard.m's stance and flight rules) on our model's kinematics.

    Args:
        model: Our model (its joint order is theirs).
        q_plan: Their prescribed joint vectors for steps 1..n of one period (n, 33), root
            x, y zero, yaw q3 as prescribed, ankles absolute (their convention, swing angle).
        foot_len: Hind foot length (m).
        ankle_swing: The swing ankle angle about y (their c18, rad).
        periods: Periods to run.

    Returns:
        ``q`` (their joint vectors, with the stance ankle and the root's x, y), ``cont``
        (1 left, -1 right, 0 flight), ``com`` (n, 3), ``points`` (n, 20, 3), ``ground``.
    """
    n1 = len(q_plan)
    qs = np.tile(q_plan, (periods, 1))
    nstep = len(qs)
    # Swing-posture points with this step's yaw and with the previous step's yaw (their
    # loop computes the toe before it updates the yaw).
    prev = np.roll(qs, 1, axis=0)
    q_old = qs.copy()
    q_old[:, 2] = prev[:, 2]
    pts_swing = our_points(model, their_to_ours(model, qs))
    same = np.array_equal(q_old, qs)
    pts_old = pts_swing if same else our_points(model, their_to_ours(model, q_old))
    ground = float(pts_swing[:n1, 15, 2].min() + 0.5 * foot_len * math.sin(ankle_swing))
    cont = np.zeros(nstep, dtype=int)
    cont[pts_swing[:, 15, 2] <= ground] = 1
    right = (pts_swing[:, 19, 2] <= ground) & (cont == 0)
    cont[right] = -1
    cont[:2] = 0  # their first two steps are set, not checked
    q_final = qs.copy()
    for c, ankle_pt, col in ((1, 14, 25), (-1, 18, 32)):
        k = cont == c
        s = np.clip((pts_swing[k, ankle_pt, 2] - ground) / foot_len, -1.0, 1.0)
        q_final[k, col] = math.pi - np.arcsin(s)
    qo_final = their_to_ours(model, q_final)
    pts_final = our_points(model, qo_final)  # root at the origin
    com_off = com_offset(model, qo_final)
    root = np.zeros((nstep, 2))
    com = np.zeros((nstep, 3))
    x = np.zeros(2)
    anchor = {1: None, -1: None}
    for i in range(nstep):
        c = int(cont[i])
        if i < 2:
            pass
        elif c != 0:
            toe = 15 if c == 1 else 19
            if anchor[c] is None:
                anchor[c] = x + pts_old[i, toe, :2]
            x = x + (anchor[c] - (x + pts_old[i, toe, :2]))
        else:
            anchor = {1: None, -1: None}
            target = com[i - 1, :2] + (com[i - 1, :2] - com[i - 2, :2])
            x = target - com_off[i, :2]
        root[i] = x
        com[i, :2] = x + com_off[i, :2]
        com[i, 2] = com_off[i, 2]
    q_final[:, 0:2] = root
    points = pts_final.copy()
    points[..., :2] += root[:, None, :]
    return {"q": q_final, "cont": cont, "com": com, "points": points, "ground": ground}


def gait_metrics(
    points: np.ndarray,
    cont: np.ndarray,
    com: np.ndarray,
    ground: float,
    period_steps: int,
    dt: float,
) -> dict:
    """Table 5 quantities of a run in their format (last period measured).

    Stride length: centre-of-mass travel over the last period; stride width: lateral distance
    of the last left and right touch-down toe positions; duty factor: the left hind foot's
    share of the period in stance; both-up share: no hind foot down; hip height: their body
    plane above the ground; toe extent: the left hind toe relative to the pelvis (the middle
    of body2), world axes, over the last period.
    """
    n = period_steps
    w = slice(len(cont) - n, len(cont))
    travel = com[w.stop - 1, :2] - com[w.start - 1, :2]
    stride = float(np.linalg.norm(travel))
    direction = travel / stride
    lateral = np.array([-direction[1], direction[0]])
    tds = {}
    for c in (1, -1):
        on = cont == c
        starts = np.flatnonzero(on & ~np.roll(on, 1))
        starts = starts[starts < w.stop]
        tds[c] = starts[-1] if starts.size else None
    width = float("nan")
    if tds[1] is not None and tds[-1] is not None:
        width = abs(float((points[tds[1], 15, :2] - points[tds[-1], 19, :2]) @ lateral))
    pelvis = 0.5 * (points[w, 1] + points[w, 2])
    rel = points[w, 15] - pelvis
    return {
        "stride_length_mm": stride * 1e3,
        "speed_m_s": stride / (n * dt),
        "stride_width_mm": width * 1e3,
        "duty_factor": float((cont[w] == 1).mean()),
        "both_feet_up": float((cont[w] == 0).mean()),
        "hip_height_mm": -ground * 1e3,
        "tiptoe_extent_mm": {ax: float(np.ptp(rel[:, i]) * 1e3) for i, ax in enumerate("xyz")},
    }


def toe_slide(points: np.ndarray, cont: np.ndarray, dt: float) -> dict:
    """How far each drawn stance toe moves on the ground, and its speed at lift-off."""
    out = {"max_mm": 0.0, "end_mm": 0.0, "liftoff_speed_m_s": 0.0}
    for c, toe in ((1, 15), (-1, 19)):
        on = cont == c
        edges = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(int), [0]])))
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            if a <= 2 or b - a < 2 or b >= len(cont):  # whole stances only
                continue
            path = points[a:b, toe, :2] - points[a, toe, :2]
            dist = np.linalg.norm(path, axis=1)
            out["max_mm"] = max(out["max_mm"], float(dist.max() * 1e3))
            out["end_mm"] = max(out["end_mm"], float(dist[-1] * 1e3))
            v = np.linalg.norm(points[b, toe, :2] - points[b - 1, toe, :2]) / dt
            out["liftoff_speed_m_s"] = max(out["liftoff_speed_m_s"], float(v))
    return out
