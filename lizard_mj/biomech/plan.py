"""The kinematic plan of one stride period (section 3B, Fig 8): joint angles, ground, stance.

The sine joint motions (:mod:`.gait`) on the step grid; forward kinematics (:mod:`.fk`,
MuJoCo's recursion vectorised) gives each hind toe's height with the foot in its swing
posture. The ground sits at the lowest hind-toe height plus half the foot's vertical extent,
``min z_toe + L_foot sin(135 deg) / 2`` (section 3B), and the body plane is put at that hip
height above the plane z = 0. A hind foot is in stance while its swing-posture toe is at or
below the ground; then its ankle angle about y is ``pi - asin((z_ankle - z_ground) / L_foot)``
so the toe stays on the ground (Fig 8). The relative ankle angles that keep each foot's world
orientation are found from the tibia's orientation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import mujoco
import numpy as np

from lizard_mj.biomech.fk import apply_rotation, batch_kinematics
from lizard_mj.biomech.gait import GaitConfig, GaitParams, joint_motion, tail_motion
from lizard_mj.biomech.layout import LEGS, Layout
from lizard_mj.biomech.model import SIDES
from lizard_mj.errors import LizardInputError

#: The fore legs and the hind legs, in :data:`~lizard_mj.biomech.layout.LEGS` order.
FORE = tuple(leg for leg in LEGS if leg[0] == "fore")
HIND = tuple(leg for leg in LEGS if leg[0] == "hind")


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(a) -> np.ndarray:
    """Rotation about y by ``a``: (3, 3) for a number, (n, 3, 3) for an array of angles."""
    a = np.asarray(a, dtype=float)
    c, s = np.cos(a), np.sin(a)
    R = np.zeros((*a.shape, 3, 3))
    R[..., 0, 0], R[..., 0, 2], R[..., 1, 1], R[..., 2, 0], R[..., 2, 2] = c, s, 1.0, -s, c
    return R


def _tmul(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """A^T B for stacks (n, 3, 3), summed in the order of ``einsum("nji,njk->nik")``.

    Worked on the stacks laid out entry-major, (3, 3, n), so every product and sum runs over
    n contiguous numbers: the same operations, element for element, as on (n, 3, 3).
    """
    a, b = np.ascontiguousarray(A.transpose(1, 2, 0)), np.ascontiguousarray(B.transpose(1, 2, 0))
    out = (
        a[0, :, None, :] * b[0, None, :, :]
        + a[1, :, None, :] * b[1, None, :, :]
        + a[2, :, None, :] * b[2, None, :, :]
    )
    return np.ascontiguousarray(out.transpose(2, 0, 1))


def _unwrap(ang: np.ndarray) -> np.ndarray:
    """``np.unwrap(ang, axis=0)``, the same bits, without its work where no step is >= pi.

    There np.unwrap adds a correction of exactly +0.0 to every row but the first (which
    turns a -0.0 into +0.0), and so does this.
    """
    if np.all(np.abs(np.diff(ang, axis=0)) < np.pi):
        out = ang.copy()
        out[1:] += 0.0
        return out
    return np.unwrap(ang, axis=0)


def zxy_angles(R: np.ndarray) -> np.ndarray:
    """Angles (a, b, c) with R = Rz(a) Rx(b) Ry(c): the ankle's z, x, y hinges. R: (..., 3, 3)."""
    b = np.arcsin(np.clip(R[..., 2, 1], -1.0, 1.0))
    a = np.arctan2(-R[..., 0, 1], R[..., 1, 1])
    c = np.arctan2(-R[..., 2, 0], R[..., 2, 2])
    return np.stack([a, b, c], axis=-1)


@dataclass
class Plan:
    """Kinematic plan of one period on the step grid (section 3B).

    Attributes:
        q: Planned angle of every hinge joint (nstep_period, 31), in the order
            :data:`~lizard_mj.biomech.model.ACTUATED` (q3 .. q33, rad).
        qd: Planned rate (rad/s).
        stance: Hind-foot stance flags (nstep_period, 2), left then right.
        ground: Ground height below the body plane, negative (m).
        hip_height: Height of the body plane above the ground (m).
        swing_toe_z: Swing-posture hind toe height relative to the body plane (m), (n, 2).
    """

    q: np.ndarray
    qd: np.ndarray
    stance: np.ndarray
    ground: float
    hip_height: float
    swing_toe_z: np.ndarray


