"""Eq 21 on the free trunk with its residuals driven toward zero (``optimize --trunk free``).

OpenSim's residual reduction, as a search: CMA-ES over the Table 4 parameters (and the
stride period with ``free_period``) minimises

    f = Eq 21 + w R + speed penalty,

with R the residual effort over the measured period, the mean of (F_z h)^2 + M_roll^2 +
M_pitch^2 + M_yaw^2 (N^2 m^2: the residual servos' vertical force times the centre of mass
height, and their moments about the centre of mass, the yaw the GRM servo's), and w
(``residual_weight``, :data:`~lizard_mj.defaults.FREE_SEARCH`) how much more a residual
costs than a joint torque. A gait that falls, or that the plan refuses, scores
:data:`~lizard_mj.biomech.optimize.FAIL_COST`. The optimum is then run again, and without
its residuals (:func:`~lizard_mj.biomech.free_study.unaided`).
"""

from __future__ import annotations

import math
import multiprocessing as mp
import os
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import cma
import numpy as np
from tqdm import tqdm

from lizard_mj import defaults, interrupts, paper
from lizard_mj.biomech import free_study
from lizard_mj.biomech.free import FreeSim
from lizard_mj.biomech.gait import GaitConfig, GaitParams, preset
from lizard_mj.biomech.model import COST_JOINTS, morphology
from lizard_mj.biomech.optimize import (
    FAIL_COST,
    SpeedHold,
    objective,
    param_bounds,
    time_to_within,
)
from lizard_mj.biomech.parallel import RESULT_KEYS, worker_init
from lizard_mj.errors import LizardInputError
from lizard_mj.outputs import OutputSet
from lizard_mj.records import versions


def evaluate(
    sim: FreeSim, x, hold: SpeedHold, residual_weight: float, impulse_weight: float = 0.0
) -> dict:
    """One free-trunk evaluation of a Table 4 vector (rad; a tenth value is the period, s).

    ``f`` = Eq 21 + w R (+ w_J J_res^2) + the speed penalty (:func:`~.optimize.objective`).
    """
    try:
        r = FreePoint(sim, residual_weight, impulse_weight).evaluate(GaitParams.from_vector(x))
    except LizardInputError as exc:
        return {"ok": False, "error": str(exc), "f": FAIL_COST}
    keys = ("cost_eq21", "residual_effort", "speed_m_s", "contact_share")
    return {
        "ok": True,
        "f": objective({**r, "ok": True}, hold),
        **{k: r[k] for k in (*keys, "residual_vertical_peak_bw", "residual_impulse_mgT")},
    }


def residual_effort(sim: FreeSim, run, wrench: tuple | None = None) -> float:
    """R (N^2 m^2): the period's mean of (F_z h)^2 + M_roll^2 + M_pitch^2 + M_yaw^2.

    ``wrench``: the run's :func:`~lizard_mj.biomech.free_study.residual_wrench`, computed
    here when not given.
    """
    force, moment = wrench if wrench is not None else free_study.residual_wrench(sim, run)
    h = float(run.com[run.window][:, 2].mean())
    return float(np.mean((force[:, 2] * h) ** 2 + (moment**2).sum(axis=1)))


def sim_options(rec: dict) -> dict:
    """The :class:`~.free.FreeSim` options an ``optimum.json`` was searched with.

    Periods a candidate, the free yaw, the ground's friction and contact time constant (each
    None or the default where the record has none or the default's).
    """
    ground = rec.get("ground_model", {})
    tc = ground.get("timeconst_s")
    return {
        "periods": rec.get("periods"),
        "free_yaw": bool(rec.get("free_yaw", False)),
        "mu": ground.get("mu", defaults.FREE_GROUND["mu"]),
        "contact_timeconst": None if tc in (None, defaults.FREE_GROUND["timeconst_s"]) else tc,
    }


#: What a free-trunk sweep point records beyond the rail's
#: :data:`~lizard_mj.biomech.parallel.RESULT_KEYS`: R (N^2 m^2), the left foot's share of the
#: period on the ground, the residual servos' vertical force peak (body weights).
FREE_KEYS = ("residual_effort", "contact_share", "residual_vertical_peak_bw")


