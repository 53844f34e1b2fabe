"""The forward run of the 33-DOF lizard on a plan: rollouts between contact switches, checked.

Every joint but the root slides is a PD position servo on its planned angle and rate; at each
contact switch :class:`~lizard_mj.biomech.mechanics.Mechanics` pins or frees a foot and sets
the servos of the new phase, and the steps between switches run in one
:func:`mujoco.rollout.rollout`. :func:`check_run` refuses a run that diverged or whose joints
could not follow the plan.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence

import mujoco
import numpy as np
from mujoco import rollout

from lizard_mj.biomech.layout import CONTROL_SPEC, STATE_SPEC
from lizard_mj.biomech.model import SIDES
from lizard_mj.biomech.plan import Plan
from lizard_mj.biomech.runs import ForwardRun
from lizard_mj.errors import LizardInputError
from lizard_mj.mjutil import warning_counts

#: A joint this far off its planned angle (rad) means the run is not the motion asked for.
MAX_TRACKING_ERROR = math.radians(20.0)


def forward_run(
    sim,
    plan: Plan,
    nstep: int,
    marks: Sequence[int] = (),
    until: Callable | None = None,
    on_chunk: Callable | None = None,
    state0: np.ndarray | None = None,
    scratch: dict | None = None,
) -> ForwardRun:
    """The forward run of ``nstep`` steps on ``plan`` by ``sim`` (a :class:`GaitSim`).

    Chunked between contact switches: at each, the stance changes (a braced plastic impact at
    a touch-down) and the servos take the new phase's set-up; each chunk is one
    :func:`mujoco.rollout.rollout`; the steps ``marks`` cut them too, a cut that changes no
    bit (the solver's warm start goes on across it). At each mark
    the run so far is shown to ``until(k, start, after, sensor, stance)`` (arrays of its
    first ``k`` steps), if given, and it stops there when that returns True.
    ``on_chunk(k0, k1, start, after, sensor, anchors, anchor_quat, stance)`` is told of each chunk
    ``[k0, k1)`` once its rows are final (the inverse pass starts on them while the next
    chunk steps). ``state0`` (a FULLPHYSICS state, no foot pinned) starts the run instead of
    the plan's rest state (:meth:`GaitSim.initial_state`). ``scratch``, a dict the caller
    keeps, holds the run's arrays from one run to the next (the rows a run writes are paged in
    once, not at every run): the returned arrays are then views into it, valid until the next
    run with the same ``scratch``.

    Raises:
        LizardInputError: the run diverges or a joint cannot follow its plan.
    """
    m, d, lay, mech = sim.model, sim.data, sim.layout, sim.mech
    m.body_pos[lay.root][2] = plan.hip_height
    reps = -(-nstep // sim.n_period)
    stance = np.tile(plan.stance, (reps, 1))[:nstep]
    # Servo inputs of one period, repeated: ctrl = target + (kv/kp) target rate.
    ctrl = lay.servo_inputs(plan.q, plan.qd)

    if state0 is None:
        sim.initial_state(plan)
    else:
        mujoco.mj_resetData(m, d)
        mujoco.mj_setState(m, d, state0, STATE_SPEC)
    nstate = mujoco.mj_stateSize(m, STATE_SPEC)
    start = _rows(scratch, "start", nstep, (nstate,))
    after = _rows(scratch, "after", nstep, (nstate,))
    sensor = _rows(scratch, "sensor", nstep, (m.nsensordata,))
    # every chunk writes its rows of these three whole (a run cut short keeps only those)
    anchors = _rows(scratch, "anchors", nstep, (2, 3))
    anchor_quat = _rows(scratch, "anchor_quat", nstep, (2, 4))
    control = _rows(scratch, "control", nstep, (lay.ncontrol,))
    inputs = np.empty(lay.ncontrol)  # ctrl, eq_active, mocap_pos, mocap_quat
    # the steps k >= 1 whose stance differs from step k - 1's, from one period of the plan
    n = sim.n_period
    once = np.flatnonzero(np.any(plan.stance != np.roll(plan.stance, 1, axis=0), axis=1))
    switch = (once[None, :] + n * np.arange(reps)[:, None]).ravel()
    switch = switch[(switch >= 1) & (switch < nstep)]
    checks = {int(k) for k in marks if 0 < k < nstep}
    bounds = sorted({0, *switch.tolist(), *checks, nstep})
    carry = checks - set(switch.tolist())
    active = [False, False]
    touchdowns: list[dict] = []
    rd = sim.rollout_data
    mujoco.mj_resetData(m, rd)
    mocap = lay.mocap
    for k0, k1 in itertools.pairwise(bounds):
        mujoco.mj_forward(m, d)
        want = [bool(v) for v in stance[k0]]
        for i in range(2):
            if want[i] and not active[i]:
                touchdowns.append(
                    {
                        "foot": SIDES[i],
                        "step": k0,
                        "t": k0 * sim.dt,
                        "anchor": d.site_xpos[lay.toe_site[i]].tolist(),
                        "toe_speed_m_s": mech.toe_speed(m, d, i),
                    }
                )
        landing, pinned, hit = mech.switch_stance(m, d, want)
        active = want
        if hit is not None:
            lam, carried = hit
            joint_impulse = {
                n: float(carried[lay.hinge_dof[j]]) for j, n in enumerate(lay.hinge_names)
            }
            for td in touchdowns[-len(landing) :]:
                td["toe_impulse_Ns"] = lam[pinned.index(SIDES.index(td["foot"]))].tolist()
                td["joint_impulse_Nms"] = joint_impulse
        mech.set_phase(m, active)
        anchors[k0:k1] = d.mocap_pos[mocap]
        anchor_quat[k0:k1] = d.mocap_quat[mocap]
        mujoco.mj_getState(m, d, inputs, CONTROL_SPEC)
        control[k0:k1, : m.nu] = ctrl[np.arange(k0, k1) % sim.n_period]
        control[k0:k1, m.nu :] = inputs[m.nu :]  # the chunk's stance and anchors
        mujoco.mj_getState(m, d, start[k0], STATE_SPEC)
        rollout.rollout(  # shapes are right by construction: skip the wrapper's checks
            [m],
            [rd],
            start[None, k0],
            control[None, k0:k1],
            control_spec=CONTROL_SPEC,
            nstep=k1 - k0,
            state=after[None, k0:k1],
            sensordata=sensor[None, k0:k1],
            # a rollout starts its constraint solver cold; at a mark that is no contact switch
            # it goes on warm, as one rollout across the mark would, so marks change no bit
            initial_warmstart=rd.qacc_warmstart[None].copy() if k0 in carry else None,
            skip_checks=True,
        )
        start[k0 + 1 : k1] = after[k0 : k1 - 1]
        if on_chunk is not None:
            on_chunk(k0, k1, start, after, sensor, anchors, anchor_quat, stance)
        mujoco.mj_setState(m, d, after[k1 - 1], STATE_SPEC)
        mujoco.mj_setState(m, d, control[k1 - 1], CONTROL_SPEC)
        if not np.all(np.isfinite(after[k1 - 1])):
            break
        if (
            until is not None
            and k1 in checks
            and until(k1, start[:k1], after[:k1], sensor[:k1], stance[:k1])
        ):
            start, after, sensor = start[:k1], after[:k1], sensor[:k1]
            anchors, anchor_quat = anchors[:k1], anchor_quat[:k1]
            control, stance = control[:k1], stance[:k1]
            break
    mech.set_phase(m, (False, False))
    warnings = warning_counts([rd, d])
    check_run(sim, plan, start, after, warnings)
    return ForwardRun(
        start, after, sensor, anchors, anchor_quat, control, stance, touchdowns, warnings
    )


def _rows(scratch: dict | None, name: str, n: int, shape: tuple) -> np.ndarray:
    """An uninitialised (n, *shape) array: new, or the first n rows of ``scratch[name]``."""
    if scratch is None:
        return np.empty((n, *shape))
    buf = scratch.get(name)
    if buf is None or len(buf) < n or buf.shape[1:] != shape:
        buf = scratch[name] = np.empty((n, *shape))
    return buf[:n]


def check_run(sim, plan: Plan, start: np.ndarray, after: np.ndarray, warnings: dict) -> None:
    """Raise if the run diverged or a joint could not follow its plan."""
    finite = bool(np.all(np.isfinite(after)))
    if warnings or not finite:
        raised = ", ".join(f"{k} x{v}" for k, v in warnings.items()) or "none"
        raise LizardInputError(
            f"the simulation diverged ({'' if finite else 'non-finite state, '}MuJoCo "
            f"warnings: {raised}): the gait is too violent for the servos at this step; "
            "try a smaller `timestep`"
        )
    lay = sim.layout
    every = np.arange(0, len(start), 5)  # every 5th step catches a joint that lost it
    qpos = start[every, 1 : 1 + sim.model.nq]
    err = np.abs(qpos[:, lay.hinge_qpos] - plan.q[every % sim.n_period])
    if sim.cfg.yaw_hold == "stance":  # the yaw is not held in flight: an outcome
        err[:, lay.hinge_names.index("root_yaw")] = 0.0
    worst = int(np.argmax(err.max(axis=0)))
    if err[:, worst].max() > MAX_TRACKING_ERROR:
        raise LizardInputError(
            f"{lay.hinge_names[worst]} cannot follow the gait: "
            f"{math.degrees(err[:, worst].max()):.1f} deg off its plan (limit "
            f"{math.degrees(MAX_TRACKING_ERROR):.0f} deg); the motion is too fast or the "
            "legs leave their workspace"
        )
