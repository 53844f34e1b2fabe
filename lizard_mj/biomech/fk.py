"""Forward kinematics of many poses at once, for the kinematic plan (section 3B).

The plan needs the tibia frames and ankle points of every sample of a period (thousands of
poses). :func:`batch_kinematics` is MuJoCo's own recursion (``mj_kinematics``: each body's
frame is its parent's, moved by ``body_pos`` / ``body_quat``, then turned by its joints in
order) vectorised over poses with numpy, for models whose joints are hinges and slides.
``tests/test_biomech.py`` checks it against :func:`mujoco.mj_kinematics` to round-off.
"""

from __future__ import annotations

import mujoco
import numpy as np

_SLIDE = int(mujoco.mjtJoint.mjJNT_SLIDE)
_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)
_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def _quat_mat(q: np.ndarray) -> np.ndarray:
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, np.asarray(q, dtype=float))
    return m.reshape(3, 3)


def _times(R: np.ndarray, A: np.ndarray) -> np.ndarray:
    """R @ A for a stack R (n, 3, 3) and one matrix A (3, 3), as one BLAS product."""
    return (R.reshape(-1, 3) @ A).reshape(R.shape)


def apply_rotation(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R @ v for a stack R (n, 3, 3) and one vector v (3,), as one BLAS product (n, 3)."""
    return (R.reshape(-1, 3) @ v).reshape(R.shape[:-1])


def _turn(R: np.ndarray, axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """R @ Rot(axis, angle) for a stack of frames (Rodrigues: I + sin K + (1 - cos) K^2)."""
    s, c = np.sin(angle)[:, None], np.cos(angle)[:, None]
    for k, (i, j) in enumerate(((1, 2), (2, 0), (0, 1))):  # a coordinate axis: mix 2 columns
        if axis[k] == 1.0 and not axis[(k + 1) % 3] and not axis[(k + 2) % 3]:
            out = R.copy()
            out[:, :, i] = c * R[:, :, i] + s * R[:, :, j]
            out[:, :, j] = c * R[:, :, j] - s * R[:, :, i]
            return out
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    s, c = s[:, :, None], c[:, :, None]
    return R + s * _times(R, k) + (1.0 - c) * _times(R, k @ k)


def batch_kinematics(
    model: mujoco.MjModel, qpos: np.ndarray, bodies: list[int] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """World positions and orientations of bodies for many poses.

    Args:
        model: A model whose joints are all hinges or slides (no free or ball joints).
        qpos: Poses, shape (n, nq).
        bodies: Body ids to return (all when None).

    Returns:
        ``xpos`` (n, k, 3) and ``xmat`` (n, k, 3, 3) of the requested bodies.
    """
    qpos = np.atleast_2d(np.asarray(qpos, dtype=float))
    n = qpos.shape[0]
    if not set(model.jnt_type.tolist()) <= {_SLIDE, _HINGE}:
        raise ValueError("batch_kinematics supports hinge and slide joints only")
    ids = list(range(model.nbody)) if bodies is None else list(bodies)
    needed = set()
    for b in ids:  # the requested bodies and their ancestors: nothing else is computed
        while b > 0 and b not in needed:
            needed.add(b)
            b = int(model.body_parentid[b])
    # Only the needed bodies' frames are kept (a dense (nbody, n, 3, 3) array costs more to
    # allocate than the recursion itself); the world body's frame is the identity.
    pos = {0: np.zeros((n, 3))}
    mat = {0: np.broadcast_to(np.eye(3), (n, 3, 3))}
    for b in sorted(needed):
        parent = int(model.body_parentid[b])
        if model.body_mocapid[b] >= 0:  # mocap bodies: their own pose, not needed here
            mat[b] = np.broadcast_to(_quat_mat(model.body_quat[b]), (n, 3, 3))
            pos[b] = np.broadcast_to(model.body_pos[b], (n, 3))
            continue
        p = pos[parent] + apply_rotation(mat[parent], model.body_pos[b])
        # A product with the identity, a turn by zero and a joint at the body's origin change
        # no value (x * 1 + y * 0 = x): they are skipped, the same numbers in less time.
        quat = model.body_quat[b]
        R = mat[parent] if np.array_equal(quat, _IDENTITY) else _times(mat[parent], _quat_mat(quat))
        for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]):
            q = qpos[:, model.jnt_qposadr[j]]
            axis = model.jnt_axis[j]
            if model.jnt_type[j] == _SLIDE:
                p = p + apply_rotation(R, axis) * q[:, None]
            elif not q.any():
                continue
            elif not model.jnt_pos[j].any():
                R = _turn(R, axis, q)
            else:
                anchor = p + apply_rotation(R, model.jnt_pos[j])
                R = _turn(R, axis, q)
                p = anchor - apply_rotation(R, model.jnt_pos[j])
        pos[b], mat[b] = p, R
    return np.stack([pos[b] for b in ids], axis=1), np.stack([mat[b] for b in ids], axis=1)


def batch_com(model: mujoco.MjModel, xpos: np.ndarray, xmat: np.ndarray) -> np.ndarray:
    """Centre of mass of the whole model for many poses, (n, 3) (m).

    Args:
        model: The model.
        xpos: :func:`batch_kinematics` positions of every body, (n, nbody, 3).
        xmat: Its orientations, (n, nbody, 3, 3).
    """
    com = np.einsum("nbij,bj->nbi", xmat, model.body_ipos) + xpos
    mass = model.body_mass
    return (com * mass[None, :, None]).sum(axis=1) / mass.sum()
