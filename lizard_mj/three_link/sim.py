"""Forward simulation of the three-link lizard in MuJoCo (paper section 2C, Fig 3b).

One evaluation runs the model forward from the desired state at t = 0 for
``warmup_periods + measure_periods`` pelvis periods and measures the last one:

* the pelvis (posterior body) yaw is held on q2 = 20 deg sin(2 pi t / Tp) by the ``root_yaw``
  PD servo; that servo supplies the whole external yaw moment on the body, and the ground
  reaction moment is what is left of it once the GRF's own moment about the posterior body's
  centre of mass is taken away: M_z = tau_root_yaw - (p_foot - x_2) x f;
* waist and tail PD servos track J_d,i = a_i sin(2 pi t / Tp + b_i) (Eq 1);
* the GRF (:mod:`lizard_mj.three_link.grf`) pushes the posterior body;
* the objective is F = integral over the measured period of Tbw^2 + Tbt^2 (Eq 2).

Batches of design vectors run through :func:`mujoco.rollout.rollout` (threaded C++ loop);
every time-dependent input is precomputed as an open-loop control sequence: actuator targets
and the GRF, each sampled at the middle of its step (second-order accurate hold).
"""

from __future__ import annotations

import math
import os

import mujoco
import numpy as np
from mujoco import rollout

from lizard_mj import defaults
from lizard_mj.errors import LizardInputError
from lizard_mj.mjutil import check_fits, warning_counts
from lizard_mj.three_link import grf as grf_mod
from lizard_mj.three_link.config import Evaluation, TheoryConfig, Undulation
from lizard_mj.three_link.measure import (  # noqa: F401 (the sensor layout, re-exported)
    MAX_TRACKING_ERROR,
    S_PX,
    S_PY,
    S_T,
    S_TT,
    S_TW,
    S_TY,
    S_W,
    S_YAW,
    foot_positions,
    measure,
)
from lizard_mj.three_link.model import SERVO_BANDWIDTH, VARIANTS, Morphology, compile_model

CONTROL_SPEC = int(mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_XFRC_APPLIED)
STATE_SPEC = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
#: Memory one step of a three-link run keeps at its peak (B), a generous bound.
BYTES_PER_STEP = 2000


