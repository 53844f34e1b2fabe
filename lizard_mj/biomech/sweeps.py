"""The paper's sweeps on the biomechanical model: Fig 10 and Fig 13 (section 4).

Both write their rows incrementally through :class:`lizard_mj.store.ResultStore` (Parquet
parts, atomic renames), so a sweep killed at any point and rerun with ``resume=True`` computes
only what is missing.

* **Fig 10**: Eq 21's cost over the waist and tail motion: one panel per (waist amplitude,
  tail amplitude) pair, each a waist-phase x tail-phase heat map (the paper's panels are
  40 x 40; waist amplitude changes down the grid, tail amplitude across). The legs keep the
  authors' published motion. Joint motion ``A sin(2 pi t / T + b)`` for both joints.
* **Fig 13**: waist and tail amplitude set equal (the tail with the authors' sign), from 2 to
  40 deg in 20 steps; at each amplitude the five leg parameters and the stride period
  (``period_s``, within :data:`~lizard_mj.biomech.gait.PERIOD_BOUNDS_S`) are re-optimised
  (CMA-ES, warm-started from the previous amplitude's optimum) for Eq 21 at the held speed,
  the body phases staying the authors'. At a held speed the stride length, duration and
  frequency can move only with the period (the paper's points keep duration = stride /
  4 m/s at every amplitude); ``free_period=False`` holds it at the simulator's T = 30 ms.
  Stride length, stride duration, stride frequency and duty factor against amplitude
  (Fig 13 b-d), and their Spearman rank correlations with it (:func:`fig13_trend`).
"""

from __future__ import annotations

import csv
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from tqdm import tqdm

from lizard_mj import defaults, interrupts
from lizard_mj.biomech import optimize as opt
from lizard_mj.biomech import warm
from lizard_mj.biomech.gait import (
    FREE_PERIOD_NAMES,
    PARAM_NAMES,
    PERIOD_BOUNDS_S,
    PERIOD_PARAM,
    GaitParams,
)
from lizard_mj.biomech.parallel import RESULT_KEYS, Evaluator
from lizard_mj.biomech.sweep_checks import timestep_check, warm_start_check
from lizard_mj.biomech.sweep_summary import (  # noqa: F401 (re-exported)
    FIG13_TRENDS,
    LEG_PARAMS,
    best_per_amplitude,
    fig10_summary,
    fig13_trend,
    pass_gain,
    trend_settled,
)
from lizard_mj.errors import LizardInputError
from lizard_mj.outputs import OutputSet
from lizard_mj.paper import FIG10_AMPLITUDES_DEG, FIG10_RESOLUTION, FIG13_AMPLITUDES_DEG
from lizard_mj.records import versions
from lizard_mj.store import ResultStore


def _check_amplitudes(amps: Sequence[float], name: str) -> list[float]:
    out = [float(a) for a in amps]
    if not out:
        raise LizardInputError(f"{name} needs at least one amplitude")
    for a in out:
        if not (math.isfinite(a) and 0.0 <= a <= 60.0):
            raise LizardInputError(f"{name} must be in [0, 60] deg, got {a:g}")
    return out


def fig10_points(amplitudes_deg: Sequence[float], resolution: int) -> list[dict]:
    """Every Fig 10 grid point: index, the two amplitudes (deg) and two phases (rad)."""
    if not (isinstance(resolution, int) and 2 <= resolution <= 400):
        raise LizardInputError(f"`resolution` must be an integer in [2, 400], got {resolution}")
    amps = _check_amplitudes(amplitudes_deg, "`amplitudes`")
    phases = 2 * math.pi * np.arange(resolution) / resolution
    pts = []
    for aw in amps:
        for at in amps:
            for bw in phases:
                for bt in phases:
                    pts.append(
                        {
                            "index": len(pts),
                            "waist_amplitude_deg": aw,
                            "tail_amplitude_deg": at,
                            "waist_phase_rad": float(bw),
                            "tail_phase_rad": float(bt),
                        }
                    )
    return pts


def fig10_rows(pts: list[dict], resolution: int) -> list[tuple[int, int]]:
    """Index ranges of :func:`fig10_points`' panel rows: a waist phase, the tail phases in order.

    A row is one chain of a warm-started sweep.
    """
    return [(a, a + resolution) for a in range(0, len(pts), resolution)]


def fig10_vector(base: np.ndarray, p: dict) -> np.ndarray:
    """The Table 4 vector (rad) of a Fig 10 point: ``base`` with its body motion."""
    x = base.copy()
    x[0] = math.radians(p["waist_amplitude_deg"])
    x[1] = p["waist_phase_rad"]
    x[2] = math.radians(p["tail_amplitude_deg"])
    x[3] = p["tail_phase_rad"]
    return x


