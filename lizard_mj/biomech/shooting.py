"""The free lizard's stride map: how much help a stride needs, and shooting for an unaided one.

The residual servos of :mod:`.free` help the free trunk; taken away, the search's gait tips
over within two periods (``docs/free_trunk.md``). That is a statement about one start state.
This module asks it of the gait: is there a state from which the lizard, driven by the same
open-loop servo targets with the residual servos at ``s`` times their gains, comes back to
that state one period later? Such a state is a fixed point of the stride map

    P_s: z(k0) -> z(k0 + N)

(N steps a period, the plan's step k0 at both ends; z the state without the horizontal
position root_x, root_y, which the floor does not see). Three tools:

* :func:`scan`: forward runs at a list of scales (how far down the stride survives);
* :func:`newton` (one scale) and :func:`follow` (continuation toward ``s = 0``): Newton's
  method on P_s(z) - z, P's Jacobian by forward differences in one batched
  :func:`mujoco.rollout.rollout`, a trust region and a backtracking line search. The
  Jacobian's eigenvalues at a fixed point are its Floquet multipliers (:func:`floquet`);
* :func:`smoothness`: how much the map's image moves per unit of start-state change at
  several sizes of change (a contact that comes or goes between two nearby starts shows as
  a jump that no Jacobian describes).

Only MuJoCo steps the lizard: contacts, servos and integrator are those of
:class:`~.free.FreeSim`. Lengths in m and rad; the scaled coordinates (``StrideMap.scale``)
take velocities times the period, so a closure of 1e-3 is 1 mm, 1 mrad, or a rate that moves
a coordinate that far in one period.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import rollout

from lizard_mj.biomech import free_study
from lizard_mj.biomech.compliant import Stance
from lizard_mj.biomech.free import CTRL, STATE, FreeSim
from lizard_mj.biomech.gait import GaitParams
from lizard_mj.errors import LizardInputError

#: Newton's settings: closure tolerance (scaled norm of P(z) - z), most iterations, the
#: forward-difference step (scaled units; 1e-3 spans the map's small jumps, see
#: :func:`smoothness`), the trust region (largest step, scaled) and the line search's halvings.
SHOOTING = {"tol": 2e-3, "max_iter": 8, "fd_step": 1e-3, "max_step": 0.3, "halvings": 8}


def _scale(residual_scale: float) -> float:
    """A residual scale, checked to lie in [0, 1]."""
    if not (math.isfinite(residual_scale) and 0.0 <= residual_scale <= 1.0):
        raise LizardInputError(f"residual scale must be in [0, 1], got {residual_scale}")
    return float(residual_scale)


class StrideMap:
    """The free lizard's stride map for one gait and residual scale, batched over starts.

    Args:
        sim: The free-trunk simulator.
        params: The gait (its plan and start come from :meth:`.FreeSim.start_state`).
        residual_scale: The residual servos' gains, times their full gains (0: none).
        nthread: Threads of the batched rollouts (default 2).
    """

    def __init__(
        self, sim: FreeSim, params: GaitParams, residual_scale: float = 0.0, nthread: int = 2
    ) -> None:
        if sim.stance != Stance():  # one rollout a period: the braced stance's gains only
            raise LizardInputError("the stride map runs the braced stance only (FreeSim.stance)")
        self.sim, self.params, self.residual_scale = sim, params, _scale(residual_scale)
        plan, k0, _, _ = sim.start_state(params)
        self.plan, self.k0 = plan, k0
        rm, m, lay = sim.rail.model, sim.model, sim.rail.layout
        # the gait's step and the body plane at its hip height, set again before each batch
        self._setup = (float(rm.opt.timestep), rm.body_pos.copy())
        self._apply()
        self.n = n = sim.rail.n_period
        self.period_s = n * float(m.opt.timestep)
        ctrl = np.zeros((n, m.nu))
        ctrl[:, : rm.nu] = lay.servo_inputs(plan.q, plan.qd)[(k0 + np.arange(n)) % n]
        self.ctrl = ctrl
        self.q_xy = np.array([m.jnt_qposadr[m.joint(j).id] for j in ("root_x", "root_y")])
        self.q_keep = np.setdiff1d(np.arange(m.nq), self.q_xy)
        self.nz = len(self.q_keep) + m.nv
        # scaled units (z = scale * x): positions as they are (m, rad), velocities times the
        # period (the distance they carry a coordinate in one period)
        self.scale = np.concatenate([np.ones(len(self.q_keep)), np.full(m.nv, 1.0 / self.period_s)])
        self.datas = [mujoco.MjData(m) for _ in range(max(1, nthread))]
        self.evaluations = 0

    def _apply(self) -> None:
        """The simulator's model set up for this map (another run may have changed it)."""
        m = self.sim.model
        m.opt.timestep, m.body_pos[:] = self._setup
        self.sim.set_residuals(self.residual_scale)

    def at_scale(self, residual_scale: float) -> StrideMap:
        """The same gait's map with the residual servos at another scale (no new plan)."""
        other = copy.copy(self)
        other.residual_scale, other.evaluations = _scale(residual_scale), 0
        return other

    def z_of(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """The map's coordinates of a state (qpos, qvel of the free model)."""
        return np.concatenate([qpos[self.q_keep], qvel])

    def qpos_qvel(self, z: np.ndarray, xy: np.ndarray | None = None) -> tuple:
        """A free-model qpos and qvel from map coordinates, root_x and root_y at ``xy``."""
        m = self.sim.model
        qpos = np.zeros(m.nq)
        qpos[self.q_keep] = z[: len(self.q_keep)]
        if xy is not None:
            qpos[self.q_xy] = xy
        return qpos, z[len(self.q_keep) :].copy()

    def __call__(self, zs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Images P(z) of start states (b, nz), and whether each run fell (b,)."""
        m, d = self.sim.model, self.datas[0]
        self._apply()
        zs = np.atleast_2d(zs)
        states = np.zeros((len(zs), mujoco.mj_stateSize(m, STATE)))
        for i, z in enumerate(zs):
            mujoco.mj_resetData(m, d)
            d.qpos[:], d.qvel[:] = self.qpos_qvel(z)
            mujoco.mj_getState(m, d, states[i], STATE)
        out, sensor = rollout.rollout(
            m, self.datas, states, self.ctrl[None], control_spec=CTRL, nstep=self.n
        )
        self.evaluations += len(zs)
        fell = np.zeros(len(zs), dtype=bool)
        for i in range(len(zs)):
            fell[i] = self.sim._fall(out[i], sensor[i])[0] is not None
        last = out[:, -1]
        nq = m.nq
        images = np.concatenate([last[:, 1 : 1 + nq][:, self.q_keep], last[:, 1 + nq :]], axis=1)
        return images, fell


def newton(
    smap: StrideMap,
    z0: np.ndarray,
    *,
    tol: float = SHOOTING["tol"],
    max_iter: int = SHOOTING["max_iter"],
    fd_step: float = SHOOTING["fd_step"],
    halvings: int = SHOOTING["halvings"],
    max_step: float = SHOOTING["max_step"],
) -> tuple[np.ndarray, list[float], np.ndarray]:
    """Newton's method on ``smap(z) - z`` from ``z0``, in the map's scaled units.

    Returns the last iterate, the closure after each iteration (the start's first; inf when
    the start's own period falls) and the map's Jacobian at the last iterate.
    """
    s = smap.scale
    x = z0 / s
    img, fell = smap(z0[None])
    if fell[0]:
        return z0, [math.inf], np.full((smap.nz, smap.nz), np.nan)
    r = img[0] / s - x
    closure = [float(np.linalg.norm(r))]
    for it in range(max_iter + 1):
        # the Jacobian of the scaled map, by forward differences, in one batch
        probes = x[None] + fd_step * np.eye(smap.nz)
        pimg, pfell = smap(probes * s)
        jac = ((pimg / s) - (img[0] / s)[None]).T / fd_step
        if closure[-1] < tol or it == max_iter or pfell.any():
            break
        step = np.linalg.lstsq(jac - np.eye(smap.nz), -r, rcond=1e-10)[0]
        norm = float(np.linalg.norm(step))
        if norm > max_step:  # a trust region: the map is far from linear on larger steps
            step *= max_step / norm
        alphas = 0.5 ** np.arange(halvings)
        trials = x[None] + alphas[:, None] * step[None]
        timg, tfell = smap(trials * s)
        res = np.linalg.norm(timg / s - trials, axis=1)
        res[tfell] = np.inf
        best = int(np.argmin(res))
        if not res[best] < closure[-1]:
            break
        x, img, r = trials[best], timg[best][None], timg[best] / s - trials[best]
        closure.append(float(res[best]))
    return x * s, closure, jac


def floquet(jac: np.ndarray) -> np.ndarray:
    """The eigenvalues of a stride map's Jacobian, largest modulus first."""
    if not np.isfinite(jac).all():
        return np.array([])
    mult = np.linalg.eigvals(jac)
    return mult[np.argsort(-np.abs(mult))]


@dataclass
class Branch:
    """The orbits of :func:`follow` from one residual scale toward none.

    ``scales`` the residual scales at which Newton closed the stride to ``tol``; ``closure``,
    ``multipliers`` and ``z`` at each; ``failed_at`` the scale of the first step it could not
    close even after halving the step to ``min_step`` (None: it reached 0), with the closure it
    got there.
    """

    scales: list[float]
    closure: list[float]
    multipliers: list[np.ndarray]
    z: list[np.ndarray]
    failed_at: float | None
    failed_closure: float | None
    map_evaluations: int
    wall_s: float


def follow(
    base: StrideMap,
    z0: np.ndarray,
    scale0: float,
    *,
    first_step: float = 0.005,
    min_step: float = 0.0005,
    tol: float = SHOOTING["tol"],
    progress=None,
    **newton_kw,
) -> Branch:
    """Follow the stride's fixed point from residual scale ``scale0`` down to 0 (continuation).

    Each step lowers the scale, starts Newton (:func:`newton`) from the last orbit, and on a
    closure above ``tol`` halves the step; a closed step lengthens the next one by half.
    """
    t0 = time.perf_counter()
    evals = 0
    smap = base.at_scale(scale0)
    z, cl, jac = newton(smap, z0, tol=tol, **newton_kw)
    evals += smap.evaluations
    br = Branch([scale0], [cl[-1]], [floquet(jac)], [z], None, None, 0, 0.0)
    if not cl[-1] < tol:
        br.failed_at, br.failed_closure = scale0, cl[-1]
    cur, ds = scale0, first_step
    while br.failed_at is None and cur > 0.0:
        s_try = max(0.0, cur - ds)
        smap = base.at_scale(s_try)
        zn, cl, jac = newton(smap, z, tol=tol, **newton_kw)
        evals += smap.evaluations
        if progress is not None:
            progress(s_try, cl[-1])
        if cl[-1] < tol:
            cur, z = s_try, zn
            br.scales.append(cur)
            br.closure.append(cl[-1])
            br.multipliers.append(floquet(jac))
            br.z.append(zn)
            ds = ds * 1.5
        elif ds / 2 >= min_step:
            ds /= 2
        else:
            br.failed_at, br.failed_closure = s_try, cl[-1]
    br.map_evaluations, br.wall_s = evals, time.perf_counter() - t0
    return br


#: Residual scales of :func:`scan`, periods each run; a steady stride keeps both feet stepping
#: every period, changes by less than ``steady_closure`` (scaled) over its last period, and
#: runs within ``speed_share`` of the speed it has with the residual servos at full gains.
SCAN = {
    "scales": (1.0, 0.5, 0.25, 0.1, 0.07, 0.05, 0.04, 0.03, 0.02, 0.01, 0.0),
    "periods": 20,
    "steady_closure": 1e-2,
    "speed_share": 0.1,
}


def scan(
    smap: StrideMap, scales=SCAN["scales"], periods: int = SCAN["periods"]
) -> tuple[list[dict], dict[float, np.ndarray], dict[float, list[dict]]]:
    """Forward runs of the map's gait with the residual servos at each scale, from the rail's state.

    Returns a row a scale (fell, periods up, strides kept, the state's change over the last
    whole period, and for a run that stays up its residuals against the Hicks thresholds
    and the feet's vertical impulse), each standing run's state at its last period's start,
    and each run period by period (:func:`~.free_study.by_period`) up to the period it fell in.
    """
    sim, params = smap.sim, smap.params
    n = sim.rail.n_period
    rows, states, series = [], {}, {}
    for s in scales:
        run = sim.run(params, residual_scale=s, periods=periods)
        starts = [smap.z_of(run.qpos[k], run.qvel[k]) for k in range(0, len(run.t), n)]
        # the whole periods before the one it fell in, if it fell
        series[s] = free_study.by_period(sim, run)[
            : None if run.fell_at is None else run.fell_at // n
        ]
        row = {
            "residual_scale": s,
            "fell": run.fell_at is not None,
            "fall_reason": run.fall_reason,
            "periods_up": len(run.t) / n,
            "strides_kept": free_study.strides_kept(run, n),
            "last_period_change": (
                float(np.linalg.norm((starts[-1] - starts[-2]) / smap.scale))
                if len(starts) > 1
                else None
            ),
        }
        if run.fell_at is None:
            res, gr = free_study.residuals(sim, run), free_study.ground(sim, run)
            row["hicks"] = {k: v for k, v in res["thresholds"].items() if k.endswith("_within")}
            row["vertical_force_peak_bw"] = res["vertical_force_bw"]["peak"]
            row["feet_impulse_over_mgT"] = gr["vertical_impulse_over_mgT"]
            row["residual_impulse_over_mgT"] = res["vertical_impulse_over_mgT"]
            last = series[s][-2:]  # the last period's speed is the measured one's
            row["speed_m_s"] = last[1]["speed_m_s"]
            row["speed_change_last_period_m_s"] = last[1]["speed_m_s"] - last[0]["speed_m_s"]
            states[s] = starts[-1]
        rows.append(row)
    return rows, states, series


def smoothness(
    smap: StrideMap, z: np.ndarray, eps=(1e-8, 1e-6, 1e-5, 1e-4, 1e-3), samples: int = 6
) -> list[dict]:
    """The map's image change over the start's change, for random changes of each size.

    A smooth map gives about the same ratio at every size (the Jacobian's gain); a ratio
    that grows as the change shrinks is a jump of about ratio x size (scaled units).
    """
    rng = np.random.default_rng(0)
    s = smap.scale
    dirs = rng.normal(size=(samples, smap.nz))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    starts = np.concatenate([z[None]] + [z[None] + e * dirs * s for e in eps])
    img, _ = smap(starts)
    moved = np.linalg.norm((img[1:] - img[0]) / s, axis=1).reshape(len(eps), samples)
    return [
        {
            "change": e,
            "gain_median": float(np.median(moved[i] / e)),
            "gain_max": float((moved[i] / e).max()),
        }
        for i, e in enumerate(eps)
    ]


def decay(smap: StrideMap, z: np.ndarray, change: float = 1e-6, strides: int = 6) -> list[float]:
    """A small random change of the start, stride after stride: its size over the first's."""
    rng = np.random.default_rng(0)
    d = rng.normal(size=smap.nz)
    pair = np.stack([z, z + change * d / np.linalg.norm(d) * smap.scale])
    out = []
    for _ in range(strides):
        pair, fell = smap(pair)
        if fell.any():
            break
        out.append(float(np.linalg.norm((pair[1] - pair[0]) / smap.scale) / change))
    return out


def _top(mult: np.ndarray, k: int = 4) -> list[float]:
    """The ``k`` largest moduli."""
    return [float(v) for v in np.abs(mult[:k])]


def _search_window(sim: FreeSim, params: GaitParams, aided: list[dict]) -> dict:
    """The search's own measured period (residuals x 1, the simulator's periods).

    A run of fewer periods is the first periods of the scan's, bit for bit (one rollout a
    period from the same state): read from ``aided`` where it reaches that far.
    """
    n = sim.periods
    if n > len(aided):
        run = sim.run(params, residual_scale=1.0)
        if run.fell_at is not None:
            return {"periods": n, "fell": True}
        aided = free_study.by_period(sim, run)
    last = aided[n - 1]
    return {
        "periods": n,
        "fell": False,
        "feet_impulse_over_mgT": last["feet_impulse_over_mgT"],
        "speed_m_s": last["speed_m_s"],
    }


def study(sim: FreeSim, params: GaitParams, progress=None) -> dict:
    """The stride map of one gait: :func:`scan`, the least help, shooting toward none.

    ``progress``: called with a line of text after each stage.
    """
    t0 = time.perf_counter()
    say = progress or (lambda text: None)
    base = StrideMap(sim, params)
    rows, states, series = scan(base)
    say(f"scan: {len(rows)} scales")
    full = next((r for r in rows if r["residual_scale"] == 1.0 and not r["fell"]), None)
    aided = series.get(1.0, [])  # the scan's own run, residuals x 1
    window = _search_window(sim, params, aided)
    steady = [
        r["residual_scale"]
        for r in rows
        if full is not None
        and not r["fell"]
        and r["strides_kept"] == SCAN["periods"]
        and r["last_period_change"] < SCAN["steady_closure"]
        and abs(r["speed_m_s"] - full["speed_m_s"]) <= SCAN["speed_share"] * full["speed_m_s"]
    ]
    out = {
        "scan": rows,
        "steady_scales": steady,
        "search_window": window,
        "aided_by_period": aided,
        "scan_settings": dict(SCAN),
        "shooting_settings": dict(SHOOTING),
    }
    if not steady:
        out["least_help_scale"] = None
        out["wall_s"] = time.perf_counter() - t0
        return out
    least = min(steady)
    out["least_help_scale"] = least
    smap = base.at_scale(least)
    z, cl, jac = newton(smap, states[least])
    out["newton_least_help"] = {
        "closure_history": cl,
        "multipliers_abs_top": _top(floquet(jac)),
    }
    _, cl_fine, jac_fine = newton(smap, z, fd_step=1e-6, max_iter=2)
    out["newton_least_help_fd_1e-6"] = {
        "closure_history": cl_fine,
        "multipliers_abs_top": _top(floquet(jac_fine)),
    }
    say(f"newton at {least:g}: closure {cl[0]:.3g} -> {cl[-1]:.3g}")
    out["smoothness"] = smoothness(smap, z)
    out["decay"] = decay(smap, z)
    br = follow(smap, z, least)
    out["follow"] = {
        "scales_closed": br.scales,
        "closure": br.closure,
        "multipliers_abs_top": [_top(m) for m in br.multipliers],
        "failed_at": br.failed_at,
        "failed_closure": br.failed_closure,
        "map_evaluations": br.map_evaluations,
        "wall_s": br.wall_s,
    }
    say(f"follow: down to {br.scales[-1]:g}, failed at {br.failed_at}")
    zero = smap.at_scale(0.0)
    _, cl0, jac0 = newton(zero, br.z[-1])
    out["newton_unaided"] = {
        "from_scale": br.scales[-1],
        "closure_history": cl0,
        "multipliers_abs_top": _top(floquet(jac0)),
    }
    say(f"newton unaided: closure {cl0[0]:.3g} -> {cl0[-1]:.3g}")
    out["wall_s"] = time.perf_counter() - t0
    return out


__all__ = [
    "SCAN",
    "SHOOTING",
    "Branch",
    "StrideMap",
    "decay",
    "floquet",
    "follow",
    "newton",
    "scan",
    "smoothness",
    "study",
]
