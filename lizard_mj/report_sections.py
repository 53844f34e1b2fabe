"""The sections of report.md: each a list of markdown lines from one study's result files."""

from __future__ import annotations

import json
import math
from pathlib import Path

from lizard_mj import defaults, paper
from lizard_mj.biomech.gait import PERIOD_BOUNDS_S as PERIOD_BOUNDS
from lizard_mj.errors import LizardInputError
from lizard_mj.jsonfile import read_json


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
    doc = read_json(path, "cross-check file")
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


def fig13_verdict(L: dict, settled: dict, budget) -> str:
    """The answer to "does the stride lengthen with undulation?", or why this run cannot say.

    ``L`` is the stride length's trend (``rho``, ``p``, ``first``, ``last``), ``settled``
    :func:`~lizard_mj.biomech.sweep_summary.trend_settled`'s record, ``budget`` the
    evaluations a search.
    """
    if settled.get("settled") is False:
        by_pass = " and ".join(
            f"{v:+.2f} in pass {k}" for k, v in settled.get("rho_by_pass", {}).items()
        )
        return (
            f"Not settled by this run: each pass alone gives the stride's Spearman ρ {by_pass}, "
            f"not the trend the kept points give ({settled.get('kept')}), so at {budget} "
            "evaluations a search the answer is the searches' path, not the model's; a larger "
            f"budget settles it (the full `reproduce` runs {defaults.FIG13_SETTLED_BUDGET})"
        )
    rises = L["rho"] > 0.5 and L["last"] > L["first"]
    if rises and L["rho"] > 0.9:
        return "Yes: it lengthens with the amplitude, as the paper's Fig 13 has it"
    if rises:
        return (
            f"Weakly: it tends to lengthen with the amplitude (Spearman ρ "
            f"{L['rho']:+.2f}, p = {L['p']:.2g}), but not steadily as the paper's "
            "Fig 13 does"
        )
    return "No: it does not lengthen with the amplitude as the paper's Fig 13 does"


def _steps_a_period(summary: dict) -> int:
    """Steps a period of a Fig 13 sweep: the same at every period (``GaitSim.use_period``)."""
    step = summary.get("timestep_s") or defaults.REFERENCE_TIMESTEP  # None: the model's own
    return round(paper.GAIT_PERIOD / step)


def _fig13_step_line(c: dict) -> str:
    """The kept optima run again at the reference step: how far their cost and speed move."""
    if not c:
        return ""
    steps = round(paper.GAIT_PERIOD / c["reference_timestep_s"])
    return (
        f" Run again at {c['reference_timestep_s']:g} s ({steps} steps a period), the "
        f"{c['points']} kept optima's Eq 21 differs by "
        f"{100 * c['rel_diff_mean']:+.2f} % on average ({100 * c['rel_diff_min']:+.2f} .. "
        f"{100 * c['rel_diff_max']:+.2f} %) and their speed by at most "
        f"{100 * c['speed_rel_diff_max_abs']:.2f} %."
    )


def _fig13_section(out: Path, tag: str, ga: dict, f13: list[dict], trend: dict) -> list[str]:
    """Fig 13 with the period free: the answer, what bounds it, and Table 5 at 40 deg."""
    from lizard_mj.biomech.study import within_2sd

    L, D, F = (trend[k] for k in ("stride_length_mm", "stride_duration_ms", "stride_frequency_hz"))
    P, C, duty, fl = (trend[k] for k in ("period_s", "cost_eq21", "duty_factor", "flight_share"))
    lo_b, hi_b = (1e3 * v for v in PERIOD_BOUNDS)
    amp0, amp1 = trend["amplitude_deg"]
    fr = _read_json(out / f"fig13{tag}" / "fig13_summary.json") or {}
    settled = fr.get("stride_trend_settled") or {}  # the sweep's; the trend here is re-read
    verdict = fig13_verdict(
        L, settled, (fr.get("settings") or {}).get("budget_per_amplitude", "n/a")
    )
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
        f"(`lizard-mj sweep fig13`, bounds {lo_b:g}-{hi_b:g} ms, {_steps_a_period(fr)} steps a "
        "period), up "
        f"the amplitudes and back down, each amplitude keeping its better search "
        f"({gain.get('pass2_better', 'n/a')} of {gain.get('amplitudes', 'n/a')} amplitudes "
        "improved on the way down; the stride's Spearman ρ with amplitude is "
        + " and ".join(
            f"{v:+.2f} in pass {k} alone"
            for k, v in (gain.get("stride_length_rho_by_pass") or {}).items()
        )
        + ")."
        + _fig13_step_line(fr.get("timestep_check") or {}),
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