def _meta(kind: str, evaluator: Evaluator, settings: dict, command: list[str] | None) -> dict:
    return {
        "sweep": kind,
        "settings": settings,
        "model": evaluator.spec.as_dict(),
        "evaluation": evaluator.spec.evaluation(),
        "versions": versions(),
        "command": command if command is not None else sys.argv,
        "backend": evaluator.backend,
        "workers": evaluator.workers,
    }


def run_fig10(
    out: Path,
    evaluator: Evaluator,
    *,
    legs: GaitParams,
    amplitudes_deg=FIG10_AMPLITUDES_DEG,
    resolution: int = FIG10_RESOLUTION,
    resume: bool = False,
    progress: bool = True,
    flush_every_s: float = defaults.FIG10_FLUSH_S,
    command: list[str] | None = None,
    check_timestep: float | None = defaults.REFERENCE_TIMESTEP,
    check_points: int = 24,
    warm_start: bool = True,
) -> dict:
    """Fig 10 sweep into ``out``: ``fig10.parquet``, ``fig10.png``, ``fig10_summary.json``.

    With ``warm_start`` each panel row (a waist phase, the tail phases in order) is one chain
    of warm-started evaluations (:mod:`.warm`); without, every point runs from rest.

    ``check_points`` grid points spread over the sweep are run again at ``check_timestep``
    (the model's own 1e-5 s) and the summary says how far the sweep's costs are from those
    (``timestep_check``), so a sweep at a coarser step states its own error.

    On the free trunk (an evaluator of :class:`~.free_search.FreeEvalSpec`) the summary's
    ``residual_effort`` is the same summary of the residual servos' effort R in place of
    Eq 21 (what the trunk needs from outside).

    Returns a summary: points, failed, the cheapest point per panel, wall time.
    """
    pts = fig10_points(amplitudes_deg, resolution)
    settings = {
        "amplitudes_deg": [float(a) for a in amplitudes_deg],
        "resolution": resolution,
        "legs": {k: v for k, v in legs.as_dict().items() if k in LEG_PARAMS},
        "phase_grid": "2 pi k / resolution, k = 0 .. resolution - 1",
        "warm_start": warm.rule() if warm_start else None,
    }
    store = ResultStore(
        out,
        "fig10",
        _meta("fig10", evaluator, settings, command),
        match=("sweep", "settings", "model", "evaluation"),
        resume=resume,
    )
    done = store.done_indices()
    todo, chains = _fig10_todo(pts, done, resolution, warm_start)
    computing = sum(p["index"] not in done for p in todo)
    base = legs.vector()
    t0 = time.perf_counter()
    last = time.monotonic()
    bar = tqdm(
        total=len(pts),
        initial=len(pts) - computing,
        desc="fig10",
        unit="gait",
        disable=not progress,
        smoothing=0.05,
    )
    stopped = False
    with interrupts.stop_requests():  # Ctrl-C: the points so far are kept, then one line
        try:
            xs = [fig10_vector(base, p) for p in todo]
            for i, res in evaluator.imap(xs, chains=chains):
                if todo[i]["index"] in done:  # a chain's point kept from before
                    continue
                store.add({**todo[i], **res})
                bar.update(1)
                if interrupts.requested():
                    stopped = True
                    break
                if time.monotonic() - last > flush_every_s:
                    store.flush()
                    last = time.monotonic()
        finally:
            store.flush()  # an error or a second Ctrl-C: keep every finished point
            bar.close()
    if stopped:
        raise _stopped(store, len(store.done()), len(pts), "grid points")
    wall = time.perf_counter() - t0
    from lizard_mj.biomech.figures import fig10_heatmaps

    # The table, its description, the figure and the summary appear together: a resumed
    # sweep cut short leaves the finished set it found as it was.
    with OutputSet(out) as files:
        rows = store.finish({"wall_s_last_run": wall, "computed_last_run": computing}, files)
        summary = fig10_summary(rows)
        if any("residual_effort" in r for r in rows):  # the free trunk: R's map too
            summary["residual_effort"] = fig10_summary(
                [{**r, "cost_eq21": r["residual_effort"]} for r in rows]
            )
        summary.update(points=len(pts), computed=computing, wall_s=wall, table=store.final.name)
        summary["timestep_s"] = evaluator.spec.timestep  # None: the model's own step
        summary["versions"] = versions()
        if warm_start and check_points > 0:
            summary["warm_start_check"] = warm_start_check(
                rows, evaluator, lambda r: fig10_vector(base, r), check_points
            )
        if check_timestep is not None and check_points > 0:
            summary["timestep_check"] = timestep_check(
                rows, evaluator, lambda r: fig10_vector(base, r), check_timestep, check_points
            )
        fig10_heatmaps(rows, files.path("fig10.png"))
        files.write_json("fig10_summary.json", summary)
        files.commit(last=["fig10_summary.json"])
    return summary


