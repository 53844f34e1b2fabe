"""Forward simulation and inverse dynamics of the biomechanical lizard (sections 3B-3C, 4).

One evaluation of a gait:

1. **Plan** (kinematic, as the authors' first period; :mod:`.plan`): the sine joint motions,
   the ground at the lowest swing-posture hind toe, the stance where the toe is at or below
   it, and the stance ankle that keeps the toe on the ground (section 3B, Fig 8). Contact
   timing is kinematic; where the foot lands is not.
2. **Forward** (dynamic): every joint but the root slides is a PD position servo on its
   planned angle and rate; nothing prescribes the root's x, y. The run goes through
   :func:`mujoco.rollout.rollout` in chunks between contact switches; at each switch the
   contact and servo mechanics (:mod:`.mechanics`) pin or free a foot (``weld``, the paper's
   Eq 11, or ``connect``) with a braced plastic impact and set the servos of the new phase.
   In flight no horizontal force acts, so the centre of mass coasts; the pelvis yaw is held
   by the head servo, as the paper prescribes (``yaw_hold="always"``), or left free
   (``yaw_hold="stance"``: no external moment in flight).
3. **Inverse** (:mod:`.inverse`): :func:`mujoco.mj_inverse` (``mjENBL_INVDISCRETE``) over
   the measured period gives every joint torque and each stance foot's reaction force and
   moment from the recorded qpos, qvel and qacc; it must reproduce the forward actuator forces
   (Eqs 10-20).

The integrator is MuJoCo's ``discrete`` (constraints and the implicit servo update solved in
one metric, M + hD + h^2 K); ``implicitfast`` solves the stance constraint in M alone and lets
a welded foot and its braced leg chatter. Every torque and cost is the force that acts over
a step (:meth:`.Mechanics.implicit_share`), which does not depend on the integrator.
"""

from __future__ import annotations

import contextlib
import math
import time
from dataclasses import replace

import mujoco
import numpy as np

from lizard_mj.biomech.forward import MAX_TRACKING_ERROR, forward_run
from lizard_mj.biomech.gait import GaitConfig, GaitParams
from lizard_mj.biomech.inverse import InversePass, Rows, joint_torques
from lizard_mj.biomech.layout import CONTROL_SPEC, STATE_SPEC, Layout
from lizard_mj.biomech.mechanics import Mechanics
from lizard_mj.biomech.model import (
    COST_JOINTS,
    INTEGRATORS,
    MORPHOLOGIES,
    SERVO_BANDWIDTH,
    SIDES,
    Morphology,
    compile_model,
)
from lizard_mj.biomech.plan import Plan, leg_frames, make_plan, zxy_angles
from lizard_mj.biomech.runs import ForwardRun, GaitRun
from lizard_mj.biomech.warm import PERIODIC_TOL, Chain, Deviation
from lizard_mj.biomech.window import SETTLE_TOL, Window, measure_window, mirror_symmetric
from lizard_mj.errors import LizardInputError
from lizard_mj.mjutil import check_fits, on_one_blas_thread

#: Memory one step of a gait run keeps at its peak (B): 4.4 kB measured at 40 periods.
BYTES_PER_STEP = 5000

__all__ = [
    "CONTROL_SPEC",
    "MAX_TRACKING_ERROR",
    "STATE_SPEC",
    "ForwardRun",
    "GaitRun",
    "GaitSim",
    "Plan",
    "zxy_angles",
]