def leg_frames(
    m: mujoco.MjModel, layout: Layout, qpos: np.ndarray, legs: tuple = LEGS
) -> tuple[dict, dict]:
    """Each leg's tibia orientation (n, 3, 3) and ankle point (n, 3) for poses (n, nq).

    Keyed by ``(limb, side)``, for the ``legs`` asked for; world frame, from the model's
    forward kinematics (:func:`~lizard_mj.biomech.fk.batch_kinematics`: a body's frame is
    computed from its parent's alone, so the legs asked for get the same numbers whichever
    others are asked with them). The ankles' own angles do not move either.
    """
    idx = [LEGS.index(leg) for leg in legs]
    xpos, xmat = batch_kinematics(m, qpos, [int(layout.tibia[i]) for i in idx])
    tib = {leg: xmat[:, j] for j, leg in enumerate(legs)}
    ankle = {
        leg: xpos[:, j] + apply_rotation(xmat[:, j], layout.foot_off[i])
        for j, (leg, i) in enumerate(zip(legs, idx, strict=True))
    }
    return tib, ankle


def check_ranges(layout: Layout, q: np.ndarray) -> None:
    """Raise if a planned hinge angle (n, 31) leaves its joint's range."""
    limited = layout.limited
    lo, hi = layout.limit_range.T
    qmin, qmax = q.min(axis=0)[limited], q.max(axis=0)[limited]
    bad = np.flatnonzero((qmin < lo) | (qmax > hi))
    if bad.size:
        i = int(bad[0])
        name = layout.hinge_names[int(limited[i])]
        raise LizardInputError(
            f"the gait drives {name} to [{math.degrees(qmin[i]):.1f}, "
            f"{math.degrees(qmax[i]):.1f}] deg, past its range [{math.degrees(lo[i]):.1f}, "
            f"{math.degrees(hi[i]):.1f}] deg"
        )


