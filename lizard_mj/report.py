"""``lizard-mj reproduce``: every study of the paper, then ``report.md`` beside the paper.

:func:`reproduce` runs, into one folder: the three-link study (section 2, Figs 5-6), the
authors' preset on the 33-DOF model (Table 5, Fig 12), the torque-minimising search (Eq 21),
and the Fig 10 and Fig 13 sweeps; :func:`write_report` reads what they wrote and makes one
markdown report with every figure and one table (quantity, paper's model, real lizard, ours,
difference). Every number in it is read from the result files of this run.
"""

from __future__ import annotations

import json
import math
import re
import shutil
import sys
import time
from pathlib import Path

from lizard_mj import paper
from lizard_mj.biomech.gait import PERIOD_BOUNDS_S as PERIOD_BOUNDS
from lizard_mj.errors import LizardInputError
from lizard_mj.outputs import write_atomic
from lizard_mj.records import to_json, versions, writable_dir

QUICK = {
    "theory_variants": "a",
    "budget": 300,
    "fig10_amplitudes": (10.0, 40.0),
    "fig10_resolution": 8,
    "fig13_amplitudes": (2.0, 10.0, 20.0, 30.0, 40.0),
    "fig13_budget": 60,
}
FULL = {
    "theory_variants": "all",
    "budget": 3000,
    "fig10_amplitudes": (10.0, 20.0, 30.0, 40.0),
    "fig10_resolution": 40,
    "fig13_amplitudes": tuple(float(a) for a in range(2, 41, 2)),
    # 400, not the sweep's default 200: with the period free, 200 evaluations a search leave
    # the two passes' stride trends apart (Spearman rho +0.71 up, +0.41 down); at 400 they
    # agree (+0.86, +0.90) and the kept points rise steadily (fig13_summary.json, pass_gain).
    "fig13_budget": 400,
}
#: The real lizard's stride duration (s), Table 5 (80 +- 3 ms): the held period of one search.
REAL_PERIOD_S = 0.080

#: Fig 10's time step (s): T/1500; fig10_summary.json (timestep_check) gives its cost bias
#: against 1e-5 s.
FIG10_TIMESTEP = 2e-5


