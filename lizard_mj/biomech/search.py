"""The torque-minimising gait search as one call (``lizard-mj optimize``, ``reproduce``).

:func:`run_optimize` evaluates the authors' preset, runs CMA-ES (and an optional SLSQP polish)
over the nine Table 4 parameters (ten with the stride period free, or nine at a held period of
its own) with a parallel :class:`~.parallel.Evaluator`, runs the optimum in full (4 periods,
``mj_inverse``) into ``OUT/gait/``, checks its step (the optimum again at half the step), and
writes ``optimum.json`` (with Table 5 beside the real lizard) and ``convergence.png``.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

from lizard_mj import defaults, interrupts
from lizard_mj.biomech import figures, gait, study, window
from lizard_mj.biomech import optimize as opt
from lizard_mj.biomech.model import compile_model
from lizard_mj.biomech.parallel import EvalSpec, Evaluator
from lizard_mj.errors import LizardInputError
from lizard_mj.outputs import OutputSet
from lizard_mj.records import command_line, versions

#: Where an interrupted search writes its best so far, inside its output folder.
INTERRUPTED = "interrupted"


def run_optimize(
    out: Path,
    *,
    spec: EvalSpec,
    backend: str = defaults.DEFAULT_BACKEND,
    workers: int | None = None,
    address: str | None = None,
    budget: int = defaults.OPTIMIZE["budget"],
    seed: int = defaults.OPTIMIZE["seed"],
    sigma0: float = defaults.OPTIMIZE["sigma0"],
    start: str = defaults.OPTIMIZE["start"],
    restarts: int = defaults.OPTIMIZE["restarts"],
    polish: bool = False,
    hold=None,
    quiet: bool = False,
    command: list[str] | None = None,
    free_period: bool = False,
    period: float | None = None,
) -> dict:
    """``lizard-mj optimize`` as a function: writes and returns ``optimum.json``'s record.

    Args:
        out: Output folder.
        spec: The model the gaits run on.
        backend: Where the evaluations run (:class:`~.parallel.Evaluator`).
        workers: Parallel workers (default: every core).
        address: Ray cluster address (``backend="ray"`` only).
        budget: Most CMA-ES evaluations, all restarts together.
        seed: CMA-ES seed.
        sigma0: Initial step in units of each parameter's bound width.
        start: ``authors`` (the authors' preset) or ``random`` (a random point of the box).
        restarts: IPOP restarts after the first run.
        polish: Polish the optimum with SLSQP.
        hold: The speed hold (:class:`~.optimize.SpeedHold`; default: 4 m/s, section 4).
        quiet: No progress bar.
        command: The command line recorded in ``optimum.json``.
        free_period: Search the stride period too (``period_s``, a tenth parameter, within
            :data:`~lizard_mj.biomech.gait.PERIOD_BOUNDS_S`; it starts at ``spec.period``).
        period: Hold the stride period at this value (s) instead of ``spec.period``.

    Returns:
        ``optimum.json``'s record; its ``folder`` is where the set was written: ``out``, or,
        for a search that Ctrl-C cut short (``interrupted``), ``out/interrupted/``, so that a
        finished result already in ``out`` stays as it is.

    Raises:
        KeyboardInterrupt: Ctrl-C before the search had a result (nothing is written).
    """
    from tqdm import tqdm

    if free_period and period is not None:
        raise LizardInputError(
            "`free_period` and `period` exclude each other: the period is either searched or held"
        )
    hold = hold if hold is not None else opt.SpeedHold()
    command = command if command is not None else command_line()
    authors = gait.preset("authors")
    x0 = authors.vector()
    free = None
    if free_period or period is not None:
        held = spec.period if period is None else period
        x0 = authors.with_period(held).vector()  # checks the period's bounds
        free = None if free_period else [True] * len(gait.PARAM_NAMES) + [False]
    opt.check_search(budget, sigma0, len(x0) if free is None else sum(free))
    sim = spec.build()  # a bad time step is one clear error here, not one per worker
    morph = spec.morph()
    bounds = opt.param_bounds(compile_model(morph), period=len(x0) > len(gait.PARAM_NAMES))
    t0 = time.perf_counter()
    # Ctrl-C from here to the end of the search stops it between batches (its best so far
    # kept); a second Ctrl-C, or one in the final full run, interrupts at once.
    with Evaluator(spec, backend, workers, address) as ev, interrupts.stop_requests():
        n_workers = ev.workers
        auth = ev.map([authors.vector()])[0]
        auth_f = opt.objective(auth, hold)
        # closed before any message: Ctrl-C ends the bar, then the one line
        with tqdm(total=budget, desc="cma-es", unit="gait", disable=quiet) as bar:
            res = opt.cmaes(
                ev,
                x0,
                bounds=bounds,
                budget=budget,
                sigma0=sigma0,
                seed=seed,
                hold=hold,
                restarts=restarts,
                free=free,
                random_start=start == "random",
                progress=bar.update,
            )
        best = res
        pol = None
        interrupted = res.interrupted
        if polish and not res.interrupted:
            with tqdm(desc="slsqp", unit="gait", disable=quiet) as pbar:
                p = opt.polish(ev, res.x, bounds=bounds, hold=hold, free=free, progress=pbar.update)
            pol = {
                "before_f": res.f,
                "after_f": p.f,
                "improved": p.f < res.f,
                "relative_change": (p.f - res.f) / res.f,
                "evaluations": p.evaluations,
                "wall_s": p.wall_s,
                "history": p.history,
                "interrupted": p.interrupted,
            }
            interrupted = p.interrupted
            if p.f < res.f:
                best = p
    wall = time.perf_counter() - t0
    check = timestep_check(spec, sim, best.x, best.result)
    if interrupted:
        # A finished result is replaced only by a finished one: the best so far of a search
        # cut short goes beside it, in a folder that says so.
        out = out / INTERRUPTED
    out.mkdir(parents=True, exist_ok=True)
    params = gait.GaitParams.from_vector(best.x)
    with OutputSet(out) as files:  # an error or Ctrl-C leaves the previous result
        full = study.run_gait(
            params,
            preset=None,
            morph=morph,
            cfg=spec.config(),
            integrator=spec.integrator,
            timestep=spec.timestep,
            grm_at=spec.grm_at,
            out_dir=files.sub("gait"),
            command=command,
        )
        t1pct = opt.time_to_within(res.history, res.f)
        table5 = study.table5_rows(full)
        rec = {
            "params": best.params(),
            "params_deg": {
                k: math.degrees(v) for k, v in best.params().items() if k != gait.PERIOD_PARAM
            },
            "free_period": free_period,
            "period_s": spec.period if params.period_s is None else params.period_s,
            "period_held_s": None if free_period else (spec.period if period is None else period),
            "cost_eq21": best.result["cost_eq21"],
            "objective": best.f,
            "speed_m_s": best.result["speed_m_s"],
            "authors_cost_eq21": auth["cost_eq21"],
            "authors_objective": auth_f,
            "authors_speed_m_s": auth["speed_m_s"],
            "cost_ratio_vs_authors": best.result["cost_eq21"] / auth["cost_eq21"],
            "beats_authors": best.f <= auth_f,
            "evaluations": res.evaluations + (pol["evaluations"] if pol else 0),
            "cmaes_evaluations": res.evaluations,
            "wall_s": wall,
            "cmaes_wall_s": res.wall_s,
            "cmaes_time_to_1pct_s": t1pct,
            "seed": seed,
            "budget": budget,
            "sigma0_box_widths": sigma0,
            "start": start,
            "restarts": restarts,
            "stop": res.stop,
            "interrupted": interrupted,
            "speed_hold": hold.as_dict(),
            "polish": pol,
            "result": best.result,
            "optimum_full_run": {
                k: full[k]
                for k in (
                    "cost_eq21",
                    "speed_m_s",
                    "stride_length_mm",
                    "stride_width_mm",
                    "stride_duration_ms",
                    "duty_factor",
                    "hip_height_mm",
                    "tiptoe_extent_mm",
                    "grm_peak_Nm",
                    "grf_peak_N",
                    "toe_slip_mm_max",
                    "tracking_rms_deg",
                    "fwd_inv_max_rel_err",
                    "periodicity_rel",
                    "cost_per_joint",
                    "touchdown_toe_speed_m_s",
                    "touchdown_joint_impulse_max_Nms",
                    "cost_share_1ms_after_touchdown",
                    "trunk",
                    "residuals",
                    "ground",
                )
            },
            "bounds_rad": {
                n: [float(lo), float(hi)]
                for n, lo, hi in zip(opt.names_of(x0), *bounds, strict=True)
            },
            "table5": table5,
            "table5_within_2sd": sum(r["within_2sd"] for r in table5),
            "timestep_check": check,
            "model": spec.as_dict(),
            "evaluation": window.rule(),
            "backend": backend,
            "workers": n_workers,
            "history": res.history,
            "versions": versions(),
            "command": command,
        }
        figures.convergence(
            res.history,
            auth_f,
            files.path("convergence.png"),
            polish=pol["history"] if pol else None,
            authors_cost=auth["cost_eq21"],
        )
        files.write_json("optimum.json", rec)
        # optimum.json describes the whole set (gait/ included): it goes last.
        files.commit(last=["gait/gait.json", "optimum.json"])
    return {**rec, "folder": str(out)}


def timestep_check(spec: EvalSpec, sim, x, result: dict) -> dict:
    """The gait ``x`` again at half the step (twice the steps per period): relative changes.

    ``cost_rel_change`` and ``stride_rel_change`` are (half step) / (search step) - 1 of
    ``cost_eq21`` and ``stride_length_mm``; the step is fine where both are under 1 %.
    ``sim`` is ``spec``'s simulator at its own step (its ``n_period`` and ``opt.timestep``).
    """
    from dataclasses import replace

    from lizard_mj.biomech.parallel import evaluate_point

    half = replace(
        spec, timestep=sim.model.opt.timestep / 2 if spec.timestep is None else spec.timestep / 2
    )
    fine = evaluate_point(half.build(), x)
    if not (fine["ok"] and result.get("ok", True)):
        return {"ok": False, "error": fine.get("error", "")}
    period = x[-1] if len(x) > len(gait.PARAM_NAMES) else spec.period
    return {
        "ok": True,
        "steps_per_period": sim.n_period,
        "timestep_s": period / sim.n_period,
        "half_timestep_s": period / (2 * sim.n_period),
        "cost_rel_change": fine["cost_eq21"] / result["cost_eq21"] - 1.0,
        "stride_rel_change": fine["stride_length_mm"] / result["stride_length_mm"] - 1.0,
        "half_step_cost_eq21": fine["cost_eq21"],
    }