def _fig10_todo(
    pts: list[dict], done: set, resolution: int, warm_start: bool
) -> tuple[list[dict], list[tuple[int, int]] | None]:
    """The points to run and, warm-started, their chains (index ranges into them).

    A chain is a panel row: one waist phase, the tail phases in order. A row with any point
    missing runs whole, so its points are those of an uninterrupted sweep; the caller keeps
    the points it has.
    """
    if not warm_start:
        return [p for p in pts if p["index"] not in done], None
    todo, chains = [], []
    for a, b in fig10_rows(pts, resolution):
        row = pts[a:b]
        if any(p["index"] not in done for p in row):
            chains.append((len(todo), len(todo) + len(row)))
            todo.extend(row)
    return todo, chains


def _stopped(store: ResultStore, kept: int, total: int, what: str) -> interrupts.Interrupted:
    """What a sweep that Ctrl-C stopped says: how much it kept, where, how to go on."""
    return interrupts.Interrupted(
        f"{kept} of {total} {what} are kept in {store.parts}; rerun with `resume` to finish "
        f"(a finished {store.final.name} already there is untouched)"
    )


def run_fig13(
    out: Path,
    evaluator: Evaluator,
    *,
    start: GaitParams,
    amplitudes_deg=FIG13_AMPLITUDES_DEG,
    budget: int = defaults.FIG13["budget"],
    sigma0: float = defaults.FIG13["sigma0"],
    seed: int = defaults.FIG13["seed"],
    hold: opt.SpeedHold | None = None,
    resume: bool = False,
    progress: bool = True,
    command: list[str] | None = None,
    free_period: bool = defaults.FIG13["free_period"],
    passes: int | None = defaults.FIG13["passes"],
    check_timestep: float | None = None,
) -> dict:
    """Fig 13 sweep into ``out``: table, CSV, figure and trend summary.

    Writes ``fig13.parquet``, ``fig13.csv``, ``fig13.png`` and ``fig13_summary.json``
    (:func:`fig13_trend`, written last).

    Args:
        out: Output folder.
        evaluator: Where the gaits run.
        start: Body phases and the first amplitude's leg start (the authors' preset).
        amplitudes_deg: Waist = tail amplitudes (deg), in sweep order (each search starts
            from the previous one's optimum).
        budget: CMA-ES evaluations per amplitude.
        sigma0: CMA-ES step (box widths) of each warm-started search.
        seed: Seed of the first amplitude's search (the i-th uses seed + i).
        hold: Speed hold (default :class:`~.optimize.SpeedHold`).
        resume: Finish a table already in ``out``.
        progress: Show a progress bar.
        command: Command line recorded with the table.
        free_period: Search the stride period with the legs (the paper's Fig 13, default);
            False holds it at the evaluator's period (30 ms).
        passes: 1 (up the amplitudes) or 2 (up, then back down, each amplitude keeping the
            better search); default 2 with the period free, 1 with it held (the sweep as it
            was before the period could move).
        check_timestep: Re-run the kept optima at this step (s) and give the cost and speed
            differences in the summary (``timestep_check``); None, or the sweep's own step,
            skips it.
    """
    amps = _check_amplitudes(amplitudes_deg, "`amplitudes`")
    passes = (2 if free_period else 1) if passes is None else passes
    if passes not in (1, 2):
        raise LizardInputError(f"`passes` must be 1 or 2, got {passes!r}")
    hold = (hold or opt.SpeedHold()).validate()
    names = FREE_PERIOD_NAMES if free_period else PARAM_NAMES
    searched = (*LEG_PARAMS, PERIOD_PARAM) if free_period else LEG_PARAMS
    opt.check_search(budget, sigma0, len(searched))  # before anything is written
    from lizard_mj.biomech.model import compile_model

    bounds = opt.param_bounds(compile_model(evaluator.spec.morph()), period=free_period)
    period0 = evaluator.spec.period if start.period_s is None else start.period_s
    settings = {
        "amplitudes_deg": amps,
        "budget_per_amplitude": budget,
        "sigma0": sigma0,
        "seed": seed,
        "speed_hold": hold.as_dict(),
        "body_phases_rad": [start.waist_phase, start.tail_phase],
        "start_legs": {k: v for k, v in start.as_dict().items() if k in LEG_PARAMS},
        "rule": "waist amplitude = A, tail amplitude = -A; legs re-optimised (CMA-ES)",
        "period": (
            {"free": True, "bounds_s": list(PERIOD_BOUNDS_S), "start_s": period0}
            if free_period
            else {"free": False, "held_s": period0}
        ),
        "passes": passes,
    }
    store = ResultStore(
        out,
        "fig13",
        _meta("fig13", evaluator, settings, command),
        match=("sweep", "settings", "model", "evaluation"),
        resume=resume,
    )
    done = {int(r["index"]): r for r in store.done()}
    free = np.array([n in searched for n in names])
    x_prev = (start.with_period(period0) if free_period else start).vector()
    # Pass 1 climbs the amplitudes, pass 2 (if any) comes back down from the largest, each
    # search warm-started from the one before; each amplitude keeps its pass with the lower
    # objective, so that a trend is not the path the continuation took.
    order = list(enumerate(amps))
    if passes == 2:
        order += [(len(amps) + j, a) for j, a in enumerate(reversed(amps))]
    t0 = time.perf_counter()
    bar = tqdm(total=len(order) * budget, desc="fig13", unit="gait", disable=not progress)
    stopped = False
    with interrupts.stop_requests():  # Ctrl-C: the finished searches are kept, then one line
        try:
            for index, a in order:
                if index in done:
                    x_prev = np.array([done[index][n] for n in names])
                    bar.update(budget)
                    continue
                x0 = x_prev.copy()
                x0[0], x0[2] = math.radians(a), -math.radians(a)
                try:
                    r = opt.cmaes(
                        evaluator,
                        x0,
                        bounds=bounds,
                        budget=budget,
                        sigma0=sigma0,
                        seed=seed + index,
                        hold=hold,
                        restarts=0,
                        free=free,
                        progress=bar.update,
                    )
                except KeyboardInterrupt:  # before its first generation came back
                    stopped = True
                    break
                if r.interrupted:  # a search cut short is no row: its amplitude is redone
                    stopped = True
                    break
                row = {
                    "index": index,
                    "amplitude_deg": a,
                    "pass": 1 + (index >= len(amps)),
                    "period_s": period0,
                    **r.params(),
                    "objective": r.f,
                    **dict.fromkeys(RESULT_KEYS, math.nan),  # a search with no result: NaN
                    **{k: v for k, v in r.result.items() if k not in ("ok", "error")},
                    "ok": bool(r.result.get("ok", False)),
                    "evaluations": r.evaluations,
                    "wall_s": r.wall_s,
                }
                store.add(row)
                store.flush()
                x_prev = r.x if row["ok"] else x_prev
        finally:
            store.flush()
            bar.close()
    if stopped:
        raise _stopped(store, len(store.done()), len(order), "amplitude searches")
    wall = time.perf_counter() - t0
    cols = [
        "amplitude_deg",
        "stride_length_mm",
        "stride_duration_ms",
        "stride_frequency_hz",
        "duty_factor",
        "period_s",
        "speed_m_s",
        "cost_eq21",
        "objective",
        "hip_height_mm",
        "flight_share",
        *PARAM_NAMES,
        "evaluations",
        "pass",
    ]
    from lizard_mj.biomech.figures import fig13_curves

    with OutputSet(out) as files:  # the table and what is made of it appear together
        searched_rows = store.finish({"wall_s_last_run": wall}, files)
        rows = best_per_amplitude(searched_rows)
        trend = {
            **fig13_trend(rows, bounds),
            "free_period": free_period,
            "passes": passes,
            "pass_kept": [r["pass"] for r in rows],
            "pass_gain": pass_gain(searched_rows),
            "wall_s_last_run": wall,
            "settings": settings,
            "versions": versions(),
        }
        trend["stride_trend_settled"] = trend_settled(trend, trend["pass_gain"])
        trend["timestep_s"] = evaluator.spec.timestep  # None: the model's own step
        if check_timestep is not None:
            trend["timestep_check"] = timestep_check(
                rows, evaluator, lambda r: [r[n] for n in names], check_timestep, len(rows)
            )
        with open(files.path("fig13.csv"), "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(cols)
            for r in rows:
                w.writerow([r[c] for c in cols])
        fig13_curves(rows, files.path("fig13.png"), free_period=free_period)
        files.write_json("fig13_summary.json", {**trend, "versions": versions()})
        files.commit(last=["fig13.csv", "fig13_summary.json"])
    return {"rows": rows, "wall_s": wall, "table": str(store.final), "trend": trend}
