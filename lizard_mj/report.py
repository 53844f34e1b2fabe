"""``report.md``: what :mod:`lizard_mj.reproduce` wrote, beside the paper and the real lizard.

:func:`write_report` reads the result files of one run and makes one markdown report with
every figure and one table (quantity, paper's model, real lizard, ours, difference). Every
number in it is read from those files; beside it ``verdicts.json`` holds the answers it states
(:mod:`lizard_mj.verdicts`). :func:`publish` copies them into ``docs/``.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

from lizard_mj import paper, verdicts
from lizard_mj.learn import section
from lizard_mj.outputs import write_atomic
from lizard_mj.records import to_json, versions
from lizard_mj.report_free import FREE_DIR, free_section
from lizard_mj.report_sections import (  # noqa: F401
    _crosscheck_section,
    _diff,
    _envs_section,
    _fig13_section,
    _fmt,
    _gait_section,
    _paper_within,
    _read_json,
    _table5_section,
    _three_link_section,
    _yaw_line,
    read_crosscheck,
)


def _step_text(s10: dict, period_ms: float) -> str:
    """The Fig 10 sweep's step as the summary records it, and as a fraction of T."""
    h = s10.get("timestep_s")
    if h is None:
        return "the model's own step = T/3000"
    return f"{h:g} s = T/{round(period_ms * 1e-3 / h)}"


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
    settings: dict | None = None,
) -> Path:
    """Read the results in ``out`` and write ``out/report.md`` and ``out/verdicts.json``.

    ``settings``: the run's grid sizes and budgets (:data:`lizard_mj.reproduce.QUICK` or
    ``FULL``), recorded with the answers.
    """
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
    # Fig 10: waist vs tail, as the sweep's summary measured it.
    ratio = s10["amplitude_effect"]["waist_over_tail"]
    rows.append(
        (
            "Fig 10: cost change with waist amplitude / with tail amplitude (panel means)",
            "> 1 (waist dominates)",
            "n/a",
            _fmt(ratio, ".2f"),
            "agrees" if ratio > 1 else "disagrees",
        )
    )
    top = s10["phase_spread_top"]
    spread = top["waist_over_tail"]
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
        (
            "Stance ground reaction force, our Eq 21 optimum on the rail",
            "optimize/gait/stance_grf.png",
        ),
        (
            "Stance ground reaction force, the free-trunk optimum",
            f"{FREE_DIR}/free/gait/stance_grf.png",
        ),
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
        f"- **Fig 10 time step.** The Fig 10 grid runs at {_step_text(s10, T_ms)} (the "
        f"paper used T/1000). {_step_line(s10.get('timestep_check') or {})} "
        f"{n_fail} of {len(f10)} grid points cannot be run (a joint cannot follow its plan, "
        "or a leg posture cannot land) and are grey.",
        "",
        *_three_link_section(out, th),
        *_gait_section(ga, _read_json(out / "optimize" / "gait" / "gait.json")),
        *_fig13_section(out, tag, ga, f13, trend),
        *free_section(out),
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
    text = "\n".join(lines)
    found = verdicts.of_report(text)
    rec = {
        "quick": quick,
        "settings": settings,
        "verdicts": found,
        "questions": {k: verdicts.QUESTIONS[k] for k in found},
        "versions": versions(),
        "command": command,
    }
    write_atomic(out / VERDICTS, to_json(rec))
    path = out / "report.md"
    write_atomic(path, text)
    return path


#: The answers file beside ``report.md``, and the quick run's published copy in ``docs/``.
VERDICTS, QUICK_VERDICTS = "verdicts.json", "results/verdicts_quick.json"


def publish(out: Path, docs: Path) -> Path:
    """Copy ``out/report.md`` to ``docs/results.md``, its figures to ``docs/results/``.

    Image links are rewritten to the copies; the markdown is written last, whole, with the
    learning section of the page it replaces (:mod:`lizard_mj.learn.section`). A quick run's
    report does not replace the full study's: only its answers are published, as
    ``docs/results/verdicts_quick.json`` (a test holds them to the full study's).
    """
    rec = _read_json(out / VERDICTS) or {}
    if rec.get("quick"):
        path = docs / QUICK_VERDICTS
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(path, to_json(rec))
        return path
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
    old = path.read_text() if path.is_file() else None
    write_atomic(path, section.carry(old, text))  # keeps the learning section (make learn)
    return path