@dataclass(frozen=True)
class FreeEvalSpec:
    """What a sweep's worker needs to build a free-trunk simulator (picklable, hashable).

    Attributes:
        morphology: Morphology name.
        timestep: Step (s); None keeps the model's 1e-5 s.
        mu: Friction coefficient of the ground.
        residual_weight: w of the search's f = Eq 21 + w R + speed penalty
            (:func:`~lizard_mj.biomech.optimize.objective` adds ``residual_cost`` = w R).
        period: Stride period T (s) of a gait without one of its own.
    """

    morphology: str = "paper"
    timestep: float | None = None
    mu: float = defaults.FREE_GROUND["mu"]
    residual_weight: float = defaults.FREE_SEARCH["residual_weight"]
    period: float = paper.GAIT_PERIOD

    def morph(self):
        """The :class:`~lizard_mj.biomech.model.Morphology` named by this spec."""
        return morphology(self.morphology)

    def build(self) -> FreePoint:
        """A fresh free-trunk simulator behind the sweeps' ``evaluate``."""
        from lizard_mj.mjutil import quiet_mujoco

        quiet_mujoco()  # workers: failed gaits are results, not prints
        sim = FreeSim(
            self.morph(), GaitConfig(period=self.period), timestep=self.timestep, mu=self.mu
        )
        return FreePoint(sim, self.residual_weight)

    def as_dict(self) -> dict:
        """Field name -> value, and the trunk."""
        return {"trunk": "free", **asdict(self)}

    def evaluation(self) -> dict:
        """How a point is evaluated, as a sweep records it."""
        return {
            "trunk": "free",
            "run": "the rail's periodic state, then the gait's periods on the free trunk with "
            "the residual servos at their full gains; the last period measured",
            "residual_scale": 1.0,
            "fall": f"trunk roll or pitch past {defaults.FREE_FALL_TILT_DEG:g} deg, or the trunk "
            "on the ground: the point is not runnable",
        }


class FreePoint:
    """A free-trunk gait as a sweep evaluates it: Eq 21, its split, R and the ground share.

    ``residual_cost`` (w R) is what a search adds to Eq 21 (:mod:`.optimize`'s ``objective``);
    with ``impulse_weight`` w_J > 0 also ``impulse_cost``, w_J J_res^2, J_res the residual
    servos' vertical impulse over the period in m g T: the share of the weight the feet leave
    to them, which R, with the vertical force times the COM height, prices low.
    """

    result_keys = (*RESULT_KEYS, *FREE_KEYS, "residual_cost")

    def __init__(self, sim: FreeSim, residual_weight: float, impulse_weight: float = 0.0) -> None:
        self.sim = sim
        self.residual_weight = residual_weight
        self.impulse_weight = impulse_weight
        self._cost_act = [sim.model.actuator(n).id for n in COST_JOINTS]

    def evaluate(self, params: GaitParams, chain=None) -> dict[str, float]:
        """The point's numbers (``chain`` is not used: every point runs from the rail's state).

        Raises:
            LizardInputError: the plan refuses the gait, or the lizard falls.
        """
        sim = self.sim
        run = sim.run(params, residual_scale=1.0)
        if run.fell_at is not None:
            raise LizardInputError(f"the free trunk fell: {run.fall_reason}")
        met = free_study.measure(sim, run)
        wrench = free_study.residual_wrench(sim, run)
        sq = (run.act_force[run.window][:, self._cost_act] ** 2).mean(axis=0)
        per = dict(zip(COST_JOINTS, sq, strict=True))
        period = sim.rail.cfg.period
        res = free_study.residuals(sim, run, wrench)
        extra = {}
        if self.impulse_weight > 0:
            extra["impulse_cost"] = self.impulse_weight * res["vertical_impulse_over_mgT"] ** 2
        return {
            "cost_eq21": met["cost_eq21"],
            "cost_waist": float(per["waist"]),
            "cost_tail": float(per["tail"]),
            "cost_legs": float(sum(v for j, v in per.items() if j not in ("waist", "tail"))),
            "speed_m_s": met["speed_m_s"],
            "stride_length_mm": met["speed_m_s"] * period * 1e3,
            "stride_duration_ms": period * 1e3,
            "stride_frequency_hz": 1.0 / period,
            "duty_factor": met["duty_factor"],
            "flight_share": met["flight_share"],
            "hip_height_mm": met["hip_height_mm"],
            "residual_effort": (effort := residual_effort(sim, run, wrench)),
            "residual_cost": self.residual_weight * effort,
            "contact_share": met["contact_share"],
            "residual_vertical_peak_bw": res["vertical_force_bw"]["peak"],
            "residual_impulse_mgT": res["vertical_impulse_over_mgT"],
            **extra,
        }


