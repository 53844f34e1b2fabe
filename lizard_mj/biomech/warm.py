"""Warm starts: an evaluation begun on the settled state its neighbours in a chain predict.

A gait's settled run differs from its plan by what the servos lag behind it (each joint's
tracking error and its rate) and by the trunk's drift; the plastic impact of a touch-down
sets the root's velocity from the legs'. Along a chain of gaits that differ little (a Fig 10
row: one phase stepped by 2 pi / resolution), that deviation changes smoothly, so the
deviations the chain's last gaits settled to, extrapolated (:func:`predict`), predict the
next gait's at its first touch-down. An evaluation begun there
(:meth:`GaitSim.evaluate <lizard_mj.biomech.sim.GaitSim.evaluate>` with a ``chain``) measures
one window and stops if the guess was extrapolated and the window's end state, mirrored, is
its start state to :data:`PERIODIC_TOL` (a periodic orbit, to that tolerance); otherwise it
goes on window by window under the cold rule (:mod:`.window`). A chain's first gait runs
cold, its second on the first's deviation (a first-order guess: at least two windows).
``docs/evaluation_window.md`` gives the cost error against a settled run
(``experiments/window_accuracy.py``).

The mirror (:func:`mirror_map`) takes a state at one foot's touch-down to the other's half
a period later, as the model's left/right mirror symmetry and the plan's (Table 3, Eqs 5-8)
make it: each ``_left_`` joint to its ``_right_`` twin, the sign from their axes.
"""

from __future__ import annotations

import mujoco
import numpy as np

from lizard_mj.biomech.layout import Layout

#: An extrapolated warm start's first window counts when its mirrored end state is its start
#: state within this: the largest joint-angle mismatch (rad) and rate mismatch over the
#: gait's angular frequency (rad), over every hinge.
PERIODIC_TOL = 1e-3
#: What a warm start's cost is held to against the same gait run from rest (relative).
COST_TOL = 1e-3


def rule() -> dict:
    """The warm start by name and tolerance, as results record it."""
    return {
        "chain": "the last three gaits' settled deviations from plan extrapolated "
        "quadratically (two: linearly)",
        "periodic_tol_rad": PERIODIC_TOL,
        "cost_tol": COST_TOL,
    }


def mirror_map(m: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray] | None:
    """Each DOF's mirror twin and sign, or None where the model's joints do not mirror.

    The mirror is the reflection y -> -y: a slide's axis is a polar vector (its twin's axis
    is the reflected one), a hinge's an axial one (the reflected axis, negated). Only models
    whose joints are all single-DOF (``nq == nv``) mirror here.
    """
    single = (int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_HINGE))
    if m.nq != m.nv or not np.isin(m.jnt_type, single).all():
        return None
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    flip = np.array([1.0, -1.0, 1.0])
    perm = np.empty(m.nv, int)
    sign = np.empty(m.nv)
    names = [m.joint(j).name for j in range(m.njnt)]
    for j, name in enumerate(names):
        if "_left_" in name:
            twin = name.replace("_left_", "_right_")
        else:
            twin = name.replace("_right_", "_left_")
        if twin not in names:
            return None
        t = names.index(twin)
        axis = flip * d.xaxis[j]
        if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
            axis = -axis
        s = float(np.dot(d.xaxis[t], axis))
        if abs(abs(s) - 1.0) > 1e-9:
            return None
        perm[m.jnt_dofadr[j]] = m.jnt_dofadr[t]
        sign[m.jnt_dofadr[j]] = np.sign(s)
    return perm, sign


class Deviation:
    """A run's state less its plan, at a touch-down: what a warm start carries.

    The servo joints' angles and rates are taken relative to the plan; the root's x and y
    slides are zeroed (where the trunk is on the floor does not matter).

    Args:
        m: The model.
        layout: Its layout (the servo joints' addresses).
    """

    def __init__(self, m: mujoco.MjModel, layout: Layout) -> None:
        self.nq = m.nq
        self.hq = 1 + np.asarray(layout.hinge_qpos)
        self.hv = 1 + m.nq + np.asarray(layout.hinge_dof)
        self.slides = 1 + np.array([m.jnt_qposadr[m.joint(j).id] for j in ("root_x", "root_y")])
        self.mirror = mirror_map(m)

    def of(self, state: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The deviation of a FULLPHYSICS ``state`` from the plan's angles ``q``, rates ``qd``."""
        out = state.copy()
        out[0] = 0.0  # time
        out[self.slides] = 0.0
        out[self.hq] -= q
        out[self.hv] -= qd
        return out

    def state(self, dev: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The FULLPHYSICS state of deviation ``dev`` from the plan's ``q``, ``qd``."""
        out = dev.copy()
        out[self.hq] += q
        out[self.hv] += qd
        return out

    def mirrored(self, dev: np.ndarray) -> np.ndarray:
        """``dev`` at the other foot's touch-down (:func:`mirror_map`)."""
        perm, sign = self.mirror
        out = dev.copy()
        for off in (1, 1 + self.nq):
            out[off + perm] = sign * dev[off : off + self.nq]
        return out

    def mismatch(self, a: np.ndarray, b: np.ndarray, omega: float) -> float:
        """Largest hinge angle or rate / ``omega`` difference between two deviations (rad)."""
        angle = np.abs(a[self.hq] - b[self.hq]).max()
        rate = np.abs(a[self.hv] - b[self.hv]).max() / omega
        return float(max(angle, rate))


def predict(history: list[np.ndarray]) -> np.ndarray | None:
    """The next gait's deviation: the chain's last three extrapolated quadratically.

    From two, linearly; from one, that one.
    """
    if not history:
        return None
    if len(history) == 1:
        return history[-1]
    if len(history) == 2:
        return 2.0 * history[-1] - history[-2]
    return 3.0 * history[-1] - 3.0 * history[-2] + history[-3]


class Chain:
    """The settled deviations of a chain's gaits so far, for the next one's warm start.

    A gait whose run differs in kind (another first touch-down step, window or period)
    starts the chain afresh; so does a gait that failed (:meth:`reset`).
    """

    def __init__(self) -> None:
        self.key: tuple | None = None
        self.history: list[np.ndarray] = []
        self.last: tuple | None = None  # the last gait's key, plan angles and rates, result

    def repeat(self, key: tuple, q: np.ndarray, qd: np.ndarray) -> dict | None:
        """The last gait's result if this one is the same motion (else None).

        A zero amplitude makes every phase the same gait: it gets the same numbers.
        """
        if self.last is None or self.last[0] != key:
            return None
        _, q0, qd0, result = self.last
        same = np.array_equal(q, q0) and np.array_equal(qd, qd0)
        return dict(result) if same else None

    def remember(self, key: tuple, q: np.ndarray, qd: np.ndarray, result: dict) -> None:
        """Keep a gait's motion and result for :meth:`repeat`."""
        self.last = (key, q, qd, dict(result))

    def guess(self, key: tuple) -> tuple[np.ndarray | None, bool]:
        """The predicted deviation for a gait of run ``key`` (None: a cold start).

        Returns it and whether it is extrapolated from two gaits (only such a guess may end
        an evaluation after one window: the one gait's own deviation is a first-order guess).
        """
        if key != self.key:
            self.key, self.history = key, []
        return predict(self.history), len(self.history) >= 2

    def add(self, key: tuple, dev: np.ndarray) -> None:
        """Record the settled deviation of a gait of run ``key``."""
        if key != self.key:
            self.key, self.history = key, []
        self.history = [*self.history[-2:], dev]

    def reset(self) -> None:
        """Start afresh: the next gait runs cold."""
        self.key, self.history, self.last = None, [], None