class GaitSim:
    """Forward simulator of the biomechanical lizard for one morphology and gait settings.

    Args:
        morph: Sizes and masses (Table 2 by default).
        cfg: Gait settings.
        integrator: ``discrete`` (default), ``implicitfast`` or ``implicit``
            (:data:`~lizard_mj.biomech.model.INTEGRATORS`); ``Euler`` is accepted but its
            explicit servo damping is unstable with these gains (the run then stops with an
            error). For all of them ``mjENBL_INVDISCRETE`` is exact.
        timestep: Step (s); None keeps the file's T / 3000 = 1e-5 s.
        servo_bandwidth: PD servo bandwidth (rad/s), ``mjcf/README.md``.
        stance_timeconst: Time constant of the stance constraint (s); None keeps the file's
            3e-5 s. MuJoCo needs it >= 2 timesteps.
        grm_at: Where the GRM acts: ``root`` (the paper's virtual yaw joint at the head) or
            ``pelvis`` (on body2, through the tendon root_yaw + waist).
        nthread: Threads of the inverse-dynamics pass (default: every core, at most 8).

    Attributes:
        layout: The model's ids and index tables (:class:`~lizard_mj.biomech.layout.Layout`).
        mech: Contact and servo mechanics (:class:`~lizard_mj.biomech.mechanics.Mechanics`).
    """

    def __init__(
        self,
        morph: Morphology = MORPHOLOGIES["paper"],
        cfg: GaitConfig | None = None,
        *,
        integrator: str = INTEGRATORS[0],
        timestep: float | None = None,
        servo_bandwidth: float = SERVO_BANDWIDTH,
        stance_timeconst: float | None = None,
        grm_at: str = "root",
        nthread: int | None = None,
    ) -> None:
        self.morph = morph.validate()
        self.cfg = (cfg or GaitConfig()).validate()
        self.integrator = integrator
        self.grm_at = grm_at
        self.model = m = compile_model(
            morph,
            integrator=integrator,
            timestep=timestep,
            servo_bandwidth=servo_bandwidth,
            grm_at=grm_at,
        )
        m.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_INVDISCRETE)
        self.dt = float(m.opt.timestep)
        if stance_timeconst is not None:
            if not (math.isfinite(stance_timeconst) and stance_timeconst >= 2 * self.dt):
                raise LizardInputError(
                    f"stance_timeconst must be >= 2 timesteps ({2 * self.dt:g} s), "
                    f"got {stance_timeconst:g}"
                )
            m.eq_solref[:, 0] = stance_timeconst
        steps = self.cfg.period / self.dt
        if abs(steps - round(steps)) > 1e-6 * steps:
            raise LizardInputError(
                f"timestep {self.dt:g} s must divide the period {self.cfg.period:g} s into "
                "whole steps"
            )
        self.n_period = round(steps)
        self.nstep = self.n_period * self.cfg.periods
        hint = "a larger `timestep` or fewer `periods`"
        check_fits(self.nstep, BYTES_PER_STEP, "a gait run", hint)
        self.window = slice(self.nstep - self.n_period, self.nstep)
        self.t = self.dt * np.arange(self.nstep)
        # A gait with a period of its own (GaitParams.period_s) runs on the same number of
        # steps per period: the step and the stance constraint's time constant scale with it
        # (use_period); a gait without one runs on exactly these settings.
        self._base = (self.cfg, self.dt, m.eq_solref.copy())
        self.data = mujoco.MjData(m)
        self.rollout_data = mujoco.MjData(m)
        self.layout = Layout.from_model(m)
        #: Whether the model is left/right mirror-symmetric (:func:`.window.mirror_symmetric`).
        self.symmetric = mirror_symmetric(m)
        self.hind_foot_len = self.morph.link("hind_foot")[0]
        self.mech = Mechanics(
            m,
            self.layout,
            self.cfg,
            integrator=integrator,
            hind_foot_len=self.hind_foot_len,
            servo_bandwidth=servo_bandwidth,
        )
        self._inverse = InversePass(m, self.mech, nthread)
        self._plan_memo: dict = {}  # the last plan, for the next one's legs (make_plan's memo)
        self._dev = Deviation(m, self.layout)
        self._scratch: dict = {}  # an evaluation's run arrays (forward_run's scratch)

    @property
    def weld(self) -> bool:
        """Whether the stance is the ``weld`` one (the paper's Eq 11)."""
        return self.mech.weld

    # ---------------------------------------------------------------- period
    def use_period(self, period_s: float | None) -> None:
        """Run the following gaits at the stride period ``period_s`` (s; None: the base one).

        The number of steps per period stays :attr:`n_period` (3000 at the file's step), so
        the step becomes ``period_s / n_period`` and an evaluation costs the same at every
        period; the stance constraint's time constant keeps its number of steps (3 at the
        file's settings; MuJoCo needs >= 2). ``cfg``, ``dt``, ``t`` and the model's
        ``opt.timestep`` follow. ``None`` or the base period restores the settings the
        simulator was built with, bit for bit. :meth:`plan` calls this with the gait's own
        :attr:`~lizard_mj.biomech.gait.GaitParams.period_s`.
        """
        cfg0, dt0, solref0 = self._base
        if period_s is None or period_s == cfg0.period:
            cfg, dt, solref = cfg0, dt0, solref0
        else:
            cfg = replace(cfg0, period=float(period_s)).validate()
            dt = cfg.period / self.n_period
            solref = solref0.copy()
            solref[:, 0] *= dt / dt0
        if cfg is self.cfg:
            return
        self.cfg, self.dt = cfg, dt
        self.model.opt.timestep = dt
        self.model.eq_solref[:] = solref
        self.t = dt * np.arange(self.nstep)

    # ------------------------------------------------------------------ plan
    def plan(self, params: GaitParams, stance_depth: float = 0.0, sweep_phase: float = 0.0) -> Plan:
        """Kinematic plan of one period (section 3B); raises on a joint driven past its range.

        The gait's own period (``params.period_s``), if it has one, becomes the simulator's
        (:meth:`use_period`); otherwise the base period is restored. ``stance_depth`` (m):
        the stance toe that far below the ground (:func:`~.plan.make_plan`; 0: the paper's);
        ``sweep_phase`` (rad): the hind legs' fore-aft sweep turned by it (0: Table 3's).
        """
        self.use_period(params.period_s)
        return make_plan(
            self.model,
            self.layout,
            params,
            self.cfg,
            self.dt,
            self.n_period,
            self.hind_foot_len,
            self._plan_memo,
            stance_depth,
            sweep_phase,
        )

    def forget_plans(self) -> None:
        """Drop the legs' part of the last plan (the next plan is computed whole)."""
        self._plan_memo.clear()

    def leg_frames(self, qpos: np.ndarray) -> tuple[dict, dict]:
        """Each leg's tibia orientation and ankle point (:func:`~.plan.leg_frames`)."""
        return leg_frames(self.model, self.layout, qpos)

    def set_phase(self, stance: tuple[bool, bool] | np.ndarray) -> None:
        """Write the servo set-up of a contact phase into the model (:class:`.Mechanics`)."""
        self.mech.set_phase(self.model, stance)

    def initial_state(self, plan: Plan) -> None:
        """Put :attr:`data` on the plan at t = 0, the centre of mass at ``cfg.speed``."""
        self.mech.initial_state(self.model, self.data, plan, self.cfg.speed)

    # --------------------------------------------------------------- running
    def forward(
        self, plan: Plan, nstep: int, marks=(), until=None, on_chunk=None, state0=None, scratch=None
    ) -> ForwardRun:
        """The forward run of ``nstep`` steps on ``plan`` (:func:`.forward.forward_run`).

        It stops early at the first of the steps ``marks`` where ``until`` says so;
        ``on_chunk`` is told of each chunk of finished steps; ``state0`` starts it on a given
        state; with ``scratch`` its arrays are views into buffers kept there.

        Raises:
            LizardInputError: the run diverges or a joint cannot follow its plan.
        """
        return forward_run(self, plan, nstep, marks, until, on_chunk, state0, scratch)

    @on_one_blas_thread
    def run(
        self, params: GaitParams, *, inverse: bool = True, inverse_window: str = "last"
    ) -> GaitRun:
        """Run the gait forward for ``cfg.periods`` periods and invert the last one.

        ``inverse_window="all"`` inverts every step instead (for videos: the toe forces of
        every frame); the metrics of :func:`~lizard_mj.biomech.study.measure` need "last".

        Raises:
            LizardInputError: the gait drives a joint past its range, the simulation diverges
                (MuJoCo warning or non-finite state), or a joint cannot follow its plan.
        """
        if inverse_window not in ("last", "all"):
            raise LizardInputError(
                f"inverse_window must be 'last' or 'all', got {inverse_window!r}"
            )
        t0 = time.perf_counter()
        m, lay = self.model, self.layout
        params.validate()
        plan = self.plan(params)
        w = self.window if inverse_window == "last" else slice(0, self.nstep)
        pass_ = self._inverse.pipeline(w.stop - w.start) if inverse else contextlib.nullcontext()
        with pass_ as pipe:
            # the window in eighths: little of the inverse pass is left when the run ends
            cuts = np.linspace(w.start, w.stop, 9).astype(int)[1:-1] if inverse else ()
            feed = self._pipe_feed(pipe, w) if inverse else None
            fw = self.forward(plan, self.nstep, cuts, on_chunk=feed)
            # while the pass finishes the window's last rows
            qacc, share, act_force = self._acting(fw.start, fw.after, fw.sensor, fw.stance)
        ctrl = fw.control[:, : m.nu]
        #: Initial state and the open-loop control sequence of the last run (for benchmarks).
        self.last_inputs = (fw.start[0].copy(), fw.control.copy())
        nq, nv = m.nq, m.nv
        qpos = fw.start[:, 1 : 1 + nq]
        qvel = fw.start[:, 1 + nq : 1 + nq + nv]
        toe = np.stack([lay.sensor(fw.sensor, f"hind_{s}_toe") for s in SIDES], axis=1)
        out = GaitRun(
            params=params,
            plan=plan,
            t=self.t.copy(),
            qpos=qpos,
            qvel=qvel,
            qacc=qacc,
            ctrl=ctrl,
            stance=fw.stance,
            anchors=fw.anchors,
            anchor_quat=fw.anchor_quat,
            toe=toe,
            com=lay.sensor(fw.sensor, "com").copy(),
            com_vel=lay.sensor(fw.sensor, "com_vel").copy(),
            pelvis=lay.sensor(fw.sensor, "pelvis").copy(),
            actuator_force=act_force,
            window=w,
            tau=np.zeros((0, nv)),
            grm=np.zeros(0),
            grf=np.zeros((0, 2, 3)),
            foot_moment=np.zeros((0, 2, 3)),
            qfrc_inverse=np.zeros((0, nv)),
            touchdowns=fw.touchdowns,
            warnings=fw.warnings,
        )
        if inverse:
            out.qfrc_inverse, out.grf, out.foot_moment = pipe.result
            out.tau, out.grm = joint_torques(lay, out.qfrc_inverse, share[w])
        out.wall_s = time.perf_counter() - t0
        return out

    def eval_window(self, plan: Plan) -> Window:
        """The run and the windows of an evaluation of ``plan`` (:mod:`.window`)."""
        return measure_window(plan, self.symmetric)

    @on_one_blas_thread
    def evaluate(self, params: GaitParams, chain: Chain | None = None) -> dict[str, float]:
        """Cost (Eq 21) and gait metrics from the shortest run that measures them settled.

        The run starts in the left foot's stance, measures window by window (half a period
        on a mirror-symmetric model) from its first touch-down and stops when two windows'
        costs agree to :data:`~.window.SETTLE_TOL` (:mod:`.window`). With ``chain``
        (:class:`~.warm.Chain`) holding the settled deviations of neighbouring gaits, the run
        starts at that touch-down on the state they predict and may stop after one window
        (:mod:`.warm`); the gait's own settled deviation joins the chain, and a gait whose
        motion is the last one's (a zero amplitude at another phase) gets its numbers. There is
        no inverse pass: on every cost joint the inverse-dynamics torque equals the forward
        servo force (``mjENBL_INVDISCRETE``; ``measure`` reports their agreement, 1e-7, and a
        test holds this cost to the last period of a long run's). This is the evaluation that
        optimisation and sweeps use.

        Returns:
            ``cost_eq21`` (mean over the last window of the summed squared torques of
            q4..q33, N^2 m^2), ``cost_waist``, ``cost_tail``, ``cost_legs`` (its split),
            ``speed_m_s`` (mean horizontal centre-of-mass speed over the last period),
            ``stride_length_mm`` (speed x period: the distance covered in one stride),
            ``stride_duration_ms`` (the period: one touch-down of each foot per period),
            ``stride_frequency_hz``, ``duty_factor`` (one hind foot's stance share of its
            stride), ``flight_share`` (share of the period with both hind feet up),
            ``hip_height_mm``, ``steps`` (the run's), ``warm`` (1.0 where the run started
            on a chain's prediction).

        Raises:
            LizardInputError: as :meth:`run`.
        """
        params.validate()
        plan = self.plan(params)
        win = self.eval_window(plan)
        unit, n = win.unit, self.n_period
        key = (win.first, unit, self.cfg.period, plan.hip_height, plan.stance.tobytes())
        if chain is not None and (same := chain.repeat(key, plan.q, plan.qd)) is not None:
            return same
        guess, linear = chain.guess(key) if chain is not None and self._warm_ok(win) else (None, 0)
        run = win.from_first_landing() if guess is not None else win
        run_plan, lead = run.plan, run.first
        state0 = None if guess is None else self._dev.state(guess, run_plan.q[0], run_plan.qd[0])
        omega = 2 * math.pi / self.cfg.period

        cost_cols, sq_of = self.layout.cost_cols, {}

        def window_sq(k, start, after, sensor, stance):  # squared torques of [k - unit, k)
            if k not in sq_of:
                a = k - unit
                run = (start[a:k], after[a:k], sensor[a:k], stance[a:k])
                # column-major, as a column gather of every servo's forces is: the means over
                # the window's steps then sum in the same order, to the last bit
                sq_of[k] = np.asfortranarray(self._acting(*run, cols=cost_cols)[2]) ** 2
            return sq_of[k]

        def end_dev(k, after):  # the deviation at step k, at the first window's foot
            dev = self._dev.of(after[k - 1], run_plan.q[k % n], run_plan.qd[k % n])
            return self._dev.mirrored(dev) if win.half and (k - lead) // unit % 2 else dev

        def settled(k, *arrays) -> bool:
            if guess is not None and k == unit:  # one window: periodic from the guess?
                gap = self._dev.mismatch(end_dev(k, arrays[1]), guess, omega)
                return bool(linear and gap <= PERIODIC_TOL)
            now, before = (float(window_sq(e, *arrays).sum(axis=1).mean()) for e in (k, k - unit))
            return abs(now - before) <= SETTLE_TOL * abs(now)

        marks = run.marks(1 if guess is not None else 2)
        # the run's arrays live in buffers kept from one evaluation to the next (nothing of
        # them outlives this call): the rows a run writes are not paged in anew every time
        fw = self.forward(
            run_plan, run.longest, marks, settled, state0=state0, scratch=self._scratch
        )
        stop = len(fw.start)
        if chain is not None:
            chain.add(key, end_dev(stop, fw.after))
        sq = window_sq(stop, fw.start, fw.after, fw.sensor, fw.stance)
        vel = self.layout.sensor(fw.sensor[max(0, stop - n) : stop], "com_vel")[:, :2].mean(axis=0)
        if stop < n:  # one half window: the mirror takes the period's mean lateral speed to 0
            vel[1] = 0.0
        speed = float(np.linalg.norm(vel))
        per = dict(zip(COST_JOINTS, sq.mean(axis=0).tolist(), strict=True))
        out = {
            "cost_eq21": float(sq.sum(axis=1).mean()),
            "cost_waist": per["waist"],
            "cost_tail": per["tail"],
            "cost_legs": sum(v for j, v in per.items() if j not in ("waist", "tail")),
            "speed_m_s": speed,
            "stride_length_mm": speed * self.cfg.period * 1e3,
            "stride_duration_ms": self.cfg.period * 1e3,
            "stride_frequency_hz": 1.0 / self.cfg.period,
            "duty_factor": float(plan.stance[:, 0].mean()),
            "flight_share": float((~plan.stance.any(axis=1)).mean()),
            "hip_height_mm": plan.hip_height * 1e3,
            "steps": stop,
            "warm": float(guess is not None),
        }
        if chain is not None:
            chain.remember(key, plan.q, plan.qd, out)
        return out

    def _warm_ok(self, win: Window) -> bool:
        """Whether a run of ``win`` can start warm: no foot pinned before its first landing.

        A state carries no pin; half windows need the model's mirror too.
        """
        before = win.stance_at(win.first - 1)  # first = 0: the plan's last step
        return not before.any() and (not win.half or self._dev.mirror is not None)

    def _pipe_feed(self, pipe, w: slice):
        """An ``on_chunk`` that hands each chunk's rows in the window ``w`` to ``pipe``.

        ``pipe``'s inverse pass works on them on its threads while the forward run steps on.
        """
        nq, nv = self.model.nq, self.model.nv
        vel = slice(1 + nq, 1 + nq + nv)
        qacc = np.zeros((self.nstep, nv))

        def feed(k0, k1, start, after, sensor, anchors, anchor_quat, stance) -> None:
            a, b = max(k0, w.start), min(k1, w.stop)
            if a >= b:
                return
            qacc[a:b] = self._qacc(start[a:b], after[a:b])
            rows = Rows(
                start[:, 1 : 1 + nq], start[:, vel], qacc, stance, anchors, anchor_quat, w.start
            )
            pipe.submit(rows, a - w.start, b - w.start)

        return feed

    def _qacc(self, start: np.ndarray, after: np.ndarray) -> np.ndarray:
        """Each step's acceleration, (v' - v) / h, from its start and end states (n, nv)."""
        nq, nv = self.model.nq, self.model.nv
        return (after[:, 1 + nq : 1 + nq + nv] - start[:, 1 + nq : 1 + nq + nv]) / self.dt

    def _acting(
        self,
        start: np.ndarray,
        after: np.ndarray,
        sensor: np.ndarray,
        stance: np.ndarray,
        cols: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each step's acceleration and the servo forces that act over it.

        From the forward run's states at the steps' start and end (mjSTATE_FULLPHYSICS rows),
        its sensor rows and stance flags. Returns ``qacc`` (n, nv), the integrator's share
        (:meth:`.Mechanics.implicit_share`, n, nu) and the acting forces, the start forces
        less it; with ``cols`` those two for these actuators only.
        """
        nq, nv = self.model.nq, self.model.nv
        qvel = start[:, 1 + nq : 1 + nq + nv]
        qacc = self._qacc(start, after)
        share = self.mech.implicit_share(stance, qvel, qacc, self.dt, cols)
        act = self.layout.act_sensor if cols is None else self.layout.act_sensor[cols]
        return qacc, share, sensor[:, act] - share
