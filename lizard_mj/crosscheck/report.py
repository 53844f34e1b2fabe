"""The cross-check's report: crosscheck.md's tables and figures, from the records of the study."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from lizard_mj.biomech.model import MORPHOLOGIES
from lizard_mj.crosscheck import authors_run, compare
from lizard_mj.crosscheck.compare import STRIDE_METRICS


def _fmt(v, digits: int = 4) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if isinstance(v, int):
        return str(v)
    return f"{v:.{digits}g}"


def markdown(records: list[dict], repo_commit: str | None) -> str:
    """``crosscheck.md``: the readable tables (numbers from ``crosscheck.json``)."""
    lines = [
        "# Cross-check against the authors' code",
        "",
        "Written by `lizard-mj crosscheck` (their RunLizard.m under GNU Octave, snapshot "
        f"{repo_commit or 'of unknown commit'}). Our side: the `authors-code` morphology.",
        "",
        "## Kinematics: their stance rule on our model (step by step, steps 3 on)",
        "",
        "| gait | J1..J20 max diff (m) | COM max diff (m) | stance flags differing | "
        "ground height diff (m) | our plan's flags (sliding pin) differing |",
        "|---|---|---|---|---|---|",
    ]
    for r in records:
        k = r["kinematics"]
        lines.append(
            f"| {r['gait']} | {_fmt(k['points_J1_J20_m']['max_abs'], 3)} | "
            f"{_fmt(k['com_m']['max_abs'], 3)} | {k['stance_flag_mismatches']} | "
            f"{_fmt(k['ground_height_m'], 3)} | "
            f"{k.get('our_plan_sliding_pin_flag_mismatches', 'n/a')} |"
        )
    lines += [
        "",
        "## Stride (last period): theirs, our replica of their rule, our models",
        "",
        "The sliding-pin reference is our own plan and kinematics "
        '(`kinematic_stride(..., pin="sliding")`) at their step T/1000; the no-slip '
        "kinematic reference and the forward model are the paper's fixed tiptoe.",
        "",
        "| gait | quantity | authors' code | our sliding replica | our sliding-pin reference "
        "| our no-slip kinematic | our forward MuJoCo |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in records:
        for key in STRIDE_METRICS:
            row = r["metrics"][key]
            lines.append(
                f"| {r['gait']} | {key} | {_fmt(row['authors_code'])} | "
                f"{_fmt(row['our_sliding_replica'])} | "
                f"{_fmt(row.get('our_sliding_pin_reference', float('nan')))} | "
                f"{_fmt(row['our_no_slip_reference'])} | {_fmt(row['our_forward_model'])} |"
            )
    lines += [
        "",
        "## Their stance toe slides; ours does not",
        "",
        "| gait | their toe slide max (mm) | at lift-off (mm) | lift-off toe speed (m/s) | "
        "replica max (mm) | our forward model max (mm) |",
        "|---|---|---|---|---|---|",
    ]
    for r in records:
        s = r["toe_slide"]
        lines.append(
            f"| {r['gait']} | {_fmt(s['authors_code']['max_mm'])} | "
            f"{_fmt(s['authors_code']['end_mm'])} | {_fmt(s['authors_code']['liftoff_speed_m_s'])}"
            f" | {_fmt(s['our_sliding_replica']['max_mm'])} | "
            f"{_fmt(s['our_forward_model_max_mm'])} |"
        )
    lines += [
        "",
        "## Dynamics in their coordinates",
        "",
        "Inertia: largest |A_ours - A_theirs| / sqrt(A_ii A_jj) over four postures of their "
        "last period; gravity: largest |g_ours - g_theirs| / max |g_theirs|. Torques: their "
        "Tor against their own rule evaluated on MuJoCo's dynamics, largest difference over "
        "the window / the step's peak |Tor| (the virtual joints excluded).",
        "",
        "| gait | segments | A scaled diff (worst entry) | g rel diff | flight torque rel diff "
        "| stance torque rel diff | rank of their (I - P) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in records:
        for shape in ("box", "cylinder"):
            inn, tq = r[f"inertia_{shape}"], r[f"torques_{shape}"]
            worst = inn["A_worst"] or {}
            rank = (tq["stance_worst"] or {}).get("projection", {}).get("rank_tol_1e-9")
            lines.append(
                f"| {r['gait']} | {shape} | {_fmt(inn['A_max_scaled_diff'], 3)} "
                f"({worst.get('row', '-')}, {worst.get('col', '-')}) | "
                f"{_fmt(inn['g_max_rel_diff'], 3)} | {_fmt(tq['flight_max_rel_diff'], 3)} | "
                f"{_fmt(tq['stance_max_rel_diff'], 3)} | {_fmt(rank)} of 33 |"
            )
    lines += [
        "",
        "The leg-joint difference is traced: their A*Mat files give each femur, about its own "
        "long axis (the hip and shoulder y axes), a cuboid's moment about an axis *across* its "
        "length, m (H^2 + L^2) / 12, where m (W^2 + H^2) / 12 is right "
        "(`slips.their_femur_inertia`). With that term as theirs the worst entry falls to:",
        "",
        "| gait | A scaled diff, box, their femur axis (worst entry) | largest diagonal left |",
        "|---|---|---|",
    ]
    for r in records:
        inn = r.get("inertia_box_their_femur_axis")
        if not inn:
            continue
        worst = inn["A_worst"] or {}
        diag = max(inn["diag_rel_diff"].items(), key=lambda kv: kv[1])
        lines.append(
            f"| {r['gait']} | {_fmt(inn['A_max_scaled_diff'], 3)} "
            f"({worst.get('row', '-')}, {worst.get('col', '-')}) | "
            f"{diag[0]} {_fmt(diag[1], 3)} |"
        )
    morph = MORPHOLOGIES["authors-code"]
    length, width, mass = morph.link("fore_foot")
    own = mass * (length**2 + width**2) / 12
    left = [
        r["inertia_box_their_femur_axis"]["diag_theirs_minus_ours"]
        for r in records
        if r.get("inertia_box_their_femur_axis")
    ]
    if left:
        lines += [
            "",
            "What is left on the fore knee and shoulder y diagonals, theirs less ours, is "
            f"{_fmt(left[0]['fore_left_knee'], 4)} and "
            f"{_fmt(left[0]['fore_left_shoulder_y'], 4)} kg m^2 (first gait); the fore foot's "
            f"own moment of inertia m (L^2 + W^2) / 12 is {_fmt(own, 4)} kg m^2. Their A counts "
            "each foot's own rotation in the leg joints' entries, as if the foot turned with "
            "the leg, while their kinematics hold the foot's angles world-fixed (absolute "
            "ankle angles): the foot's kinetic energy is taken with an angular velocity its "
            "orientation does not have.",
        ]
    lines += _slips_lines(records)
    lines += [
        "",
        "Figures: `toe_paths_<gait>.png` (their drawn hind toes, our replica and our "
        "forward run, top view), `torques_<gait>.png` (their torques and ours over the "
        "window).",
        "",
    ]
    return "\n".join(lines)


def _slips_lines(records: list[dict]) -> list[str]:
    """Both slips built into our model (:mod:`.slips`): A, g and their torque rules on it."""
    rows = [r for r in records if r.get("inertia_box_their_slips")]
    if not rows:
        return []
    lines = [
        "",
        "Both slips as an option of our model (`lizard_mj.crosscheck.slips`: their femur "
        "term, and each foot's inertia on a carrier that turns with the tibia by their "
        "ankle angles, the real foot keeping its mass): their A, g and torque rules held "
        "to MuJoCo's dynamics of that model, same window, same measures as above.",
        "",
        "| gait | A scaled diff (worst entry) | g rel diff | flight torque rel diff (worst "
        "joint) | stance torque rel diff | rank of their (I - P) |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        inn, tq = r["inertia_box_their_slips"], r["torques_box_their_slips"]
        worst = inn["A_worst"] or {}
        fw = (tq.get("flight_worst") or {}).get("worst_joint", "-")
        rank = ((tq.get("stance_worst") or {}).get("projection") or {}).get("rank_tol_1e-9")
        lines.append(
            f"| {r['gait']} | {_fmt(inn['A_max_scaled_diff'], 3)} "
            f"({worst.get('row', '-')}, {worst.get('col', '-')}) | "
            f"{_fmt(inn['g_max_rel_diff'], 3)} | {_fmt(tq['flight_max_rel_diff'], 3)} ({fw}) | "
            f"{_fmt(tq['stance_max_rel_diff'], 3)} | {_fmt(rank)} of 33 |"
        )
    return [
        *lines,
        "",
        "In flight their torques are MuJoCo's on this model: the two slips are all that "
        "parts their flight dynamics from ours. Their stance rule projects with an (I - P) "
        "of the rank shown, so its torques are not fixed by the dynamics and the stance "
        "column measures that projection, not the inertia terms.",
    ]


def figures(record: dict, toe_png: Path, torque_png: Path) -> None:
    """Toe paths (top view) and the torque window of one gait."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f = record["_figures"]
    n = authors_run.THEIR_STEPS
    fig, ax = plt.subplots(figsize=(8, 4.2), constrained_layout=True)
    runs = (
        (f["theirs"]["points"], "authors' code (drawn toe)", "-"),
        (f["replica"]["points"], "our replica of their rule", "--"),
    )
    for pts, label, style in runs:
        for j, side in ((15, "left"), (19, "right")):
            ax.plot(
                pts[-2 * n :, j, 0] * 1e3,
                pts[-2 * n :, j, 1] * 1e3,
                style,
                label=f"{label}, {side}",
            )
    fwd, sim = f["forward"], f["sim"]
    toe = fwd.toe[-2 * sim.n_period :]  # our world; theirs = HEADING @ ours
    start = compare.HEADING @ fwd.toe[-2 * sim.n_period, 0]
    off = f["theirs"]["points"][-2 * n, 15, :2] - start[:2]
    for i, side in enumerate(("left", "right")):
        p = toe[:, i] @ compare.HEADING.T
        ax.plot(
            (p[:, 0] + off[0]) * 1e3,
            (p[:, 1] + off[1]) * 1e3,
            ":",
            label=f"our forward MuJoCo (no slip), {side}",
        )
    ax.set_xlabel("x in their frame (mm; the lizard runs toward -x)")
    ax.set_ylabel("y (mm)")
    ax.set_title(f"{record['gait']}: hind toes over the last two periods")
    ax.legend(fontsize=7)
    fig.savefig(toe_png, dpi=110)
    plt.close(fig)

    s = f["torque_series"]
    first, last = f["window"]
    steps = np.arange(first, last + 1)
    joints = (
        "waist",
        "tail",
        "hind_left_hip_z",
        "hind_left_hip_x",
        "hind_left_hip_y",
        "hind_left_knee",
    )
    fig, axes = plt.subplots(2, 3, figsize=(10, 5), sharex=True, constrained_layout=True)
    for ax, name in zip(axes.ravel(), joints, strict=True):
        j = compare.THEIR_JOINTS.index(name)
        ax.plot(steps, s["theirs"][:, j], label="authors' code")
        ax.plot(steps, s["ours"][:, j], "--", label="their rule on MuJoCo (box segments)")
        ax.set_title(name, fontsize=9)
        ax.set_ylabel("N m")
    for ax in axes[1]:
        ax.set_xlabel("their step")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"{record['gait']}: joint torques over steps {first}-{last}")
    fig.savefig(torque_png, dpi=110)
    plt.close(fig)
