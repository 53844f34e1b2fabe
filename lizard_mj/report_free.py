"""The report's section "The lizard carrying its own weight": the rail beside the free trunk.

Read from what :mod:`lizard_mj.reproduce` wrote: the rail's Eq 21 optimum (``optimize/``) and
the free-trunk searches (``free-trunk/BODY/optimum.json`` of
:func:`lizard_mj.biomech.free_search.optimize_free`, one folder a body motion). Every number
is read from those files.
"""

from __future__ import annotations

from pathlib import Path

from lizard_mj import paper
from lizard_mj.jsonfile import read_json
from lizard_mj.report_sections import _fmt

#: The free-trunk searches' folder in a ``reproduce`` output, and each body motion's label.
FREE_DIR = "free-trunk"
BODY_LABELS = {
    "free": "free trunk: body searched",
    "straight": "free trunk: body held straight",
    "authors": "free trunk: authors' body sines",
}
#: How the answer to the paper's question (i) on the free trunk reads (lizard_mj.verdicts).
QUESTION_I = "Does body undulation still lower the cost on the free trunk?"


def _read(path: Path) -> dict | None:
    return read_json(path, "result file") if path.is_file() else None


def _column(op: dict, gait: dict, *, free: bool) -> dict:
    """One column's numbers: the search's optimum and the full run of its gait."""
    feet = gait["ground"]["feet"].values()
    res = gait["residuals"]
    return {
        "evaluations": op.get("cmaes_evaluations", op.get("evaluations")),
        "budget": op.get("budget"),
        "objective": op["objective"],
        "impulse_weight": float(op.get("impulse_weight") or 0.0),
        "eq21": op["cost_eq21"],
        "R": op.get("residual_effort_N2m2") if free else None,
        "speed": op["speed_m_s"],
        "table5": op["table5"],
        "extent": gait["tiptoe_extent_mm"],
        "res": res,
        "hicks": res["thresholds"],
        "pulled": max(f["stance_share_pulling"] for f in feet),
        "fz": (min(f["fz_min_bw"] for f in feet), max(f["fz_max_bw"] for f in feet)),
        "impulse": gait["ground"]["vertical_impulse_over_mgT"],
        "contact": gait.get("contact_share"),
        "duty": gait["duty_factor"],
        "kept": (gait.get("without_residuals") or {}).get("strides_kept") if free else None,
        "periods_unaided": (gait.get("without_residuals") or {}).get("periods_run"),
        "settled": op.get("settled") if free else None,
    }


def columns(out: Path) -> list[tuple[str, dict]]:
    """(label, numbers) of the rail optimum and of each free-trunk search found in ``out``."""
    cols = []
    op, ga = (
        _read(out / "optimize" / "optimum.json"),
        _read(out / "optimize" / "gait" / "gait.json"),
    )
    if op and ga and "residuals" in ga:
        cols.append(("rail: our optimum", _column(op, ga, free=False)))
    for body, label in BODY_LABELS.items():
        folder = out / FREE_DIR / body
        op = _read(folder / "optimum.json")
        if op:
            cols.append((label, _column(op, op, free=True)))
    return cols


def _hicks(c: dict, what: str) -> str:
    """A residual against its Hicks threshold: value / limit, and whether it is within."""
    h, r = c["hicks"], c["res"]
    if what == "vertical":
        bw = r["body_weight_N"]
        v, lim = r["vertical_force_N"]["peak"] / bw, h["peak_force_limit_N"] / bw
        within = h["vertical_force_peak_within"]
    else:
        v, lim = r[f"{what}_moment_Nm"]["rms"], h["rms_moment_limit_Nm"]
        within = h[f"{what}_moment_rms_within"]
    return f"{v:.3g} / {lim:.3g}{' ✓' if within else ''}"