_WORKER: dict = {}


def _init(
    parent: int, morph: str, timestep: float | None, periods: int, free_yaw: bool, ground: dict
) -> None:
    worker_init(parent)  # dies with the parent; Ctrl-C is the parent's
    _WORKER["sim"] = FreeSim(
        morphology(morph), timestep=timestep, periods=periods, free_yaw=free_yaw, **ground
    )


def _work(args) -> dict:
    x, hold, weight, impulse_weight = args
    return evaluate(_WORKER["sim"], x, hold, weight, impulse_weight)


#: The body motions a free-trunk search can hold (the paper's question (i): does undulation
#: lower Eq 21?): ``free`` searches the four waist and tail parameters with the legs;
#: ``straight`` holds waist and tail at zero amplitude; ``authors`` at the authors' sines.
BODIES = ("free", "straight", "authors")


def optimize_free(
    out: Path,
    *,
    body: str = "free",
    budget: int = defaults.FREE_SEARCH["budget"],
    seed: int = 1,
    sigma0: float = defaults.OPTIMIZE["sigma0"],
    free_period: bool = False,
    hold: SpeedHold | None = None,
    residual_weight: float = defaults.FREE_SEARCH["residual_weight"],
    impulse_weight: float = 0.0,
    morph: str = "paper",
    timestep: float | None = None,
    mu: float = defaults.FREE_GROUND["mu"],
    periods: int | None = None,
    contact_timeconst: float | None = None,
    free_yaw: bool = False,
    workers: int | None = None,
    quiet: bool = False,
    command: list[str] | None = None,
) -> dict:
    """CMA-ES for the free-trunk optimum; ``optimum.json`` and its ``gait/`` into ``out``.

    ``periods``: each candidate's free run (:class:`~.free.FreeSim`), the last measured;
    ``contact_timeconst`` (s): the soles' contact (:class:`~.free.FreeSim`; None: the default);
    ``free_yaw``: no GRM servo (:attr:`~.free.FreeSim.free_yaw`), so R has no yaw term.
    """
    if not (math.isfinite(residual_weight) and residual_weight >= 0):
        raise LizardInputError(f"residual weight must be >= 0, got {residual_weight}")
    if not (math.isfinite(impulse_weight) and impulse_weight >= 0):
        raise LizardInputError(f"impulse weight must be >= 0, got {impulse_weight}")
    if body not in BODIES:
        raise LizardInputError(f"body must be one of {', '.join(BODIES)}, got {body!r}")
    hold = (hold or SpeedHold()).validate()
    t0 = time.perf_counter()
    ground = {"mu": mu, "contact_timeconst": contact_timeconst}
    sim = FreeSim(
        morphology(morph), timestep=timestep, periods=periods, free_yaw=free_yaw, **ground
    )
    lo, hi = param_bounds(sim.rail.model, period=free_period)
    start = preset("authors")
    x0 = start.vector() if not free_period else np.append(start.vector(), sim.cfg.period)
    x0 = np.clip(x0, lo, hi)
    fixed = {}
    if body == "straight":  # the body held straight: no waist or tail motion
        fixed = {0: 0.0, 1: 0.0, 2: 0.0, 3: 0.0}
    elif body == "authors":
        fixed = {i: float(x0[i]) for i in range(4)}
    for i, v in fixed.items():
        x0[i] = v
    authors = evaluate(sim, x0, hold, residual_weight, impulse_weight)
    # CMA-ES searches the parameters not held; a candidate is x0 with those replaced
    free_idx = np.array([i for i in range(len(x0)) if i not in fixed])

    def full(xr) -> np.ndarray:
        x = x0.copy()
        x[free_idx] = xr
        return x

    opts = {
        "bounds": [lo[free_idx].tolist(), hi[free_idx].tolist()],
        "CMA_stds": (hi - lo)[free_idx].tolist(),
        "seed": seed,
        "maxfevals": budget,
        "verbose": -9,
    }
    es = cma.CMAEvolutionStrategy(x0[free_idx].tolist(), sigma0, opts)
    n = max(1, min(workers or os.cpu_count() or 1, 8))
    history, best = [], (authors["f"], x0, authors)
    evaluations = 0
    ctx = mp.get_context("fork")
    # Ctrl-C (or SIGTERM) is a flag checked between generations, never a raise inside pycma,
    # whose bare ``except:`` could swallow it: the search then stops and writes nothing
    with (
        tqdm(total=budget, desc="free-trunk CMA-ES", unit="eval", disable=quiet) as bar,
        interrupts.stop_requests(),
        ctx.Pool(
            n,
            initializer=_init,
            initargs=(os.getpid(), morph, timestep, sim.periods, free_yaw, ground),
        ) as pool,
    ):
        while not es.stop() and evaluations < budget:
            xs = es.ask()
            results = pool.map(  # one gait a task: no worker idles at a generation's end
                _work,
                [(full(x), hold, residual_weight, impulse_weight) for x in xs],
                chunksize=1,
            )
            es.tell(xs, [r["f"] for r in results])
            evaluations += len(xs)
            bar.update(len(xs))
            for x, r in zip(xs, results, strict=True):
                if r["f"] < best[0]:
                    best = (r["f"], full(x), r)
            history.append(
                {
                    "evaluations": evaluations,
                    "wall_s": time.perf_counter() - t0,
                    "best_f": best[0],
                }
            )
            if interrupts.requested():
                raise KeyboardInterrupt
    wall = time.perf_counter() - t0
    params = GaitParams.from_vector(best[1])
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with OutputSet(out) as files:
        gait_rec = free_study.run_free_gait(
            params, preset=None, sim=sim, out_dir=files.sub("gait"), command=command
        )
        settled = free_study.settled(sim, params)
        rec = {
            "trunk": "free",
            "body": body,
            "params": params.as_dict(),
            "params_deg": {
                k: math.degrees(v) for k, v in params.as_dict().items() if k != "period_s"
            },
            "free_period": free_period,
            "period_s": params.period_s if params.period_s is not None else sim.cfg.period,
            "objective": best[0],
            "cost_eq21": best[2].get("cost_eq21"),
            "residual_effort_N2m2": best[2].get("residual_effort"),
            "residual_weight": residual_weight,
            "impulse_weight": impulse_weight,
            "residual_impulse_mgT": best[2].get("residual_impulse_mgT"),
            "speed_m_s": best[2].get("speed_m_s"),
            "authors": authors,
            "beats_authors": best[0] <= authors["f"],
            "evaluations": evaluations,
            "wall_s": wall,
            "cmaes_time_to_1pct_s": time_to_within(history, best[0]),
            "seed": seed,
            "budget": budget,
            "sigma0_box_widths": sigma0,
            "stop": {k: str(v) for k, v in es.stop().items()},
            "speed_hold": hold.as_dict(),
            "bounds": {"lo": lo.tolist(), "hi": hi.tolist()},
            "backend": "processes (fork)",
            "workers": n,
            "morphology": sim.morph.as_dict(),
            "timestep_s": sim.dt,
            "periods": sim.periods,
            "free_yaw": sim.free_yaw,
            "ground_model": {
                **defaults.FREE_GROUND,
                "mu": sim.mu,
                "timeconst_s": sim.contact_timeconst,
            },
            **{
                k: gait_rec[k]
                for k in (
                    "residuals",
                    "ground",
                    "periodicity_error",
                    "trunk_excursion",
                    "without_residuals",
                    "table5",
                    "table5_within_2sd",
                    "tiptoe_extent_mm",
                    "duty_factor",
                    "contact_share",
                )
            },
            "settled": settled,
            "history": history,
            "versions": versions(),
            "command": command if command is not None else sys.argv,
        }
        files.write_json("optimum.json", rec)
        files.commit(last=["optimum.json"])
    return rec