def reproduce(
    out: Path,
    *,
    quick: bool = False,
    resume: bool = False,
    seed: int = 1,
    backend: str = "threads",
    workers: int | None = None,
    address: str | None = None,
    quiet: bool = False,
    mode: dict | None = None,
    crosscheck: Path | None = None,
) -> Path:
    """Run every study into ``out`` and write ``out/report.md``; returns its path.

    ``mode`` overrides entries of :data:`QUICK` / :data:`FULL` (grid sizes, budgets).
    ``crosscheck``: a ``crosscheck.json`` of ``lizard-mj crosscheck`` (it needs GNU Octave and
    the authors' code, so it is not run here); it is copied to ``out/crosscheck/`` and its
    table goes into the report.
    """
    from lizard_mj.biomech import gait, study, sweeps
    from lizard_mj.biomech.model import morphology
    from lizard_mj.biomech.optimize import SpeedHold
    from lizard_mj.biomech.parallel import EvalSpec, Evaluator
    from lizard_mj.biomech.search import run_optimize
    from lizard_mj.three_link import model as three_link_model
    from lizard_mj.three_link import study as three_link_study

    out = writable_dir(Path(out))
    mode = {**(QUICK if quick else FULL), **(mode or {})}
    if crosscheck is not None:
        cc = read_crosscheck(Path(crosscheck))
        (out / "crosscheck").mkdir(exist_ok=True)
        write_atomic(out / "crosscheck" / "crosscheck.json", to_json(cc))
    tag = "-quick" if quick else ""
    timings: dict[str, float] = {}
    command = ["lizard-mj", *sys.argv[1:]]

    def say(msg: str) -> None:
        if not quiet:
            print(msg, flush=True)

    t = time.perf_counter()
    say("[1/8] three-link study (section 2)")
    names = (
        list(three_link_model.VARIANTS)
        if mode["theory_variants"] == "all"
        else [mode["theory_variants"]]
    )
    three_link_study.run_variants(
        {n: three_link_model.variant(n) for n in names},
        out / "theory" / ("a" if quick else ""),
        quiet=True,
    )
    timings["theory"] = time.perf_counter() - t

    t = time.perf_counter()
    say("[2/8] authors' preset on the 33-DOF model (Table 5, Fig 12)")
    study.run_gait(
        gait.preset("authors"),
        preset="authors",
        morph=morphology("paper"),
        cfg=gait.GaitConfig(),
        out_dir=out / "gait",
        command=command,
    )
    timings["gait"] = time.perf_counter() - t

    t = time.perf_counter()
    say(f"[3/8] CMA-ES search for the Eq 21 optimum (budget {mode['budget']}) + SLSQP polish")
    hold = SpeedHold()
    run_optimize(
        out / "optimize",
        spec=EvalSpec(),
        backend=backend,
        workers=workers,
        address=address,
        budget=mode["budget"],
        seed=seed,
        sigma0=0.15,
        start="authors",
        restarts=2,
        polish=True,
        hold=hold,
        quiet=quiet,
        command=command,
    )
    timings["optimize"] = time.perf_counter() - t

    t = time.perf_counter()
    say(
        f"[4/8] the same search with the stride period free, and held at the real lizard's "
        f"{1e3 * REAL_PERIOD_S:g} ms (budget {mode['budget']} each)"
    )
    for folder, kw in (
        ("optimize-free-period", {"free_period": True}),
        ("optimize-80ms", {"period": REAL_PERIOD_S}),
    ):
        run_optimize(
            out / folder,
            spec=EvalSpec(),
            backend=backend,
            workers=workers,
            address=address,
            budget=mode["budget"],
            seed=seed,
            sigma0=0.15,
            start="authors",
            restarts=2,
            polish=False,
            hold=hold,
            quiet=quiet,
            command=command,
            **kw,
        )
    timings["optimize_period"] = time.perf_counter() - t

    for name in ("fig10", "fig13"):
        folder = out / f"{name}{tag}"
        if folder.exists() and not resume:
            shutil.rmtree(folder)  # reproduce owns these folders; --resume keeps them
    t = time.perf_counter()
    n10 = len(mode["fig10_amplitudes"]) ** 2 * mode["fig10_resolution"] ** 2
    say(f"[5/8] Fig 10 sweep ({n10} gaits)")
    with Evaluator(EvalSpec(timestep=FIG10_TIMESTEP), backend, workers, address) as ev:
        sweeps.run_fig10(
            out / f"fig10{tag}",
            ev,
            legs=gait.preset("authors"),
            amplitudes_deg=mode["fig10_amplitudes"],
            resolution=mode["fig10_resolution"],
            resume=resume,
            progress=not quiet,
            command=command,
        )
    timings["fig10"] = time.perf_counter() - t

    t = time.perf_counter()
    say(
        f"[6/8] Fig 13 sweep ({len(mode['fig13_amplitudes'])} amplitudes, legs and stride "
        "period re-optimised, up and back down)"
    )
    with Evaluator(EvalSpec(), backend, workers, address) as ev:
        s13 = sweeps.run_fig13(
            out / f"fig13{tag}",
            ev,
            start=gait.preset("authors"),
            amplitudes_deg=mode["fig13_amplitudes"],
            budget=mode["fig13_budget"],
            seed=seed,
            hold=hold,
            resume=resume,
            progress=not quiet,
            command=command,
        )
    timings["fig13"] = time.perf_counter() - t

    t = time.perf_counter()
    top = max((r for r in s13["rows"] if r["ok"]), key=lambda r: r["amplitude_deg"])
    say(f"[7/8] Table 5: the Fig 13 optimum at {top['amplitude_deg']:g} deg in full")
    params = gait.GaitParams.from_mapping({n: top[n] for n in gait.FREE_PERIOD_NAMES})
    study.run_gait(
        params,
        preset=None,
        morph=morphology("paper"),
        cfg=gait.GaitConfig(),
        out_dir=out / f"table5{tag}",
        command=command,
    )
    timings["table5"] = time.perf_counter() - t

    t = time.perf_counter()
    say("[8/8] dm_control undulate task: the optimum's body sines as the policy")
    from lizard_mj.envs.policies import undulation_table

    (out / "envs").mkdir(exist_ok=True)
    table = {**undulation_table(seed), "versions": versions(), "command": command}
    write_atomic(out / "envs" / "undulate.json", to_json(table))
    timings["envs"] = time.perf_counter() - t
    return write_report(out, quick=quick, timings=timings, command=command, backend=backend)


def _fmt(v, spec: str = ".3g") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    if isinstance(v, str):
        return v
    return format(v, spec)


def _diff(ours, theirs, pct: bool = False) -> str:
    if ours is None or theirs is None:
        return "n/a"
    d = ours - theirs
    rel = f" ({100 * d / theirs:+.0f} %)" if theirs else ""
    return f"{d:+.3g}{rel if not pct else ''}"


def _step_line(c: dict) -> str:
    if not c:
        return ""
    return (
        f"Re-run at {c['reference_timestep_s']:g} s, {c['points']} grid points spread over "
        f"the sweep differ by {100 * c['rel_diff_mean']:+.2f} % on average "
        f"({100 * c['rel_diff_min']:+.1f} .. {100 * c['rel_diff_max']:+.1f} %), rank "
        f"correlation {c['spearman']:.4f}."
    )