def _rows(cols: list[tuple[str, dict]]) -> list[str]:
    """The side-by-side table: one row a quantity, one column a model, then the real lizard."""
    cs = [c for _, c in cols]
    rows = [
        ("search evaluations", [str(c["evaluations"]) for c in cs], ""),
        ("Eq 21 (N² m²)", [_fmt(c["eq21"], ".4g") for c in cs], ""),
        ("residual effort R (N² m²)", [_fmt(c["R"], ".3g") for c in cs], "0"),
        ("search objective f", [_fmt(c["objective"], ".4g") for c in cs], ""),
    ]
    for i, t in enumerate(cs[0]["table5"]):
        cells = []
        for c in cs:
            r = c["table5"][i]
            v = f"{r['ours']:.1f}" if t["unit"] != "m/s" else f"{r['ours']:.2f}"
            cells.append(f"**{v}**" if r.get("within_2sd") else v)
        rows.append(
            (f"{t['quantity']} ({t['unit']})", cells, f"{t['real_mean']:g} ± {t['real_sd']:g}")
        )
    rows.append(
        (
            "Table 5 rows within 2 SD",
            [str(sum(bool(r.get("within_2sd")) for r in c["table5"])) for c in cs],
            "",
        )
    )
    real = paper.FIG12_REAL_MM
    rows.append(
        (
            "Fig 12 tiptoe extent x / y / z (mm)",
            [" / ".join(f"{c['extent'][a]:.0f}" for a in "xyz") for c in cs],
            " / ".join(f"{real[a]:g}" for a in "xyz"),
        )
    )
    rows += [
        (
            "residual vertical force peak / Hicks limit (BW)",
            [_hicks(c, "vertical") for c in cs],
            "0",
        ),
        *(
            (
                f"residual {m} moment RMS / Hicks limit (N m)",
                [_hicks(c, m) for c in cs],
                "0",
            )
            for m in ("roll", "pitch", "yaw")
        ),
        (
            "stance with the ground pulling the foot",
            [f"{100 * c['pulled']:.0f} %" for c in cs],
            "0",
        ),
        (
            "foot Fz min / max (BW)",
            [f"{c['fz'][0]:.3g} / {c['fz'][1]:.3g}" for c in cs],
            "≥ 0 / a few",
        ),
        ("feet's vertical impulse / m g T", [f"{c['impulse']:.3g}" for c in cs], "1"),
        (
            "foot on the ground (share of the period)",
            [
                f"{100 * (c['contact'] if c['contact'] is not None else c['duty']):.1f} %"
                for c in cs
            ],
            f"{paper.TABLE5[4][4]:g} % (duty)",
        ),
        (
            "strides kept with the residuals taken away",
            [str(c["kept"]) if c["kept"] is not None else "n/a (the rail holds it)" for c in cs],
            "every one",
        ),
    ]
    head = "| quantity | " + " | ".join(label for label, _ in cols) + " | real lizard |"
    lines = [head, "|" + "---|" * (len(cols) + 2)]
    lines += [f"| {q} | " + " | ".join(cells) + f" | {real_v} |" for q, cells, real_v in rows]
    return lines


def _f_terms(col: dict) -> str:
    """The search's objective as a sum, with the impulse term where the search priced it."""
    w = col["impulse_weight"]
    return f"Eq 21 + w R{f' + {w:g} J²' if w else ''} + the speed penalty"


def _question_i(cols: dict[str, dict]) -> str:
    """The answer to (i): the body-searched optimum against the body held straight."""
    b, s = cols.get(BODY_LABELS["free"]), cols.get(BODY_LABELS["straight"])
    if b is None or s is None:
        return ""
    lowers = b["objective"] < s["objective"]

    def pct(a: float, ref: float) -> str:
        v = 100 * abs(a - ref) / ref
        shown = f"{v:.2g}" if v < 100 else f"{v:.0f}"  # 120, not 1.2e+02
        return f"{shown} % {'lower' if a < ref else 'higher'}"

    text = (
        f"**{QUESTION_I}** {'Yes' if lowers else 'No'}: with the waist and tail searched the "
        f"search's objective ({_f_terms(b)}) reaches f = {b['objective']:.4g} "
        f"against {s['objective']:.4g} with the body held straight "
        f"({pct(b['objective'], s['objective'])}); Eq 21 alone is {b['eq21']:.4g} against "
        f"{s['eq21']:.4g} N² m² "
        f"({pct(b['eq21'], s['eq21'])}) and the residual effort R {b['R']:.3g} against "
        f"{s['R']:.3g} N² m² ({pct(b['R'], s['R'])})."
    )
    a = cols.get(BODY_LABELS["authors"])
    if a is not None:
        text += (
            f" With the authors' body sines held: f = {a['objective']:.4g}, Eq 21 "
            f"{a['eq21']:.4g}, R {a['R']:.3g}."
        )
    return text


