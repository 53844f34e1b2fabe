"""Inverse dynamics of a recorded gait (Eqs 10-20) with ``mj_inverse``, on a thread pool.

:class:`InversePass` runs the measured window in blocks on a thread pool (its
:class:`Pipeline` takes them as the forward run makes them), each thread with its own copy of
the model: the discrete-time
inverse of the implicit integrators depends on the servos' damping, so each block switches the
servo set-up with the contact phase as the forward run did. :func:`joint_torques` splits the
generalized forces into joint torques and the GRM.
"""

from __future__ import annotations

import copy
import itertools
import os
import queue
from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple

import mujoco
import numpy as np

from lizard_mj.biomech.layout import Layout
from lizard_mj.biomech.mechanics import Mechanics


def joint_torques(
    layout: Layout, qfrc: np.ndarray, share: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Split ``mj_inverse``'s generalized forces into joint torques and the GRM.

    ``share`` (:meth:`~lizard_mj.biomech.mechanics.Mechanics.implicit_share`, per actuator)
    is taken off first, so that the torques are those that act over each step. Only the GRM
    acts on root_yaw (q3), so the GRM is qfrc[q3] over its coefficient there; the joint torques
    are what is left once the GRM's share (its coefficients on q3 and, for
    ``grm_at="pelvis"``, on the waist) is taken away.

    Returns:
        ``tau`` (n, nv), joint torques (N m; zero on the slides and on q3), and ``grm``
        (n,), the GRM servo's moment at the head (N m).
    """
    tau = qfrc.copy()
    if share is not None:
        tau[:, layout.hinge_dof] -= share @ layout.act_map
    q3 = layout.hinge_names.index("root_yaw")
    grm = tau[:, layout.hinge_dof[q3]] / layout.grm_map[q3]
    tau[:, layout.hinge_dof] -= np.outer(grm, layout.grm_map)
    tau[:, layout.slide_dof] = 0.0
    return tau, grm


class Rows(NamedTuple):
    """What the inverse pass reads of a run, per step: its states and contacts.

    ``qpos``, ``qvel`` (at step starts), ``qacc`` (the steps' accelerations), ``stance``
    (n, 2), ``anchors`` (n, 2, 3) and ``anchor_quat`` (n, 2, 4); row ``first`` is the
    window's first step.
    """

    qpos: np.ndarray
    qvel: np.ndarray
    qacc: np.ndarray
    stance: np.ndarray
    anchors: np.ndarray
    anchor_quat: np.ndarray
    first: int


class InversePass:
    """``mj_inverse`` over a run's window on ``nthread`` threads, each with a model copy.

    Each :meth:`pipeline` runs its blocks on a thread pool that it opens and shuts as a
    context manager, so no thread outlives a run. Every step's inverse depends on that step's
    row alone, so the results do not depend on how the window is cut into blocks or on the
    thread count.

    Args:
        model: The simulator's model; its step, stance time constants and root height are
            read at each call, so the copies follow :meth:`GaitSim.use_period
            <lizard_mj.biomech.sim.GaitSim.use_period>` and the gait's hip height.
        mech: The contact and servo mechanics of the run.
        nthread: Threads (default: every core, at most 8).
    """

    def __init__(self, model: mujoco.MjModel, mech: Mechanics, nthread: int | None = None):
        self.model = model
        self.mech = mech
        n = max(1, min(nthread or os.cpu_count() or 1, 8))
        self._copies = [(mm, mujoco.MjData(mm)) for mm in (copy.copy(model) for _ in range(n))]

    def pipeline(self, n: int) -> Pipeline:
        """A :class:`Pipeline` of ``n`` window steps that takes blocks as a run makes them."""
        return Pipeline(self, n)

    def _block(
        self,
        run: Rows,
        m: mujoco.MjModel,
        d: mujoco.MjData,
        a: int,
        b: int,
        tau: np.ndarray,
        grf: np.ndarray,
        moment: np.ndarray,
    ) -> None:
        lay, mech = self.mech.layout, self.mech
        m.body_pos[:] = self.model.body_pos
        m.opt.timestep = self.model.opt.timestep  # the gait's period (use_period)
        m.eq_solref[:] = self.model.eq_solref
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_SENSOR)  # not read here
        mujoco.mj_resetData(m, d)
        # Per step, the stance equalities' row forces in a fixed layout (three slots per
        # equality, in equality order) and the foot sites; the wrench follows after the loop.
        efc = np.zeros((b - a, 3 * m.neq))
        sites = np.concatenate([lay.toe_site, lay.lateral_site])
        where = np.zeros((b - a, 4, 3))
        eq, eq_twist, mocap = lay.eq, lay.eq_twist, lay.mocap
        first = run.first + a
        stance = run.stance[first : run.first + b]
        # the block in runs of one contact phase: servos and equalities change only between
        cuts = (1 + np.flatnonzero(np.any(stance[1:] != stance[:-1], axis=1))).tolist()
        qpos, qvel, qacc, qfrc, site_xpos = d.qpos, d.qvel, d.qacc, d.qfrc_inverse, d.site_xpos
        for lo, hi in itertools.pairwise([0, *cuts, b - a]):
            st = (bool(stance[lo, 0]), bool(stance[lo, 1]))
            mech.set_phase(m, st)
            d.eq_active[eq] = st
            d.eq_active[eq_twist] = [v and mech.weld for v in st]
            d.mocap_pos[mocap] = run.anchors[first + lo]
            d.mocap_quat[mocap] = run.anchor_quat[first + lo]
            rows = slice(first + lo, first + hi)
            Q, V, A, tau_run = run.qpos[rows], run.qvel[rows], run.qacc[rows], tau[a + lo : a + hi]
            for i in range(hi - lo):
                qpos[:], qvel[:], qacc[:] = Q[i], V[i], A[i]
                mujoco.mj_inverse(m, d)
                tau_run[i] = qfrc
                if i == 0:  # where each equality's rows are, for the whole run
                    src, dst = _equality_rows(m, d)
                    # the equality rows come first: their forces are efc_force[:nrow]
                    nrow = int(src.max()) + 1 if src.size else 0
                    forces, xpos = np.empty((hi - lo, nrow)), np.empty((hi - lo, *site_xpos.shape))
                if nrow:
                    forces[i], xpos[i] = d.efc_force[:nrow], site_xpos
            if nrow:  # copies: the numbers of a gather at every step
                efc[lo:hi, dst] = forces[:, src]
                where[lo:hi] = xpos[:, sites]
        for i in range(2):
            f_toe = efc[:, 3 * lay.eq[i] : 3 * lay.eq[i] + 3]
            f_lat = efc[:, 3 * lay.eq_twist[i] : 3 * lay.eq_twist[i] + 3]
            grf[a:b, i] = f_toe + f_lat
            moment[a:b, i] = np.cross(where[:, 2 + i] - where[:, i], f_lat)


def _equality_rows(m: mujoco.MjModel, d: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """The equality rows of ``d``'s constraints and their slots, three an equality, in order."""
    kind = d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    rows, ids = np.flatnonzero(kind), d.efc_id[: d.nefc][kind]
    src = np.concatenate([rows[ids == e] for e in range(m.neq)])
    dst = np.concatenate([3 * e + np.arange((ids == e).sum()) for e in range(m.neq)])
    return src, dst


class Pipeline:
    """The inverse pass of one window, taking blocks of steps as the forward run makes them.

    :meth:`submit` queues a block on the pass's thread pool (``mj_inverse`` of one block
    runs while the forward run's next chunk steps: MuJoCo's rollout releases the GIL), each
    block on a free model copy; leaving the ``with`` waits for every block and shuts the
    pool. :attr:`result` is then the pass's ``(qfrc_inverse, grf, foot_moment)``:

    * ``qfrc_inverse`` (nwindow, nv): generalized forces that must act (N m; N for the slides,
      ideally zero); :func:`joint_torques` splits it;
    * ``grf`` (nwindow, 2, 3): the reaction force on each hind foot (N, world frame; zero in
      swing);
    * ``foot_moment`` (nwindow, 2, 3): the ground's moment on each hind foot about its toe
      (N m, world frame; zero in swing and in a ``connect`` stance).

    Each stance equality's three constraint rows are the force on its foot site: the toe's and
    the lateral point's add up to the GRF, and the lateral point's force about the toe is the
    moment (along the line between the two points the pair has a component that is the
    solver's, not the ground's; it has no moment about the toe).
    """

    def __init__(self, ipass: InversePass, n: int):
        self._pass = ipass
        nv = ipass.model.nv
        self.result = (np.zeros((n, nv)), np.zeros((n, 2, 3)), np.zeros((n, 2, 3)))
        self._free: queue.SimpleQueue = queue.SimpleQueue()
        for c in ipass._copies:
            self._free.put(c)
        self._pool = ThreadPoolExecutor(len(ipass._copies))
        self._jobs: list = []

    def __enter__(self) -> Pipeline:
        return self

    def __exit__(self, *exc) -> None:
        try:
            for job in self._jobs:
                if exc[0] is None:
                    job.result()
                else:
                    job.cancel()
        finally:
            self._pool.shutdown(wait=True)

    def submit(self, rows: Rows, a: int, b: int) -> None:
        """Queue window steps ``[a, b)`` (from ``rows.first``), one block a thread."""
        cuts = np.linspace(a, b, len(self._pass._copies) + 1).astype(int)
        for lo, hi in itertools.pairwise(cuts):
            if hi > lo:
                self._jobs.append(self._pool.submit(self._run, rows, int(lo), int(hi)))

    def _run(self, rows: Rows, a: int, b: int) -> None:
        m, d = self._free.get()
        try:
            self._pass._block(rows, m, d, a, b, *self.result)
        finally:
            self._free.put((m, d))