def write_report(
    out: Path,
    *,
    quick: bool,
    timings: dict | None = None,
    command: list[str] | None = None,
    backend: str = "threads",
) -> Path:
    """Read the results in ``out`` and write ``out/report.md``."""
    from lizard_mj.store import read_table

    TABLE5, FIG13_PAPER = paper.TABLE5, paper.FIG13_PAPER
    FIG12_MODEL_MM, FIG12_REAL_MM = paper.FIG12_MODEL_MM, paper.FIG12_REAL_MM

    tag = "-quick" if quick else ""
    th = json.loads((out / "theory" / "a" / "theory.json").read_text())
    ga = json.loads((out / "gait" / "gait.json").read_text())
    op = json.loads((out / "optimize" / "optimum.json").read_text())
    f10, _ = read_table(out / f"fig10{tag}" / "fig10.parquet")
    f13, _ = read_table(out / f"fig13{tag}" / "fig13.parquet")
    s10 = json.loads((out / f"fig10{tag}" / "fig10_summary.json").read_text())

    rows: list[tuple[str, str, str, str, str]] = []
    # Three-link model (Fig 6): phase differences to the real lizard, in periods.
    for joint, stated in paper.FIG6_PHASE_ERROR_T.items():
        ours = th.get(f"phase_error_{joint}_T")
        shown = _fmt(ours) if ours is not None else "n/a (no reference data found)"
        rows.append(
            (
                f"3-link (a): {joint} phase vs real lizard (periods T)",
                _fmt(stated),
                "0 (reference)",
                shown,
                _diff(ours, stated),
            )
        )
    rows.append(
        ("3-link (a): S-shaped undulation", "yes", "yes", "yes" if th.get("s_shape") else "no", "")
    )
    # Table 5 on the authors' preset.
    for key, label, unit, theirs, real, sd in TABLE5:
        scale = 100.0 if key == "duty_factor" else 1.0
        ours = ga[key] * scale
        rows.append(
            (
                f"Table 5, authors' preset: {label} ({unit})",
                _fmt(theirs, "g"),
                f"{real:g} ± {sd:g}",
                _fmt(ours, ".1f"),
                _diff(ours, theirs),
            )
        )
    for ax in "xyz":
        ours = ga["tiptoe_extent_mm"][ax]
        rows.append(
            (
                f"Fig 12 tiptoe extent {ax} (mm)",
                _fmt(FIG12_MODEL_MM[ax]),
                _fmt(FIG12_REAL_MM[ax]),
                _fmt(ours, ".1f"),
                _diff(ours, FIG12_MODEL_MM[ax]),
            )
        )
    # The optimum.
    rows.append(
        (
            "Eq 21 cost, authors' preset (N² m²)",
            "not given",
            "n/a",
            _fmt(op["authors_cost_eq21"], ".4g"),
            "",
        )
    )
    rows.append(
        (
            "Eq 21 cost, our CMA-ES optimum (N² m²)",
            "not given",
            "n/a",
            _fmt(op["cost_eq21"], ".4g"),
            f"× {op['cost_ratio_vs_authors']:.3f} of the authors' preset",
        )
    )
    full = op["optimum_full_run"]
    rows.append(
        (
            "optimum: speed (m/s)",
            "4.0",
            "4.0 ± 0.1",
            _fmt(full["speed_m_s"], ".3f"),
            _diff(full["speed_m_s"], 4.0),
        )
    )
    for key, label, unit, theirs, real, sd in TABLE5[1:]:
        scale = 100.0 if key == "duty_factor" else 1.0
        ours = full[key] * scale
        rows.append(
            (
                f"optimum: {label} ({unit})",
                _fmt(theirs, "g"),
                f"{real:g} ± {sd:g}",
                _fmt(ours, ".1f"),
                _diff(ours, theirs),
            )
        )
    # Fig 13 end points (each amplitude's better pass) and the trends.
    from lizard_mj.biomech.sweeps import best_per_amplitude, fig13_trend

    f13 = [r for r in best_per_amplitude(f13) if r["ok"]]
    trend = fig13_trend(f13)
    lo, hi = f13[0], f13[-1]
    for key, label in (
        ("stride_length_mm", "stride length (mm)"),
        ("stride_duration_ms", "stride duration (ms)"),
        ("stride_frequency_hz", "stride frequency (Hz)"),
        ("duty_factor", "duty factor (%)"),
    ):
        scale = 100.0 if key == "duty_factor" else 1.0
        p_lo, p_hi = (v * scale for v in FIG13_PAPER[key])
        o_lo, o_hi = lo[key] * scale, hi[key] * scale
        rows.append(
            (
                f"Fig 13: {label} at {lo['amplitude_deg']:g}° → {hi['amplitude_deg']:g}°",
                f"{p_lo:g} → {p_hi:g}",
                "n/a",
                f"{o_lo:.1f} → {o_hi:.1f}",
                f"{o_lo - p_lo:+.1f} / {o_hi - p_hi:+.1f}",
            )
        )
    for key, label, sign in (
        ("stride_length_mm", "stride length", "+1"),
        ("stride_duration_ms", "stride duration", "+1"),
        ("stride_frequency_hz", "stride frequency", "-1"),
    ):
        rows.append(
            (
                f"Fig 13: Spearman ρ of {label} with amplitude",
                f"{sign} (monotone: {'falls' if sign == '-1' else 'rises'})",
                "n/a",
                _fmt(trend[key]["rho"], "+.2f"),
                "",
            )
        )
    # Fig 10: waist vs tail amplitude effect.
    panels = s10["panels"]
    waist_amps = sorted({p["waist_amplitude_deg"] for p in panels})
    tail_amps = sorted({p["tail_amplitude_deg"] for p in panels})

    def mean_over(key: str, val: float) -> float:
        vs = [p["mean_cost_eq21"] for p in panels if p[key] == val]
        return sum(vs) / len(vs)

    w_range = max(mean_over("waist_amplitude_deg", a) for a in waist_amps) - min(
        mean_over("waist_amplitude_deg", a) for a in waist_amps
    )
    t_range = max(mean_over("tail_amplitude_deg", a) for a in tail_amps) - min(
        mean_over("tail_amplitude_deg", a) for a in tail_amps
    )
    ratio = w_range / t_range if t_range > 0 else math.inf
    rows.append(
        (
            "Fig 10: cost change with waist amplitude / with tail amplitude (panel means)",
            "> 1 (waist dominates)",
            "n/a",
            _fmt(ratio, ".2f"),
            "agrees" if ratio > 1 else "disagrees",
        )
    )
    top = max(panels, key=lambda p: (p["waist_amplitude_deg"], p["tail_amplitude_deg"]))
    spread = top["waist_phase_spread"] / top["tail_phase_spread"]
    rows.append(
        (
            f"Fig 10: cost spread over waist phase / over tail phase "
            f"({top['waist_amplitude_deg']:g}°/{top['tail_amplitude_deg']:g}° panel)",
            "> 1 (waist dominates)",
            "n/a",
            _fmt(spread, ".2f"),
            "agrees" if spread > 1 else "disagrees",
        )
    )

    table = [
        "| quantity | paper's model | real lizard | ours | difference (ours − paper) |",
        "|---|---|---|---|---|",
    ]
    table += [f"| {a} | {b} | {c} | {d} | {e} |" for a, b, c, d, e in rows]
    v, T_ms = paper.RUN_SPEED, paper.GAIT_PERIOD * 1e3
    t5 = {row[0]: row[3] for row in TABLE5}
    L_lo, L_hi = FIG13_PAPER["stride_length_mm"]

    figs = [
        ("Fig 5: three-link optimum, snapshots (variant a)", "theory/a/fig5_snapshots.png"),
        ("Fig 6: waist and tail phase vs the real lizard", "theory/a/fig6_phases.png"),
        ("Fig 12: tiptoe trajectory, authors' preset", "gait/fig12_tiptoe.png"),
        ("Joint torques, authors' preset", "gait/torques.png"),
        ("CMA-ES convergence (Eq 21 + speed penalty)", "optimize/convergence.png"),
        ("Fig 12 at our Eq 21 optimum", "optimize/gait/fig12_tiptoe.png"),
        ("Joint torques at our Eq 21 optimum", "optimize/gait/torques.png"),
        ("Where the yaw goes, authors' preset", "gait/yaw_budget.png"),
        ("Where the yaw goes, our Eq 21 optimum", "optimize/gait/yaw_budget.png"),
        ("Fig 10: cost maps over waist and tail motion", f"fig10{tag}/fig10.png"),
        (
            "Fig 13: locomotion vs undulation amplitude (stride period free)",
            f"fig13{tag}/fig13.png",
        ),
        ("CMA-ES convergence with the stride period free", "optimize-free-period/convergence.png"),
    ]
    pol = op.get("polish")
    pol_line = "not run"
    if pol:
        pol_line = (
            f"{'helped' if pol['improved'] else 'did not help'}: f "
            f"{pol['before_f']:.5g} → {pol['after_f']:.5g} "
            f"({100 * pol['relative_change']:+.2f} %, "
            f"{pol['evaluations']} evaluations)"
        )
    n_fail = s10["failed"]
    lines = [
        "# lizard-mj: Kim et al. 2020 reproduced",
        "",
        f"Mode: {'quick (coarse grids, small budgets)' if quick else 'full'}. "
        f"Made by `{' '.join(command or ['lizard-mj reproduce'])}`; every number below is read "
        "from the result files beside this report.",
        "",
        "## Ours beside the paper",
        "",
        *table,
        "",
        "## Notes on the differences",
        "",
        f"- **Speed and stride duration.** The period is T = {T_ms:g} ms (section 4) and the "
        f"stance is no-slip, so the speed is the stride over T: the authors' preset sweeps "
        f"{ga['stride_length_mm']:.1f} mm, hence {ga['speed_m_s']:.2f} m/s, not {v:g}. The "
        f"paper's Table 5 duration ({t5['stride_duration_ms']:g} ms) and Fig 13 durations "
        f"equal stride length / {v:g} m/s ({L_hi:g} / {v:g} = {L_hi / v:.1f}, {L_lo:g} / {v:g} "
        f"= {L_lo / v:.1f}), not a simulated touch-down interval.",
        f"- **Eq 21 optimum.** CMA-ES ({op['cmaes_evaluations']} evaluations, seed "
        f"{op['seed']}, start: {op['start']}) reaches {op['cost_eq21']:.4g} N² m² at "
        f"{op['speed_m_s']:.3f} m/s against the authors' preset's "
        f"{op['authors_cost_eq21']:.4g} at {op['authors_speed_m_s']:.3f} m/s (same model, same "
        "code). Their optimum was found in their own model (kinematic stance, backward "
        "differences, 1,000 steps a period); it is not a minimum of this one. SLSQP polish: "
        f"{pol_line}.",
        f"- **Fig 10 time step.** The Fig 10 grid runs at {FIG10_TIMESTEP:g} s (T/1500; the "
        f"paper used T/1000). {_step_line(s10.get('timestep_check') or {})} "
        f"{n_fail} of {len(f10)} grid points cannot be run (a joint cannot follow its plan, "
        "or a leg posture cannot land) and are grey.",
        "",
        *_three_link_section(out, th),
        *_gait_section(ga, _read_json(out / "optimize" / "gait" / "gait.json")),
        *_fig13_section(out, tag, ga, f13, trend),
        *_crosscheck_section(out),
        *_envs_section(out),
        "## Figures",
        "",
    ]
    for title, rel in figs:
        if (out / rel).exists():
            lines += [f"### {title}", "", f"![{title}]({rel})", ""]
    lines += ["## How it was made", ""]
    if timings:
        steps = ", ".join(f"{k} {v:.0f}" for k, v in timings.items())
        lines.append(f"Wall time per step (s): {steps} (backend {backend}).")
        lines.append("")
    lines.append("Versions: " + ", ".join(f"{k} {v}" for k, v in versions().items()) + ".")
    lines.append("")
    path = out / "report.md"
    write_atomic(path, "\n".join(lines))
    return path