class ThreeLinkSim:
    """Batched forward simulator of the three-link model for one morphology and gait.

    Args:
        morph: Link sizes and masses.
        cfg: Gait settings.
        integrator: MuJoCo integrator (``RK4`` as the paper, or ``Euler``, ``implicit``,
            ``implicitfast``).
        timestep: Step size (s); None keeps the file's 2.5e-5 s.
        nthread: Threads for :func:`mujoco.rollout.rollout`; None uses every core.
        servo_bandwidth: Bandwidth of the PD servos (rad/s); see ``mjcf/README.md``.
    """

    def __init__(
        self,
        morph: Morphology = VARIANTS["a"],
        cfg: TheoryConfig | None = None,
        *,
        integrator: str = defaults.THREE_LINK_INTEGRATORS[0],
        timestep: float | None = None,
        nthread: int | None = None,
        servo_bandwidth: float = SERVO_BANDWIDTH,
    ) -> None:
        self.morph = morph.validate()
        self.cfg = (cfg or TheoryConfig()).validate()
        self.integrator = integrator
        self.model = compile_model(
            morph, integrator=integrator, timestep=timestep, servo_bandwidth=servo_bandwidth
        )
        m, c = self.model, self.cfg
        self.dt = float(m.opt.timestep)
        steps = c.period / self.dt
        if abs(steps - round(steps)) > 1e-6 * steps:
            raise LizardInputError(
                f"timestep {self.dt:g} s must divide the period {c.period:g} s into whole steps"
            )
        self.n_period = round(steps)
        self.nstep = self.n_period * (c.warmup_periods + c.measure_periods)
        hint = "a larger `timestep` or fewer `warmup_periods`"
        check_fits(self.nstep, BYTES_PER_STEP, "a three-link run", hint)
        self.window = slice(self.n_period * c.warmup_periods, self.nstep)
        self.t = self.dt * np.arange(self.nstep)
        self.omega = 2 * math.pi / c.period
        self.total_mass = float(m.body_subtreemass[1])

        nthread = nthread or os.cpu_count() or 1
        self.datas = [mujoco.MjData(m) for _ in range(max(1, nthread))]

        self.act = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i): i for i in range(m.nu)}
        kp = m.actuator_gainprm[:, 0]
        kv = -m.actuator_biasprm[:, 2]
        self._lead = kv / kp  # ctrl = q_d + (kv/kp) qdot_d  =>  PD on position and velocity error

        # Inputs sampled at the middle of each step.
        tm = self.t + 0.5 * self.dt
        fx, fy, side, tau = grf_mod.grf(tm, c.period, c.duty, c.fx_peak, c.fy_peak, c.first_stance)
        self.fx, self.fy, self.side, self.tau = fx, fy, side, tau
        self._xfrc = np.zeros((self.nstep, 6 * m.nbody))
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "posterior")
        self._xfrc[:, 6 * b] = fx
        self._xfrc[:, 6 * b + 1] = fy

        # sin and cos of the phase at step starts and mid-steps, for the desired motion.
        self._grid = {
            "start": (np.sin(self.omega * self.t), np.cos(self.omega * self.t)),
            "mid": (np.sin(self.omega * tm), np.cos(self.omega * tm)),
        }

        # Initial lateral COM velocity that makes the mean lateral velocity zero (straight run).
        impulse = np.cumsum(fy[: self.n_period]) * self.dt
        self.vy0 = -float(np.mean(impulse)) / self.total_mass

    # ----------------------------------------------------------------- trajectories
    def desired(self, x: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Desired (yaw, waist, tail) angles and rates at times ``t``.

        Args:
            x: Design vector ``[a1, b1, a2, b2]`` (rad).
            t: Times (s), shape (n,).

        Returns:
            ``q`` and ``qdot``, each (n, 3): pelvis yaw q2 and joint angles J_d,1, J_d,2 (rad,
            rad/s).
        """
        wt = self.omega * np.asarray(t, dtype=float)
        return self._desired(x, np.sin(wt), np.cos(wt))

    def _desired_on_grid(self, x: np.ndarray, where: str) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`desired` on the step grid (``"start"`` or ``"mid"``), without new sines."""
        return self._desired(x, *self._grid[where])

    def _desired(
        self, x: np.ndarray, s: np.ndarray, c: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """A sin(wt + b) = A cos b sin wt + A sin b cos wt, from sin wt and cos wt."""
        a1, b1, a2, b2 = x
        amp = np.array([self.cfg.pelvis_amplitude, a1, a2])
        ph = np.array([0.0, b1, b2])
        ca, sa = amp * np.cos(ph), amp * np.sin(ph)
        q = np.outer(s, ca) + np.outer(c, sa)
        qd = self.omega * (np.outer(c, ca) - np.outer(s, sa))
        return q, qd

    def initial_state(self, x: np.ndarray) -> np.ndarray:
        """Full physics state at t = 0: on the desired motion, COM at (V0, vy0) m/s."""
        m, d = self.model, self.datas[0]
        q, qd = self.desired(x, np.zeros(1))
        mujoco.mj_resetData(m, d)
        d.qpos[2:5] = q[0]
        d.qvel[2:5] = qd[0]
        mujoco.mj_forward(m, d)
        jac = np.zeros((3, m.nv))
        mujoco.mj_jacSubtreeCom(m, d, jac, 1)
        # Slides move the COM one to one; solve for the slide rates that give the COM velocity.
        d.qvel[0] = self.cfg.speed - jac[0, 2:] @ d.qvel[2:]
        d.qvel[1] = self.vy0 - jac[1, 2:] @ d.qvel[2:]
        state = np.empty(mujoco.mj_stateSize(m, STATE_SPEC))
        mujoco.mj_getState(m, d, state, STATE_SPEC)
        return state

    def servo_targets(self, x: np.ndarray) -> np.ndarray:
        """Servo ``ctrl`` for every step (nstep, nu): q_d + (kv/kp) qdot_d at mid-step."""
        q, qd = self._desired_on_grid(x, "mid")
        ctrl = np.empty((self.nstep, self.model.nu))
        for col, name in enumerate(("root_yaw", "waist", "tail")):
            i = self.act[name]
            ctrl[:, i] = q[:, col] + self._lead[i] * qd[:, col]
        return ctrl

    def controls(self, x: np.ndarray) -> np.ndarray:
        """Open-loop control sequence (nstep, nu + 6 nbody): servo targets, then xfrc_applied."""
        return np.hstack([self.servo_targets(x), self._xfrc])

    # ------------------------------------------------------------------- running
    def rollout(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict[str, int]]:
        """Run a batch of design vectors forward.

        Args:
            X: Design vectors, shape (nbatch, 4) (rad).

        Returns:
            ``state`` (nbatch, nstep, nstate) after each step, ``sensordata``
            (nbatch, nstep, nsensor) at the start of each step, and MuJoCo warning counts.
        """
        X = np.atleast_2d(np.asarray(X, dtype=float))
        for x in X:
            Undulation.from_vector(x)
        init = np.stack([self.initial_state(x) for x in X])
        ctrl = np.stack([self.controls(x) for x in X])
        datas = self.datas[: max(1, min(len(self.datas), len(X)))]
        for d in datas:
            mujoco.mj_resetData(self.model, d)
        state, sens = rollout.rollout(
            self.model, datas, init, ctrl, control_spec=CONTROL_SPEC, nstep=self.nstep
        )
        warnings = warning_counts(datas)
        if not np.all(np.isfinite(state)) or "BADQACC" in warnings:
            raise LizardInputError(
                "the simulation diverged (non-finite state); reduce the timestep or amplitudes"
            )
        return state, sens, warnings

    def evaluate(self, X: np.ndarray) -> list[Evaluation]:
        """Evaluate a batch of design vectors (see :class:`Evaluation`).

        Each evaluation's ``series`` holds, over the measured window: ``waist_torque``,
        ``tail_torque``, ``yaw_torque``, ``grm``, ``grf_moment`` (N m), ``fx``, ``fy`` (N),
        ``side``, ``yaw``, ``waist``, ``tail`` and their desired values ``*_desired`` (rad),
        ``pelvis_x``, ``pelvis_y``, ``foot_x``, ``foot_y`` (m).
        """
        X = np.atleast_2d(np.asarray(X, dtype=float))
        state, sens, warnings = self.rollout(X)
        out = []
        for x, st, s in zip(X, state, sens, strict=True):
            out.append(self._measure(x, st, s, warnings))
        return out

    def step_average_torques(self, x: np.ndarray, state: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Servo torque averaged over each step (trapezoid), shape (nstep, nu).

        MuJoCo's ``actuatorfrc`` sensor samples the force at the start of a step, against a
        target that is held over the step (sampled at mid-step). With servos this stiff that
        sample is biased by kp * qdot * dt / 2, first order in dt and larger than the torques
        left at the optimum. The mean of the force at the start and at the end of the step,
        both against the step's target, is the force the step integrated, to second order.
        """
        m = self.model
        ctrl = self.servo_targets(x)
        qpos = state[:, 1 : 1 + m.nq]
        qvel = state[:, 1 + m.nq : 1 + m.nq + m.nv]
        start = s[:, [S_TW, S_TT, S_TY]]
        order = [self.act["waist"], self.act["tail"], self.act["root_yaw"]]
        end = np.empty_like(start)
        for col, i in enumerate(order):
            j = m.actuator_trnid[i, 0]
            gear = m.actuator_gear[i, 0]
            qa, da = m.jnt_qposadr[j], m.jnt_dofadr[j]
            gain, bias = m.actuator_gainprm[i, 0], m.actuator_biasprm[i, :3]
            force = (
                gain * ctrl[:, i]
                + bias[0]
                + bias[1] * gear * qpos[:, qa]
                + bias[2] * gear * qvel[:, da]
            )
            end[:, col] = force * gear
        return 0.5 * (start + end)

    def trajectory(self, x: np.ndarray, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions and velocities at every step boundary, (nstep + 1, nq) and (nstep + 1, nv).

        Args:
            x: Design vector the run started from (its initial state is row 0).
            state: Rollout state (nstep, nstate) after each step.
        """
        m = self.model
        s0 = self.initial_state(x)
        qs, vs = slice(1, 1 + m.nq), slice(1 + m.nq, 1 + m.nq + m.nv)
        return np.vstack([s0[qs], state[:, qs]]), np.vstack([s0[vs], state[:, vs]])

    def midpoints(
        self, x: np.ndarray, state: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each step's midpoint: mean position and velocity of its ends, and dv / dt.

        Returns:
            ``q`` (nstep, nq), ``qdot`` (nstep, nv) and ``qacc`` (nstep, nv): the state at
            which the step's average force acts, to second order, whatever the integrator.
        """
        Q, V = self.trajectory(x, state)
        return 0.5 * (Q[:-1] + Q[1:]), 0.5 * (V[:-1] + V[1:]), (V[1:] - V[:-1]) / self.dt

    def inverse_dynamics(self, x: np.ndarray, state: np.ndarray) -> np.ndarray:
        """Generalised forces that produced a recorded trajectory, by :func:`mujoco.mj_inverse`.

        For each step k the acceleration is (v_k+1 - v_k) / dt, taken at the step's midpoint
        state ((q_k + q_k+1)/2, (v_k + v_k+1)/2): the force averaged over the step, to second
        order, whatever the integrator. (With the Euler integrator and ``mjENBL_INVDISCRETE``
        the start-of-step state reproduces the forward pass exactly instead.)

        Args:
            x: Design vector the trajectory was run with.
            state: Rollout state (nstep, nstate) after each step, starting from
                :meth:`initial_state`.

        Returns:
            ``qfrc_inverse`` per step, (nstep, nv): the actuator force on actuated DOFs plus
            the applied GRF mapped to the root DOFs.
        """
        m = self.model
        qm, vm, am = self.midpoints(x, state)
        xfrc = self._xfrc.reshape(self.nstep, m.nbody, 6)
        d = mujoco.MjData(m)
        out = np.empty((self.nstep, m.nv))
        for k in range(self.nstep):
            d.qpos[:] = qm[k]
            d.qvel[:] = vm[k]
            d.qacc[:] = am[k]
            d.xfrc_applied[:] = xfrc[k]
            mujoco.mj_inverse(m, d)
            out[k] = d.qfrc_inverse
        return out

    def _foot_positions(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World position of the stance foot at every step (:func:`.measure.foot_positions`)."""
        return foot_positions(self, s)

    def _measure(
        self, x: np.ndarray, state: np.ndarray, s: np.ndarray, warnings: dict[str, int]
    ) -> Evaluation:
        """The :class:`Evaluation` of one rollout (:func:`.measure.measure`)."""
        return measure(self, x, state, s, warnings)
