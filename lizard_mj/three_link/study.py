"""The three-link study end to end: optimise, measure, compare with the paper, save.

:func:`run_theory` is the library entry point behind ``lizard-mj theory``; it returns the
``theory.json`` record and writes the figures when given a folder.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from lizard_mj import defaults, reference
from lizard_mj.errors import LizardInputError
from lizard_mj.outputs import OutputSet
from lizard_mj.records import versions
from lizard_mj.three_link import appendix_a1
from lizard_mj.three_link import optimize as optimize_mod
from lizard_mj.three_link.model import Morphology
from lizard_mj.three_link.optimize import DEFAULT_STARTS, optimize, wrap_phases
from lizard_mj.three_link.sim import Evaluation, TheoryConfig, ThreeLinkSim

INTEGRATORS = defaults.THREE_LINK_INTEGRATORS


def s_shape_fraction(ev: Evaluation) -> float:
    """Share of the period in which the body is S-shaped.

    With both joint angles counter-clockwise relative to the posterior body, the anterior
    body and the tail lie on opposite sides of the pelvis axis (an S) when the waist and
    tail angles have the same sign, and on the same side (a C) when their signs differ.
    """
    w, t = ev.series["waist"], ev.series["tail"]
    return float(np.mean(w * t > 0))


def cost_split(sim: ThreeLinkSim, ev: Evaluation) -> dict[str, float]:
    """Eq (2) split as in section 2C: integrals of (Tbw + Tbt)^2 / 2 and (Tbw - Tbt)^2 / 2.

    ``sum_part`` is the share of the joints' net moment on the posterior body,
    ``difference_part`` that of their uneven split (N^2 m^2 s, over one period).
    """
    w, t = ev.series["waist_torque"], ev.series["tail_torque"]
    n = sim.cfg.measure_periods
    return {
        "sum_part": float(np.sum((w + t) ** 2) / 2 * sim.dt / n),
        "difference_part": float(np.sum((w - t) ** 2) / 2 * sim.dt / n),
    }


def motion_phases(sim: ThreeLinkSim, ev: Evaluation) -> dict[str, tuple[float, float]]:
    """Sine fit (amplitude rad, phase rad at the pelvis origin) of the simulated angles."""
    p = sim.omega * ev.t
    return {k: reference.sine_phase(p, ev.series[k]) for k in ("yaw", "waist", "tail")}


def grm_min(
    sim: ThreeLinkSim,
    starts=DEFAULT_STARTS,
    progress: Callable[[int], None] | None = None,
) -> tuple[float, np.ndarray]:
    """Smallest peak |M_z| (N m) the undulation can reach, and where (SLSQP, several starts).

    Searches the same Cartesian coefficients as :func:`optimize.optimize`.
    """
    best = (math.inf, np.zeros(4))
    bound = optimize_mod.COEFFICIENT_BOUND
    problem = optimize_mod.Problem(sim, None, 1.0, 1e-5)  # batched forward differences
    for x0 in starts:
        z0 = np.clip(optimize_mod.to_cartesian(np.asarray(x0, dtype=float)), -bound, bound)
        r = minimize(
            problem.grm_peak,
            z0,
            jac=problem.dgrm_peak,
            method="SLSQP",
            bounds=[(-bound, bound)] * 4,
            options={"maxiter": 60},
        )
        if r.fun < best[0]:
            best = (float(r.fun), optimize_mod.from_cartesian(r.x))
        if progress:
            progress(1)
    return best


def integrator_check(
    morph: Morphology,
    cfg: TheoryConfig,
    x: np.ndarray,
    timestep: float | None,
    grm_bound: float | None = None,
    progress: Callable[[int], None] | None = None,
) -> dict[str, dict]:
    """Does the integrator change the answer? Re-evaluate and re-optimise under each one.

    For every MuJoCo integrator at the same step, and for RK4 at half the step: the cost and
    GRM of the given optimum ``x``, and the optimum SLSQP finds from ``x`` with that
    integrator.
    """
    out: dict[str, dict] = {}
    runs = [(name, name) for name in INTEGRATORS] + [("RK4_half_timestep", "RK4")]
    for label, integ in runs:
        # INTEGRATORS starts with RK4 at the given step, which sets the half step.
        dt = out["RK4"]["timestep_s"] / 2 if label == "RK4_half_timestep" else timestep
        sim = ThreeLinkSim(morph, cfg, integrator=integ, timestep=dt)
        ev = sim.evaluate(x[None])[0]
        res = optimize(sim, starts=(tuple(x),), grm_bound=grm_bound)
        xo = res.x
        out[label] = {
            "timestep_s": sim.dt,
            "cost_at_given": ev.cost,
            "grm_peak_Nm_at_given": ev.grm_peak,
            "warnings": sum(ev.warnings.values()) + sum(res.evaluation.warnings.values()),
            "optimum": {
                "waist_amplitude_deg": math.degrees(xo[0]),
                "waist_phase_rad": float(xo[1]),
                "tail_amplitude_deg": math.degrees(xo[2]),
                "tail_phase_rad": float(xo[3]),
                "cost": res.evaluation.cost,
                "converged": res.converged,
            },
        }
        if progress:
            progress(1)
    ref = out["RK4"]["optimum"]
    for v in out.values():
        o = v["optimum"]
        v["optimum_shift_vs_RK4"] = {
            "waist_amplitude_deg": o["waist_amplitude_deg"] - ref["waist_amplitude_deg"],
            "waist_phase_T": reference.wrap(o["waist_phase_rad"] - ref["waist_phase_rad"])
            / (2 * math.pi),
            "tail_amplitude_deg": o["tail_amplitude_deg"] - ref["tail_amplitude_deg"],
            "tail_phase_T": reference.wrap(o["tail_phase_rad"] - ref["tail_phase_rad"])
            / (2 * math.pi),
            "cost_rel": (o["cost"] - ref["cost"]) / ref["cost"] if ref["cost"] else float("nan"),
        }
    return out


def phase_error_periods(ours: float, theirs: float) -> float:
    """|ours - theirs| wrapped to half a period, in periods T."""
    return abs(reference.wrap(ours - theirs)) / (2 * math.pi)


def compare_fig6(phases: dict[str, tuple[float, float]]) -> dict:
    """Phase errors against Fig 6 (real lizard and the paper's model), or why there are none."""
    try:
        ref = reference.fig6_phases()
    except reference.ReferenceDataMissingError as exc:
        # Keep the keys of the theory.json contract; their values are unknown without the data.
        return {
            "reference_available": False,
            "reference_message": str(exc),
            "phase_error_waist_T": None,
            "phase_error_tail_T": None,
        }
    ours = {j: phases[j][1] for j in ("waist", "tail")}
    rel = {
        "ours": reference.wrap(ours["tail"] - ours["waist"]) / (2 * math.pi),
        "real_lizard": reference.wrap(ref["tail"]["real_lizard"] - ref["waist"]["real_lizard"])
        / (2 * math.pi),
        "paper_model": reference.wrap(ref["tail"]["paper_model"] - ref["waist"]["paper_model"])
        / (2 * math.pi),
    }
    return {
        "reference_available": True,
        "phase_error_waist_T": phase_error_periods(ours["waist"], ref["waist"]["real_lizard"]),
        "phase_error_tail_T": phase_error_periods(ours["tail"], ref["tail"]["real_lizard"]),
        "phase_error_waist_vs_paper_model_T": phase_error_periods(
            ours["waist"], ref["waist"]["paper_model"]
        ),
        "phase_error_tail_vs_paper_model_T": phase_error_periods(
            ours["tail"], ref["tail"]["paper_model"]
        ),
        "paper_model_phase_error_waist_T": phase_error_periods(
            ref["waist"]["paper_model"], ref["waist"]["real_lizard"]
        ),
        "paper_model_phase_error_tail_T": phase_error_periods(
            ref["tail"]["paper_model"], ref["tail"]["real_lizard"]
        ),
        "fig6_phases_rad": ref,
        "tail_minus_waist_phase_T": rel,
        "relative_phase_error_T": abs(rel["ours"] - rel["real_lizard"]),
    }


GRM_MODES = ("rigid", "min", "none")


def parse_grm_max(value: str | float) -> str | float:
    """Check a GRM bound: ``rigid``, ``min``, ``none`` or a positive moment (N m).

    Raises:
        LizardInputError: For anything else, with the accepted forms in the message.
    """
    if isinstance(value, str) and value in GRM_MODES:
        return value
    try:
        v = float(value)
    except ValueError:
        raise LizardInputError(
            f"`grm_max` must be rigid, min, none or a number (N m), got {value!r}"
        ) from None
    if not (math.isfinite(v) and v > 0):
        raise LizardInputError(f"`grm_max` must be a positive finite moment (N m), got {value}")
    return v


def run_theory(
    variant_name: str,
    morph: Morphology,
    cfg: TheoryConfig | None = None,
    *,
    grm_max: str | float = "min",
    evaluate_only: np.ndarray | None = None,
    starts: tuple[tuple[float, float, float, float], ...] = DEFAULT_STARTS,
    integrator: str = "RK4",
    timestep: float | None = None,
    nthread: int | None = None,
    check_integrators: bool = True,
    out_dir: Path | None = None,
    figures: bool = True,
    progress: Callable[[int], None] | None = None,
) -> dict:
    """Optimise (or evaluate) the three-link undulation of one morphology and report it.

    Args:
        variant_name: Label for the report (``a``..``e`` or ``custom``).
        morph: Link sizes and masses.
        cfg: Gait settings; :class:`TheoryConfig` defaults when None.
        grm_max: Bound on peak |M_z|: ``"min"`` (default: 5 % above the smallest peak any
            undulation reaches, the paper's section 2C, "in the optimization process, the GRM
            (M_z) is set to a minimum value"), ``"rigid"`` (the unbent body's peak: undulation
            may not make the ground work harder than a stiff body; it never binds),
            ``"none"``, or a number (N m).
        evaluate_only: Evaluate this ``[a1, b1, a2, b2]`` (rad) instead of optimising.
        starts: SLSQP starts (rad).
        integrator: MuJoCo integrator.
        timestep: Step (s), None for the model's.
        nthread: Rollout threads.
        check_integrators: Re-evaluate the result under every integrator.
        out_dir: Folder for ``theory.json`` and the figures; None writes nothing.
        figures: Write the Fig 5 and Fig 6 figures (needs ``out_dir``).
        progress: Called with 1 per finished SLSQP start and per integrator checked.

    Returns:
        The ``theory.json`` record.
    """
    t0 = time.perf_counter()
    cfg = (cfg or TheoryConfig()).validate()
    sim = ThreeLinkSim(morph, cfg, integrator=integrator, timestep=timestep, nthread=nthread)
    rigid = sim.evaluate(np.zeros((1, 4)))[0]

    grm_max = parse_grm_max(grm_max)
    grm_info: dict = {"mode": str(grm_max) if isinstance(grm_max, str) else "value"}
    if grm_max == "none":
        bound = None
    elif grm_max == "rigid":
        bound = rigid.grm_peak
    elif grm_max == "min" and evaluate_only is not None:
        bound = None  # an evaluated point is not bounded: no search for the smallest GRM
        grm_info.update(note="not searched: the point is evaluated, not optimised")
    elif grm_max == "min":
        gmin, xmin = grm_min(sim, progress=progress)
        bound = 1.05 * gmin
        grm_info.update(min_reachable_Nm=gmin, min_at=[float(v) for v in xmin])
        starts = (*starts, tuple(float(v) for v in xmin))
    else:
        bound = grm_max

    if evaluate_only is not None:
        x = wrap_phases(np.asarray(evaluate_only, dtype=float))
        ev = sim.evaluate(x[None])[0]
        converged, message, runs, nfev = None, "evaluated, not optimised", [], 2
    else:
        res = optimize(
            sim, starts=starts, grm_bound=bound, cost_scale=rigid.cost, progress=progress
        )
        x, ev, converged, message, runs, nfev = (
            res.x,
            res.evaluation,
            res.converged,
            res.message,
            res.runs,
            res.nfev + 1,
        )

    # Periodic steady state: run once more with one extra warm-up period and compare.
    longer = replace(cfg, warmup_periods=cfg.warmup_periods + 1)
    sim_long = ThreeLinkSim(morph, longer, integrator=integrator, timestep=timestep, nthread=1)
    ev_long = sim_long.evaluate(x[None])[0]
    phases = motion_phases(sim, ev)
    frac = s_shape_fraction(ev)
    record: dict = {
        "variant": variant_name,
        "morphology": morph.as_dict(),
        "waist_amplitude_deg": math.degrees(x[0]),
        "waist_phase_rad": float(x[1]),
        "tail_amplitude_deg": math.degrees(x[2]),
        "tail_phase_rad": float(x[3]),
        "angle_convention": (
            "joint angles counter-clockwise seen from above, anterior body and tail relative "
            "to the posterior body; phases relative to the pelvis sine q2 = A sin(2 pi t/Tp) "
            "(phase 0 at t = 0), wrapped to (-pi, pi]"
        ),
        "cost": ev.cost,
        "cost_units": "N^2 m^2 s (Eq 2 over one period)",
        # Section 2C: Tbw^2 + Tbt^2 = ((Tbw + Tbt)^2 + (Tbw - Tbt)^2) / 2. With both torques
        # counter-clockwise on the moving link, -(Tbw + Tbt) is the joints' net moment on the
        # pelvis and Tbw - Tbt their uneven share.
        "cost_split": cost_split(sim, ev),
        "cost_rigid": rigid.cost,
        "cost_ratio_vs_rigid": ev.cost / rigid.cost if rigid.cost else float("nan"),
        "grm_peak_Nm": ev.grm_peak,
        "grm_peak_rigid_Nm": rigid.grm_peak,
        "grm_bound_Nm": bound,
        "grm_bound": grm_info,
        "grm_bound_active": bool(bound is not None and ev.grm_peak >= 0.999 * bound),
        "s_shape": bool(frac > 0.5),
        "s_shape_fraction": frac,
        "waist_phase_actual_rad": phases["waist"][1],
        "tail_phase_actual_rad": phases["tail"][1],
        "converged": converged,
        "optimizer_message": message,
        "optimizer_runs": runs,
        "simulations": nfev,
        "tracking_rms_deg": {
            k: math.degrees(v)
            for k, v in zip(("yaw", "waist", "tail"), ev.tracking_rms, strict=True)
        },
        "periodicity_rel": ev_long.periodicity,
        "cost_rel_change_one_more_warmup": (ev_long.cost - ev.cost) / ev.cost if ev.cost else 0.0,
        "warmup_periods": cfg.warmup_periods,
        "measure_periods": cfg.measure_periods,
        "mujoco_warnings": ev.warnings,
        "integrator": integrator,
        "timestep_s": sim.dt,
        "config": {k: v for k, v in asdict(cfg).items()},
        "versions": versions(),
    }
    record.update(compare_fig6(phases))
    record["appendix_a1_check"] = {
        "what": "max |paper's Eqs 22-36 - MuJoCo| / peak, over the measured period",
        "at_result": appendix_a1.compare_with_mujoco(sim, x),
        "at_unbent_body": appendix_a1.compare_with_mujoco(sim, np.zeros(4)),
    }
    if check_integrators:
        record["integrator_check"] = integrator_check(
            morph, cfg, x, timestep, bound, progress=progress
        )
    record["wall_s"] = time.perf_counter() - t0
    record["command"] = " ".join(sys.argv)

    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        with OutputSet(out_dir) as out:
            names = []
            if figures:
                from lizard_mj.three_link import figures as figs

                figs.fig5_snapshots(sim, ev, out.path("fig5_snapshots.png"), variant_name)
                figs.fig6_comparison(sim, ev, out.path("fig6_phases.png"))
                figs.torques(sim, ev, rigid, out.path("torques.png"))
                names = ["fig5_snapshots.png", "fig6_phases.png", "torques.png"]
            record["figures"] = names
            save_series(ev, out.path("series.npz"))
            out.write_json("theory.json", record)
            out.commit(last=["theory.json"])
    return record


def save_series(ev: Evaluation, path: Path) -> None:
    """Per-step time series of the measured period (``numpy.savez``)."""
    np.savez_compressed(path, t=ev.t, x=ev.x, **ev.series)


#: Columns of the variant summary table: key and format.
TABLE_KEYS = (
    ("variant", "{}"),
    ("waist_amplitude_deg", "{:.1f}"),
    ("waist_phase_rad", "{:+.3f}"),
    ("tail_amplitude_deg", "{:.1f}"),
    ("tail_phase_rad", "{:+.3f}"),
    ("cost", "{:.3e}"),
    ("cost_ratio_vs_rigid", "{:.2e}"),
    ("grm_peak_Nm", "{:.4f}"),
    ("s_shape", "{}"),
    ("phase_error_waist_T", "{:.3f}"),
    ("phase_error_tail_T", "{:.3f}"),
    ("converged", "{}"),
)


def format_table(records: list[dict]) -> str:
    """Markdown table of the key results, one row per variant."""
    head = "| " + " | ".join(k for k, _ in TABLE_KEYS) + " |"
    rule = "|" + "---|" * len(TABLE_KEYS)
    rows = []
    for r in records:
        cells = []
        for k, fmt in TABLE_KEYS:
            v = r.get(k)
            cells.append("n/a" if v is None else fmt.format(v))
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join([head, rule, *rows])


def run_variants(
    morphs: dict[str, Morphology],
    out: Path,
    cfg: TheoryConfig | None = None,
    *,
    grm_max: str | float = "min",
    evaluate_only: np.ndarray | None = None,
    starts: tuple = DEFAULT_STARTS,
    integrator: str = "RK4",
    timestep: float | None = None,
    nthread: int | None = None,
    check_integrators: bool = True,
    figures: bool = True,
    custom: bool = False,
    quiet: bool = False,
) -> list[dict]:
    """:func:`run_theory` for each morphology, with one progress bar (``lizard-mj theory``).

    Args:
        morphs: Variant name -> morphology; one variant writes into ``out``, several into
            ``out/NAME`` each, plus ``out/summary.json`` and ``out/summary.md``.
        out: Output folder (must exist).
        cfg: Gait settings (default: the paper's).
        grm_max: :func:`parse_grm_max` result.
        evaluate_only: Evaluate this undulation (rad) instead of optimising.
        starts: SLSQP starts.
        integrator: MuJoCo integrator (the paper's RK4 by default).
        timestep: Integration step (s); None keeps the model's.
        nthread: Threads of the batched rollouts (default: every core).
        check_integrators: Re-evaluate each optimum under every integrator.
        figures: Write the figures.
        custom: The morphologies are the user's (labelled "(custom)").
        quiet: No progress bar.

    Returns:
        The ``theory.json`` records, in the order of ``morphs``.
    """
    from tqdm import tqdm

    cfg = cfg or TheoryConfig()
    names = list(morphs)
    per_variant = (1 if evaluate_only is not None else len(starts)) + (
        len(INTEGRATORS) + 1 if check_integrators else 0
    )
    if grm_max == "min":  # the search for the smallest GRM, and one more start from its point
        per_variant += len(DEFAULT_STARTS) + (0 if evaluate_only is not None else 1)
    records = []
    with tqdm(
        total=len(names) * per_variant, desc="theory", unit="run", disable=quiet, file=sys.stderr
    ) as bar:
        for n in names:
            bar.set_postfix_str(f"variant {n}")
            folder = out / n if len(names) > 1 else out
            rec = run_theory(
                n + (" (custom)" if custom else ""),
                morphs[n],
                cfg,
                grm_max=grm_max,
                evaluate_only=evaluate_only,
                starts=starts,
                integrator=integrator,
                timestep=timestep,
                nthread=nthread,
                check_integrators=check_integrators,
                out_dir=folder,
                figures=figures,
                progress=bar.update,
            )
            if evaluate_only is not None:
                bar.update(1)
            records.append(rec)
    if len(names) > 1:
        with OutputSet(out) as files:
            files.write_text("summary.md", format_table(records) + "\n")
            files.write_json("summary.json", records)
            files.commit(last=["summary.json"])
    return records