def _carries_line(cols: dict[str, dict]) -> str:
    """Whether the free-trunk optimum is a stride of a lizard carrying its own weight."""
    b = cols.get(BODY_LABELS["free"])
    if b is None:
        return ""
    h = b["hicks"]
    met = [
        name
        for name, key in (
            ("vertical force", "vertical_force_peak_within"),
            ("roll", "roll_moment_rms_within"),
            ("pitch", "pitch_moment_rms_within"),
            ("yaw", "yaw_moment_rms_within"),
        )
        if h[key]
    ]
    from lizard_mj.biomech.free_study import has_moved

    st = b.get("settled")
    later = ""
    if st and not st["fell"]:
        later = (
            f", and {st['feet_impulse_over_mgT']:.3g} over the {st['periods']}th period of a "
            "longer run"
            + (
                " (the measured period has not settled: docs/free_trunk_orbit.md)"
                if has_moved(st, b["impulse"])
                else ""
            )
        )
    elif st:
        later = f", and a longer run of {st['periods']} periods falls"
    steady = st is None or (not st["fell"] and abs(st["feet_impulse_over_mgT"] - 1.0) <= 0.01)
    carried = len(met) == 4 and abs(b["impulse"] - 1.0) <= 0.01 and steady
    return (
        f"- **Does the free-trunk optimum carry itself?** {'Yes' if carried else 'Not yet'}: "
        f"of the four Hicks thresholds it meets {len(met)} ({', '.join(met) or 'none'}); its "
        f"feet carry {b['impulse']:.3g} of m g T over the measured period (target 1 within "
        f"1 %){later}; with "
        f"its residual servos taken away it keeps {b['kept']} of {b['periods_unaided']} "
        "strides. The rail's optimum is a minimum over forces the ground cannot give: its "
        "feet are pulled on for the share of stance in the table, and its slides carry the "
        "rest of the weight."
    )


def free_section(out: Path) -> list[str]:
    """The section's markdown lines; none where ``out`` has no free-trunk search."""
    cols = columns(out)
    if not any(label == BODY_LABELS["free"] for label, _ in cols):
        return []
    by = dict(cols)
    first = by[BODY_LABELS["free"]]
    lines = [
        "## The lizard carrying its own weight (beyond the paper)",
        "",
        "The paper's trunk rides on two virtual slides and the world holds its height, roll "
        "and pitch; the welded feet may pull on the ground. On the free trunk "
        "(`--trunk free`) the root has six DOF, gravity acts and the feet stand on MuJoCo's "
        "frictional contacts (elliptic cone, torsional friction), which only push. Residual "
        "servos on the trunk's height, roll, pitch and yaw (OpenSim's residual reduction) "
        "supply what the legs do not, and the search (`lizard-mj optimize --trunk free`, "
        f"CMA-ES from the authors' gait, period held at {1e3 * paper.GAIT_PERIOD:g} ms) "
        f"minimises f = {_f_terms(first)}, R the residual effort"
        + (
            ", J the residual servos' vertical impulse over the period in m g T (the share of "
            "the weight the feet leave to them: R weighs the vertical residual by the COM "
            "height, so without this term the weight itself costs R almost nothing)"
            if first["impulse_weight"]
            else ""
        )
        + ". In bold: within "
        "2 SD of the real lizard; ✓: within the Hicks et al. 2015 threshold (peak residual "
        "force ≤ 5 % of the peak net external force, RMS moment ≤ 1 % of the COM height "
        "times it).",
        "",
        *_rows(cols),
        "",
        _question_i(by),
        "",
        _carries_line(by),
        "- **The paper's (ii) and (iii) on the free trunk** (does the stride lengthen with "
        "the amplitude; waist or tail) are asked by `lizard-mj sweep fig13 --trunk free` and "
        "`lizard-mj sweep fig10 --trunk free`, run by `experiments/free_trunk_sweeps.py` "
        "into docs/free_trunk_sweeps.md (beyond this run's budget); the ground model and the "
        "residual-scaled runs are in docs/free_trunk.md.",
        f"- Each free-trunk search had a budget of {first['budget']} evaluations and the same "
        "seed; the rail's is the section above's.",
        "",
    ]
    return lines