def make_plan(
    m: mujoco.MjModel,
    layout: Layout,
    params: GaitParams,
    cfg: GaitConfig,
    dt: float,
    n: int,
    hind_foot_len: float,
    memo: dict | None = None,
    stance_depth: float = 0.0,
    sweep_phase: float = 0.0,
) -> Plan:
    """Kinematic plan of one period of ``n`` steps; raises on a joint driven past its range.

    Args:
        m: The lizard's model; its root body's height is reset to the file's (so a plan does
            not depend on the gait planned before it, not even in the last bit).
        layout: ``m``'s layout.
        params: The gait.
        cfg: Gait settings.
        dt: The step (s): ``cfg.period / n``, as the simulator holds it.
        n: Steps per period.
        hind_foot_len: Length of the hind foot (m), Table 2.
        memo: A dict the caller keeps, holding the last plan: the next plan whose gait
            differs from it only in the tail's motion (a Fig 10 row: only the tail's phase
            steps) reuses its legs and stance, and one whose fore legs move as the last
            one's (the same angles on every hinge from the root to their tibias: a Fig 13
            search varies the hind legs only) reuses their ankle angles; the same numbers
            as computing them again.
        stance_depth: How far below the ground the stance ankle puts the toe (m, >= 0):
            0 is the paper's (the toe on the ground); the free trunk's compliant stance
            (:class:`~lizard_mj.biomech.compliant.Stance`) presses it in.
        sweep_phase: The phase of the hind legs' fore-aft sweep (rad; 0: Table 3's), as
            :func:`~lizard_mj.biomech.gait.joint_motion` takes it.
    """
    t = dt * np.arange(n)
    m.body_pos[layout.root][2] = layout.root_z0
    key = None
    if memo is not None:
        # everything but the tail's motion sets the legs' frames, so the ankles and stance
        legs = (replace(params, tail_amplitude=0.0, tail_phase=0.0), cfg.period)
        key = (
            legs,
            cfg.pelvis_amplitude,
            cfg.hind_ankle_angle,
            dt,
            n,
            hind_foot_len,
            stance_depth,
            sweep_phase,
        )
        if memo.get("key") == key:
            q, qd = memo["q"].copy(), memo["qd"].copy()
            tail = layout.hinge_names.index("tail")
            q[:, tail], qd[:, tail] = tail_motion(params, cfg, t)
            check_ranges(layout, q)
            rest = {
                k: v.copy() if isinstance(v, np.ndarray) else v for k, v in memo["plan"].items()
            }
            return Plan(q=q, qd=qd, **rest)
    motion = joint_motion(params, cfg, t, sweep_phase)
    q = np.zeros((n, len(layout.hinge_names)))
    qd = np.zeros_like(q)
    for j, name in enumerate(layout.hinge_names):
        if name in motion:
            q[:, j], qd[:, j] = motion[name]
    qpos = np.zeros((n, m.nq))
    qpos[:, layout.hinge_qpos] = q  # the ankle columns of q are still zero here
    # a fore leg's ankle angles follow from its tibia's frame alone (its foot is held level):
    # the angles of the hinges above the fore tibias, and the step, key them
    fore_q = fore = None
    if memo is not None:
        fore_q = np.concatenate([q[:, layout.tibia_cols[leg]] for leg in FORE], axis=1)
        last = memo.get("fore")
        if last is not None and last["dt"] == dt and np.array_equal(last["q"], fore_q):
            fore = last["ankles"]
    legs = LEGS if fore is None else HIND
    tib, ankle = leg_frames(m, layout, qpos, legs)
    body_z = float(m.body_pos[layout.root][2])
    heading = _rz(math.pi)  # the authors' world frame in ours (x tailward -> headward)
    swing_abs = {"fore": heading, "hind": heading @ _ry(cfg.hind_ankle_angle)}
    lh = hind_foot_len
    toe_dz = lh * swing_abs["hind"][2, 0]  # the swing foot's toe below its ankle
    toe_z = np.stack([ankle[("hind", s)][:, 2] for s in SIDES], axis=1) - body_z + toe_dz
    ground = float(toe_z.min() + 0.5 * lh * math.sin(cfg.hind_ankle_angle))
    stance = toe_z <= ground
    share = stance.mean(axis=0)
    if np.any(share >= 1.0):
        raise LizardInputError(
            "the hind toes never leave the ground (stance all stride): the hip and knee "
            "motion is too small for a running gait"
        )
    for limb, side in legs:
        R_abs = np.broadcast_to(swing_abs[limb], (n, 3, 3)).copy()
        if limb == "hind":
            i = SIDES.index(side)
            za = ankle[(limb, side)][:, 2] - body_z
            below = ground - stance_depth if stance_depth else ground
            s = np.clip((za - below) / lh, -1.0, 1.0)
            theta = math.pi - np.arcsin(s)
            k = stance[:, i]
            R_abs[k] = heading @ _ry(theta[k])
        rel = _tmul(tib[(limb, side)], R_abs)
        ang = _unwrap(zxy_angles(rel))
        cols = layout.ankle_cols[(limb, side)]
        q[:, cols] = ang
        qd[:, cols] = (np.roll(ang, -1, axis=0) - np.roll(ang, 1, axis=0)) / (2 * dt)
    fore_cols = [c for leg in FORE for c in layout.ankle_cols[leg]]
    if fore is not None:
        q[:, fore_cols], qd[:, fore_cols] = fore
    elif memo is not None:  # fancy indexing copies: the memo shares nothing with this plan
        memo["fore"] = {"dt": dt, "q": fore_q, "ankles": (q[:, fore_cols], qd[:, fore_cols])}
    rest = {"stance": stance, "ground": ground, "hip_height": -ground, "swing_toe_z": toe_z}
    if memo is not None:  # kept before the range check: the legs' part is valid either way
        memo.update(key=key, q=q.copy(), qd=qd.copy(), plan=rest)
    check_ranges(layout, q)
    return Plan(q=q, qd=qd, **rest)
