"""A search for a free-trunk stride with no residual servo at all, over gait and stance.

CMA-ES over the nine Table 4 parameters and the hind legs' :class:`~.compliant.Stance`
(log10 of its stiffness, its depth in mm; with ``sweep`` also the phase of the legs' fore-aft
sweep, rad; with ``balance`` also gains of a :class:`~.balance.Balance`, in units of each
gain's scale), every candidate run with the residual servos
taken away (:func:`unaided_run`): period after period its feet should carry m g T at 4 m/s,
its trunk level. docs/free_trunk_compliant.md has the search of the free-trunk optimum.

The score of a candidate run for ``periods`` periods (it stops where it falls):
``(periods - strides kept) + mean over its whole periods of [(J - 1)^2 + ((v - v0) / v0)^2
+ (height range / 5 mm)^2 + (larger of roll and pitch range / 0.35 rad)^2]``, the strides
kept counted as :func:`~lizard_mj.biomech.free_study.strides_kept` does (whole periods from
the start in each of which both hind feet touch down), J the feet's vertical impulse over
m g T in the period, v its speed, v0 = 4 m/s (section 3).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import cma
import numpy as np

from lizard_mj import defaults
from lizard_mj.biomech import free_study
from lizard_mj.biomech.balance import GAINS, Balance
from lizard_mj.biomech.compliant import Stance
from lizard_mj.biomech.gait import GaitParams
from lizard_mj.biomech.loads import body_weight
from lizard_mj.biomech.model import COST_JOINTS
from lizard_mj.errors import LizardInputError

#: The unaided search: periods a candidate runs (it is scored on all of them), CMA-ES budget,
#: independent restarts sharing it, population, initial step (share of each coordinate's
#: box), seed of the first; the score's speed target (m/s, section 3) and its scales of the
#: speed's miss (m/s), the trunk's height range (m) and tilt range (rad).
UNAIDED_SEARCH = {
    "periods": 10,
    "budget": 1200,
    "restarts": 4,
    "popsize": 12,
    "sigma0": 0.15,
    "seed": 1,
    "speed_m_s": 4.0,
    "speed_scale_m_s": 4.0,
    "height_scale_m": 0.005,
    "tilt_scale_rad": 0.35,
}

#: The score of a candidate that cannot run (a joint driven past its range): above any run's.
FAIL_SCORE = 1e3
#: The box of a searched balance gain, in units of its scale (a shift of about 0.1 rad for a
#: typical error, :data:`~lizard_mj.biomech.balance.GAIN_SCALES`): gains that small keep the
#: gait the feedback corrects.
BALANCE_BOX = 1.0


def period_rows(sim, run) -> list[dict]:
    """Each whole period of a free run: weight, speed, trunk, contact, Eq 21.

    ``feet_impulse_over_mgT`` (the feet's vertical impulse over m g T), ``speed_m_s`` (mean
    horizontal centre-of-mass speed), ``height_range_mm`` and ``roll_range_deg`` /
    ``pitch_range_deg`` (the trunk's), ``contact_share`` (share of the period a hind foot
    touches, mean of the two), ``fz_max_bw`` (the feet's largest vertical force, BW),
    ``cost_eq21`` (mean summed squared torques of q4..q33, N^2 m^2), ``ground_push_m_s``
    (the speed the ground's horizontal force on the feet adds over the period, along its mean
    velocity: the feet's fore-aft impulse over the body's mass, m/s; negative: it brakes) and
    ``toe_slip_m_s`` (median horizontal speed of a touching toe over the floor, m/s; None
    where no toe touches): a foot that does not slip has 0.
    """
    n, bw, m = sim.rail.n_period, body_weight(sim), sim.model
    cost = [m.actuator(j).id for j in COST_JOINTS]
    z, roll, pitch = sim.held_q
    toe_v = free_study.toe_velocity(sim, run)
    rows = []
    for k in range(len(run.t) // n):
        w = slice(k * n, (k + 1) * n)
        fz = run.grf[w][:, :, 2].sum(axis=1)
        q = run.qpos[w]
        touch = run.stance[w]
        slip = np.linalg.norm(toe_v[w], axis=2)[touch]  # a touching toe's, each step
        rows.append(
            {
                "period": k + 1,
                # summed so, not as free_study.by_period sums it (grf * dt over m g n dt): the
                # two differ in the last bit in about half the periods, and a seeded search
                # follows its scores' last bits
                "feet_impulse_over_mgT": float(fz.sum() / (bw * n)),
                "speed_m_s": float(np.linalg.norm(run.com_vel[w][:, :2].mean(axis=0))),
                "height_range_mm": float(np.ptp(q[:, z]) * 1e3),
                "roll_range_deg": float(np.degrees(np.ptp(q[:, roll]))),
                "pitch_range_deg": float(np.degrees(np.ptp(q[:, pitch]))),
                "contact_share": float(touch.mean()),
                "fz_max_bw": float(fz.max() / bw),
                "cost_eq21": float((run.act_force[w][:, cost] ** 2).sum(axis=1).mean()),
                "ground_push_m_s": free_study.ground_push(sim, run, w),
                "toe_slip_m_s": float(np.median(slip)) if slip.size else None,
            }
        )
    return rows


def score(rows: list[dict], strides: int, periods: int, settings=UNAIDED_SEARCH) -> float:
    """The unaided search's score of a run (module docstring); lower is better."""
    v0 = settings["speed_m_s"]
    pen = [
        (r["feet_impulse_over_mgT"] - 1.0) ** 2
        + ((r["speed_m_s"] - v0) / settings["speed_scale_m_s"]) ** 2
        + (r["height_range_mm"] * 1e-3 / settings["height_scale_m"]) ** 2
        + (
            math.radians(max(r["roll_range_deg"], r["pitch_range_deg"]))
            / settings["tilt_scale_rad"]
        )
        ** 2
        for r in rows
    ]
    return (periods - min(strides, periods)) + (float(np.mean(pen)) if pen else FAIL_SCORE)


def unaided_run(
    sim, params: GaitParams, stance: Stance, periods: int, balance: Balance | None = None
):
    """``params`` run ``periods`` periods with no residual servo, the hind legs' ``stance``.

    ``balance``: the feedback through the hind legs it runs with (None: none); ``sim``'s own
    stance and feedback are back after the run.
    """
    kept = sim.stance, sim.balance
    sim.stance, sim.balance = stance.validate(), balance
    try:
        return sim.run(params, residual_scale=0.0, periods=periods)
    finally:
        sim.stance, sim.balance = kept


def to_x(params: GaitParams, stance: Stance, sweep: bool = False) -> np.ndarray:
    """The search's coordinates: Table 4 (rad), log10 of the stiffness, the depth (mm).

    With ``sweep``, the stance's sweep phase (rad) last.
    """
    tail = [math.log10(stance.stiffness), stance.depth_m * 1e3]
    tail += [stance.sweep_phase] if sweep else []
    return np.concatenate([params.vector()[:9], tail])


def from_x(
    x: np.ndarray, period_s: float | None = None, balance: tuple[str, ...] = ()
) -> tuple[GaitParams, Stance]:
    """The gait and stance of search coordinates (:func:`to_x`; 12 with the sweep phase).

    ``balance``: the names of the balance gains that end ``x`` (:func:`balance_of`).
    """
    x = x[: len(x) - len(balance)]
    params = replace(GaitParams.from_vector(x[:9]), period_s=period_s)
    phase = {"sweep_phase": float(x[11])} if len(x) > 11 else {}
    return params, Stance(stiffness=float(10.0 ** x[9]), depth_m=float(x[10]) * 1e-3, **phase)


def balance_of(x: np.ndarray, balance: tuple[str, ...]) -> Balance | None:
    """The feedback whose gains ``balance`` end ``x`` (scale units); None for no names."""
    if not balance:
        return None
    return Balance.from_scaled(x[len(x) - len(balance) :], names=balance)


def evaluate(
    sim, x: np.ndarray, periods: int, settings=UNAIDED_SEARCH, period_s=None, balance=()
) -> dict:
    """One candidate's unaided run: its score, periods up, strides kept and period rows.

    ``balance``: the names of the feedback gains that end ``x`` (:func:`balance_of`).
    """
    params, stance = from_x(x, period_s, balance)
    try:
        run = unaided_run(sim, params, stance, periods, balance_of(x, balance))
    except LizardInputError as exc:
        return {"score": FAIL_SCORE, "periods_up": 0.0, "rows": [], "error": str(exc)}
    if run.warnings:  # the step cannot follow this gait: no numbers from it
        raised = ", ".join(f"{k} x{v}" for k, v in run.warnings.items())
        return {"score": FAIL_SCORE, "periods_up": 0.0, "rows": [], "error": raised}
    rows = period_rows(sim, run)
    rec = free_study.unaided_record(sim, run, periods)
    return {"score": score(rows, rec["strides_kept"], periods, settings), **rec, "rows": rows}


def search(
    sim,
    params0: GaitParams,
    stance0: Stance,
    bounds,
    settings=UNAIDED_SEARCH,
    progress=None,
    sweep: bool = False,
    balance: tuple[str, ...] = (),
) -> dict:
    """CMA-ES over Table 4 and the stance for an unaided stride (module docstring).

    ``bounds``: Table 4's box (:func:`~lizard_mj.biomech.optimize.param_bounds`); the
    stance's is :data:`~lizard_mj.defaults.FREE_STANCE_BOUNDS` (stiffness on a log scale;
    ``sweep`` searches its sweep phase too, else it is Table 3's, 0); ``balance``, names of
    :data:`~lizard_mj.biomech.balance.GAINS`, searches those feedback gains with them, from
    zero, each within :data:`BALANCE_BOX` of its scale.
    ``progress(evaluations, best score)`` after each generation. ``settings["restarts"]``
    (default 1) independent runs from the same start, seeds ``seed``, ``seed + 1``, ...,
    share the budget (the landscape is rugged: one run's answer depends on its seed). The
    gait keeps ``params0``'s period.
    """
    t0 = time.perf_counter()
    sb = defaults.FREE_STANCE_BOUNDS
    lo = np.concatenate([bounds[0], [math.log10(sb["stiffness"][0]), 0.0]])
    hi = np.concatenate([bounds[1], [0.0, sb["depth_m"][1] * 1e3]])
    if sweep:
        lo, hi = np.append(lo, sb["sweep_phase"][0]), np.append(hi, sb["sweep_phase"][1])
    unknown = sorted(set(balance) - set(GAINS))
    if unknown:
        raise LizardInputError(f"unknown balance gain {unknown[0]!r}: the gains are {GAINS}")
    balance = tuple(balance)
    lo = np.append(lo, [-BALANCE_BOX] * len(balance))
    hi = np.append(hi, [BALANCE_BOX] * len(balance))
    x0 = np.clip(np.append(to_x(params0, stance0, sweep), np.zeros(len(balance))), lo, hi)
    restarts, budget = settings.get("restarts", 1), settings["budget"]
    if restarts < 1 or budget < restarts * settings["popsize"]:
        raise LizardInputError(
            f"the budget ({budget}) must give each of the {restarts} restarts a generation of "
            f"{settings['popsize']} evaluations"
        )
    best, history, evals, each = None, [], 0, []
    for r in range(restarts):
        each.append(math.inf)  # this restart's best score
        es = cma.CMAEvolutionStrategy(
            x0,
            settings["sigma0"],
            {
                "bounds": [lo.tolist(), hi.tolist()],
                "CMA_stds": (hi - lo).tolist(),
                "popsize": settings["popsize"],
                "seed": settings["seed"] + r,
                "verbose": -9,
            },
        )
        stop = (r + 1) * budget // restarts  # whole generations: a restart may end past it
        while evals < stop:
            xs = es.ask()
            recs = [
                evaluate(sim, x, settings["periods"], settings, params0.period_s, balance)
                for x in xs
            ]
            es.tell(xs, [rec["score"] for rec in recs])
            evals += len(xs)
            for x, rec in zip(xs, recs, strict=True):
                if best is None or rec["score"] < best[1]["score"]:
                    best = (np.array(x), rec, r)
                each[r] = min(each[r], rec["score"])
            history.append({"restart": r, "evaluations": evals, "best_score": best[1]["score"]})
            if progress is not None:
                progress(evals, best[1]["score"])
    params, stance = from_x(best[0], params0.period_s, balance)
    fed = balance_of(best[0], balance)
    return {
        "params": params,
        "stance": stance,
        "balance": None if fed is None else fed.as_dict(),
        "best": best[1],
        "best_restart": best[2],
        "restart_best_scores": each,
        "x": best[0].tolist(),
        "evaluations": evals,
        "history": history,
        "settings": dict(settings),
        "wall_s": time.perf_counter() - t0,
    }


__all__ = [
    "BALANCE_BOX",
    "FAIL_SCORE",
    "UNAIDED_SEARCH",
    "balance_of",
    "evaluate",
    "from_x",
    "period_rows",
    "score",
    "search",
    "to_x",
    "unaided_run",
]