def _three_link_section(out: Path, th: dict) -> list[str]:
    """The three-link study: every variant, and how its phases compare with Fig 6."""
    from lizard_mj.three_link.study import format_table

    summary = out / "theory" / "summary.json"
    records = json.loads(summary.read_text()) if summary.is_file() else [th]
    a1 = th.get("appendix_a1_check") or {}
    lines = [
        "## The three-link model (section 2)",
        "",
        format_table(records),
        "",
        f"- **S-shape.** For variant (a) the torque-minimising undulation is "
        f"{'an S' if th['s_shape'] else 'not an S'} ({100 * th['s_shape_fraction']:.0f} % of "
        f"the period): waist {th['waist_amplitude_deg']:.1f}° at {th['waist_phase_rad']:+.3f} "
        f"rad and tail {th['tail_amplitude_deg']:.1f}° at {th['tail_phase_rad']:+.3f} rad from "
        f"the pelvis sine. It costs {th['cost_ratio_vs_rigid']:.2g} of the unbent body's "
        f"squared torque, and the peak ground reaction moment falls from "
        f"{th['grm_peak_rigid_Nm']:.3g} to {th['grm_peak_Nm']:.3g} N m (GRM bound "
        f"{'active' if th.get('grm_bound_active') else 'not active'}).",
    ]
    if th.get("reference_available"):
        tw = th.get("tail_minus_waist_phase_T") or {}
        stated = paper.FIG6_PHASE_ERROR_T
        lines.append(
            f"- **Phases against Fig 6.** Ours are {th['phase_error_waist_T']:.3f} T (waist) "
            f"and {th['phase_error_tail_T']:.3f} T (tail) from the real lizard; the paper "
            f"states {stated['waist']:g} T and {stated['tail']:g} T for its model, and the "
            "digitised curves of its model "
            f"give {th['paper_model_phase_error_waist_T']:.4f} T and "
            f"{th['paper_model_phase_error_tail_T']:.3f} T read at the pelvis sine's origin, so "
            f"the data are read as the paper meant them. The tail-minus-waist phase, which "
            f"needs no common origin, is {tw.get('ours', float('nan')):+.3f} T for us, "
            f"{tw.get('real_lizard', float('nan')):+.3f} T for the real lizard and "
            f"{tw.get('paper_model', float('nan')):+.3f} T for the paper's model. Our optimum "
            "is the inertial counter-rotation of two links hinged to a yawing pelvis, close to "
            "anti-phase; the paper's waist phase would need forcing or dissipation that the "
            "paper does not describe."
        )
    else:
        lines.append("- **Phases against Fig 6:** not compared (no reference data found).")
    if a1:
        r, u = a1.get("at_result", {}), a1.get("at_unbent_body", {})
        nan = float("nan")
        grm_abs = r.get("grm", nan) * th["grm_peak_Nm"]
        lines.append(
            "- **The paper's own equations** (appendix A1, Eqs 22-36, solved without MuJoCo on "
            f"MuJoCo's trajectory) give the same torques and GRM to "
            f"{100 * max(u.values(), default=nan):.2f} % of the peak for the unbent body; at "
            f"the optimum the waist and tail torques to {100 * r.get('waist_torque', nan):.2f}"
            f" and {100 * r.get('tail_torque', nan):.2f} %, and the GRM, held near zero by "
            f"the bound (peak {th['grm_peak_Nm']:.2g} N m), to "
            f"{100 * r.get('grm', nan):.0f} % of that peak: {grm_abs:.1g} N m, "
            f"{100 * grm_abs / th['grm_peak_rigid_Nm']:.2f} % of the unbent body's peak."
        )
    return [*lines, ""]


def read_crosscheck(path: Path) -> dict:
    """A ``crosscheck.json`` of ``lizard-mj crosscheck``; one clear error if it is not one."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise LizardInputError(f"cross-check file not found: {path}") from None
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise LizardInputError(
            f"cannot read cross-check file {path}: {str(e).splitlines()[0][:80]}"
        ) from None
    if not (isinstance(doc, dict) and isinstance(doc.get("gaits"), list) and doc["gaits"]):
        raise LizardInputError(f"{path} is not a crosscheck.json of lizard-mj crosscheck")
    return doc


def _crosscheck_section(out: Path) -> list[str]:
    """The authors' code beside ours, from ``out/crosscheck/crosscheck.json`` if it is there."""
    path = out / "crosscheck" / "crosscheck.json"
    if not path.is_file():
        return []
    doc = json.loads(path.read_text(encoding="utf-8"))
    rows = [
        "| gait | stride, their code (mm) | our sliding-pin reference | our no-slip "
        "kinematic | our forward model | their toe slide (mm) | leg inertia diff: box / "
        "their femur axis | rank of their stance (I - P) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in doc["gaits"]:
        m = r["metrics"]["stride_length_mm"]
        fem = (r.get("inertia_box_their_femur_axis") or {}).get("A_max_scaled_diff")
        rank = ((r["torques_box"].get("stance_worst") or {}).get("projection") or {}).get(
            "rank_tol_1e-9"
        )
        rows.append(
            f"| {r['gait']} | {m['authors_code']:.2f} | "
            f"{_fmt(m.get('our_sliding_pin_reference'), '.2f')} | "
            f"{m['our_no_slip_reference']:.2f} | {m['our_forward_model']:.2f} | "
            f"{r['toe_slide']['authors_code']['max_mm']:.2f} | "
            f"{r['inertia_box']['A_max_scaled_diff']:.2f} / {_fmt(fem, '.2f')} | "
            f"{_fmt(rank)} of 33 |"
        )
    return [
        "## The authors' code beside ours (`lizard-mj crosscheck`)",
        "",
        f"Their RunLizard.m under GNU Octave (snapshot {doc.get('authors_commit') or 'n/a'}), "
        "the authors' code morphology, last of four periods; the details are in the "
        "cross-check's own `crosscheck.md`.",
        "",
        *rows,
        "",
    ]


def _yaw_line(ga: dict, og: dict | None) -> str:
    """Where the yaw goes (``yaw_budget`` of gait.json), the authors' preset and our optimum."""
    parts = []
    for name, rec in (("the authors' preset", ga), ("our optimum", og)):
        yb = (rec or {}).get("yaw_budget")
        if not yb:
            continue
        amp = yb["L_z_amplitude_kg_m2_s"]
        segs = {k: v for k, v in amp.items() if k != "total"}
        top = max(segs, key=segs.get)
        parts.append(
            f"{name} keeps {100 * yb['total_over_sum']:.0f} % of its segments' summed "
            f"amplitude (the {top.replace('_', ' ')} the largest, "
            f"{1e3 * segs[top]:.2g} g m^2/s; closure {yb['closure_max_rel_err']:.0g})"
        )
    if not parts:
        return ""
    return (
        "- **Where the yaw goes** (beyond the paper; `yaw_budget` in gait.json and "
        "`yaw_budget.png`): each segment's angular momentum about the vertical through the "
        "centre of mass, and how much of it survives in the whole animal's: "
        + "; ".join(parts)
        + ". Where the segments cancel, the ground has less to supply."
    )


def _fig13_section(out: Path, tag: str, ga: dict, f13: list[dict], trend: dict) -> list[str]:
    """Fig 13 with the period free: the answer, what bounds it, and Table 5 at 40 deg."""
    from lizard_mj.biomech.study import within_2sd

    L, D, F = (trend[k] for k in ("stride_length_mm", "stride_duration_ms", "stride_frequency_hz"))
    P, C, duty, fl = (trend[k] for k in ("period_s", "cost_eq21", "duty_factor", "flight_share"))
    lo_b, hi_b = (1e3 * v for v in PERIOD_BOUNDS)
    amp0, amp1 = trend["amplitude_deg"]
    rises = L["rho"] > 0.5 and L["last"] > L["first"]
    if rises and L["rho"] > 0.9:
        verdict = "Yes: it lengthens with the amplitude, as the paper's Fig 13 has it"
    elif rises:
        verdict = (
            f"Weakly: it tends to lengthen with the amplitude (Spearman ρ "
            f"{L['rho']:+.2f}, p = {L['p']:.2g}), but not steadily as the paper's "
            "Fig 13 does"
        )
    else:
        verdict = "No: it does not lengthen with the amplitude as the paper's Fig 13 does"
    real = {k: (m, sd) for k, _, _, _, m, sd in paper.TABLE5}

    def near_real(key: str) -> int:
        return sum(within_2sd(r[key], *real[key]) for r in f13)

    real_line = (
        f" Against the real lizard (Table 5) the stride length is within 2 SD of "
        f"{real['stride_length_mm'][0]:g} ± {real['stride_length_mm'][1]:g} mm at "
        f"{near_real('stride_length_mm')} of {len(f13)} amplitudes and the duration "
        f"within 2 SD of {real['stride_duration_ms'][0]:g} ± "
        f"{real['stride_duration_ms'][1]:g} ms at {near_real('stride_duration_ms')}, "
        f"against the paper's model's {L['paper'][1]:g} mm and {D['paper'][1]:g} ms "
        "at 40°."
    )
    at_bound = [
        r["amplitude_deg"]
        for r in f13
        if r["period_s"] >= PERIOD_BOUNDS[1] * 0.999 or r["period_s"] <= PERIOD_BOUNDS[0] * 1.001
    ]
    peak = max(f13, key=lambda r: r["stride_length_mm"])
    cheap = min(f13, key=lambda r: r["cost_eq21"])
    fr = _read_json(out / f"fig13{tag}" / "fig13_summary.json") or {}
    gain = fr.get("pass_gain") or {}
    on = {k: v for k, v in (fr.get("on_bound") or {}).items() if v}
    bound_line = (
        "No searched parameter sits on a bound of its box at any amplitude."
        if not on
        else "On a bound of the search box: "
        + "; ".join(f"`{k}` at {len(v)} of {len(f13)} amplitudes" for k, v in on.items())
        + (
            " (the hip y amplitude's bound is ±90°: the leg's fore-aft swing, and "
            "with it the stride a period can cover at the held speed, is at its "
            "reach)"
            if "hip_y_amplitude" in on
            else ""
        )
        + "."
    )
    lines = [
        "## Fig 13 with the stride period free (section 4)",
        "",
        "At a held speed the stride length, duration and frequency can move only if the "
        "period moves (the paper's points keep duration = stride / 4 m/s at every amplitude), "
        "so the period is searched with the five leg parameters at every amplitude "
        f"(`lizard-mj sweep fig13`, bounds {lo_b:g}-{hi_b:g} ms, 3000 steps a period), up "
        f"the amplitudes and back down, each amplitude keeping its better search "
        f"({gain.get('pass2_better', 'n/a')} of {gain.get('amplitudes', 'n/a')} amplitudes "
        "improved on the way down; the stride's Spearman ρ with amplitude is "
        + " and ".join(
            f"{v:+.2f} in pass {k} alone"
            for k, v in (gain.get("stride_length_rho_by_pass") or {}).items()
        )
        + ").",
        "",
        f"**Does the torque-minimising stride lengthen with body undulation at a held "
        f"4 m/s?** {verdict}. From {amp0:g}° to {amp1:g}° the stride goes "
        f"{L['first']:.1f} → {L['last']:.1f} mm (Spearman ρ {L['rho']:+.2f}; paper "
        f"{L['paper'][0]:g} → {L['paper'][1]:g} mm), the duration {D['first']:.1f} → "
        f"{D['last']:.1f} ms (ρ {D['rho']:+.2f}; paper {D['paper'][0]:g} → {D['paper'][1]:g}) "
        f"and the frequency {F['first']:.1f} → {F['last']:.1f} Hz (ρ {F['rho']:+.2f}; paper "
        f"{F['paper'][0]:g} → {F['paper'][1]:g}). The longest stride is "
        f"{peak['stride_length_mm']:.0f} mm at {peak['amplitude_deg']:g}°; the period spans "
        f"{1e3 * P['min']:.1f}-{1e3 * P['max']:.1f} ms"
        + (
            f" and sits on its bound at {', '.join(f'{a:g}°' for a in at_bound)}"
            if at_bound
            else ", inside its bounds at every amplitude"
        )
        + "."
        + real_line,
        "",
        f"- **What sets it.** Eq 21 falls steeply with the period (inertial torques scale as "
        f"1/T²; the authors' gait costs {ga['cost_eq21']:.3g} N² m² at 30 ms), so "
        + (
            f"every amplitude takes a period longer than 30 ms ({1e3 * P['min']:.1f} ms at "
            f"least) and reaches the held speed with a longer stride than 120 mm. "
            if P["min"] > paper.GAIT_PERIOD
            else "the period moves with the legs. "
        )
        + f"The cost is lowest at {cheap['amplitude_deg']:g}° "
        f"({cheap['cost_eq21']:.3g} N² m²) and spans {C['min']:.3g}-{C['max']:.3g} over the "
        f"sweep (ρ with amplitude {C['rho']:+.2f}). {bound_line}",
        f"- **Duty factor** is counted as one hind foot's stance share of its stride: "
        f"{100 * duty['first']:.1f} → {100 * duty['last']:.1f} % (ρ {duty['rho']:+.2f}); "
        f"both feet are up {100 * fl['first']:.1f} → {100 * fl['last']:.1f} % of the "
        f"period. On our model the authors' published gait keeps each hind foot down "
        f"{100 * ga['duty_factor']:.1f} % of the period and both feet up "
        f"{100 * ga.get('flight_share', float('nan')):.1f} %: the paper's flat 25.7 % is "
        "the second share, not a duty factor.",
        "",
        *_table5_section(out, tag),
    ]
    return [*lines, ""]


def _table5_section(out: Path, tag: str) -> list[str]:
    """Table 5: ours (three optima) beside the paper's model and the real lizard."""
    cols = []
    top = _read_json(out / f"table5{tag}" / "gait.json")
    if top:
        cols.append(
            (
                f"ours: Fig 13 at {math.degrees(top['params']['waist_amplitude']):.0f}°, "
                "period free",
                top["table5"],
            )
        )
    for folder, label in (
        ("optimize-free-period", "ours: all ten free"),
        ("optimize-80ms", "ours: T held at 80 ms"),
        ("optimize", "ours: T held at 30 ms"),
    ):
        op = _read_json(out / folder / "optimum.json")
        if op and op.get("table5"):
            cols.append((label, op["table5"]))
    if not cols:
        return []
    head = "| quantity | " + " | ".join(c[0] for c in cols) + " | paper's model | real lizard |"
    lines = [
        "### Table 5 against the real lizard",
        "",
        "Each of ours is the Eq 21 optimum at 4 m/s (in bold: within 2 SD of the real "
        "lizard). The duty factor is one hind foot's stance share.",
        "",
        head,
        "|" + "---|" * (len(cols) + 3),
    ]
    for i, row in enumerate(cols[0][1]):
        cells = []
        for _, t5 in cols:
            r = t5[i]
            v = f"{r['ours']:.1f}"
            cells.append(f"**{v}**" if r.get("within_2sd") else v)
        lines.append(
            f"| {row['quantity']} ({row['unit']}) | "
            + " | ".join(cells)
            + f" | {row['paper_model']:g} | {row['real_mean']:g} ± {row['real_sd']:g} |"
        )
    lines.append(
        "| rows within 2 SD | "
        + " | ".join(str(sum(bool(r.get("within_2sd")) for r in t5)) for _, t5 in cols)
        + f" | {_paper_within(cols[0][1])} | |"
    )
    return [*lines, ""]


def _paper_within(t5: list[dict]) -> int:
    from lizard_mj.biomech.study import within_2sd

    return sum(within_2sd(r["paper_model"], r["real_mean"], r["real_sd"]) for r in t5)


def _gait_section(ga: dict, og: dict | None = None) -> list[str]:
    """The authors' preset on the 33-DOF model: the physics checks behind Table 5."""
    per = ga.get("cost_per_joint") or {}
    waist = per.get("waist", float("nan"))
    cfg = ga.get("config") or {}
    legs = ga["cost_eq21"] - waist - per.get("tail", float("nan"))
    return [
        "## The 33-DOF model on the authors' preset (sections 3-4)",
        "",
        f"Stance: {cfg.get('stance', 'n/a')}, yaw held {cfg.get('yaw_hold', 'n/a')}, "
        f"integrator {cfg.get('integrator', 'n/a')}. "
        f"Eq 21 cost {ga['cost_eq21']:.4g} N² m², the waist {waist:.3g} of it "
        f"({100 * waist / ga['cost_eq21']:.0f} %), the legs {legs:.3g}; periodic to "
        f"{ga['periodicity_rel']:.1g} between the last two periods. The GRM through the stance "
        f"foot peaks at {_fmt(ga.get('grm_foot_peak_Nm'))} N m and the head servo's share of "
        f"it in stance is {_fmt(ga.get('grm_head_share_stance'), '.1g')}; in flight the head "
        f"servo holds the prescribed yaw with up to {_fmt(ga.get('grm_head_peak_flight_Nm'))} "
        f"N m. The yaw balance about the centre of mass closes to "
        f"{_fmt(ga.get('yaw_balance_max_rel_err'), '.1g')} of its peak; the stance foot turns "
        f"by {_fmt(ga.get('foot_turn_rad_max'), '.1g')} rad at most. Peak toe force "
        f"{ga['grf_peak_N']:.3g} N; toe slip {ga['toe_slip_mm_max']:.4f} mm; tracking "
        f"{ga['tracking_rms_deg']:.2f}° rms; forward and inverse dynamics agree to "
        f"{ga['fwd_inv_max_rel_err']:.1e} of the peak torque; MuJoCo warnings: "
        f"{ga['mujoco_warnings'] or 'none'}. The authors' kinematic stance on the same plan "
        f"sweeps {ga['kinematic_stride_length_mm']:.1f} mm (ours "
        f"{ga['stride_length_mm']:.1f} mm: compliant servos let the body run ahead of the "
        "plan; stiffer ones converge to the kinematic stride).",
        "",
        *([line, ""] if (line := _yaw_line(ga, og)) else []),
    ]


def _read_json(path: Path) -> dict | None:
    """A JSON result file, or None where it is absent."""
    return json.loads(path.read_text(encoding="utf-8")) if path.is_file() else None


def _envs_section(out: Path) -> list[str]:
    """The dm_control undulate task with three body motions on the optimum's legs."""
    path = out / "envs" / "undulate.json"
    if not path.is_file():
        return []
    t = json.loads(path.read_text())
    rows = [
        "| waist and tail policy | return | speed (m/s) | mean Σ τ² after the first "
        "stride (N² m²) |",
        "|---|---|---|---|",
    ]
    for name, r in t["rows"].items():
        rows.append(
            f"| {name} | {r['return']:.1f} | {r['speed_m_s']:.3f} | {r['mean_sq_torque']:.4g} |"
        )
    return [
        "## The dm_control `undulate` task",
        "",
        f"Legs of the `optimum` preset, seed {t['seed']}, {next(iter(t['rows'].values()))['steps']}"
        " control steps of 0.5 ms:",
        "",
        *rows,
        "",
    ]


def publish(out: Path, docs: Path) -> Path:
    """Copy ``out/report.md`` to ``docs/results.md``, its figures to ``docs/results/``.

    Image links are rewritten to the copies; the markdown is written last, whole.
    """
    text = (out / "report.md").read_text()
    figs = docs / "results"
    figs.mkdir(parents=True, exist_ok=True)

    def move(match: re.Match) -> str:
        rel = match.group(2)
        name = rel.replace("/", "_")
        shutil.copyfile(out / rel, figs / name)
        return f"![{match.group(1)}](results/{name})"

    text = re.sub(r"!\[([^\]]*)\]\(([^)]+)\)", move, text)
    path = docs / "results.md"
    write_atomic(path, text)
    return path
