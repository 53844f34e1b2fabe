"""The paper's gaits on the free trunk: what the rail did, and what is left without it.

For the authors' gait and the `optimum` preset it measures, side by side:

* on the paper's rail (``lizard-mj gait``): what the virtual slides supply (``residuals``) and
  what the welded feet ask of the ground (``ground``);
* on the free trunk (``lizard-mj gait --trunk free``) with the residual servos at 1, 0.5, 0.25
  and 0 times their gains: the feet's contact share, peak force and vertical impulse, the
  residuals against the Hicks thresholds, the speed, and how many strides the lizard keeps;
* the free trunk's sensitivity to the ground's model at the step used: the contact's time
  constant (1e-4, 2e-4, 4e-4 s) and the friction coefficient (0.5, 1, 2);
* a standing lizard: its feet's vertical force against its weight.

With ``--optimum DIR`` (repeatable) it adds the free-trunk searches made by
``lizard-mj optimize --trunk free --out DIR [--free-period]``: their optimum beside the
authors' gait, its residuals, ground, Table 5 and Fig 12 extents against the real lizard,
and the first body-searched optimum run on softer contacts (time constants 1e-3 to 5e-3 s,
and 2e-3 s at half the step): how long its sole stays on the floor.

Writes ``docs/free_trunk.md`` (``--doc``) and prints each row.

Usage: python experiments/free_trunk_study.py [--doc FILE] [--optimum DIR ...]
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from lizard_mj import defaults, paper
from lizard_mj.biomech import free_search, free_study, gait, loads, standing
from lizard_mj.biomech.free import FreeSim
from lizard_mj.biomech.sim import GaitSim
from lizard_mj.outputs import write_atomic
from lizard_mj.records import versions

ROOT = Path(__file__).resolve().parent.parent
PRESETS = ("authors", "optimum")
#: The periods a free-trunk search's candidate runs unless told (the gait config's).
DEFAULT_PERIODS = gait.GaitConfig().periods
#: The real lizard's duty factor (%), Table 5.
REAL_DUTY = next(r[4] for r in paper.TABLE5 if r[0] == "duty_factor")
SCALES = (1.0, 0.5, 0.25, 0.0)


def rail_row(name: str) -> dict:
    """The rail model's residuals and ground for a preset."""
    sim = GaitSim()
    run = sim.run(gait.preset(name))
    res, gr = loads.residuals(sim, run), loads.ground(sim, run)
    left = gr["feet"]["left"]
    return {
        "gait": name,
        "vertical_bw_peak": res["vertical_force_bw"]["peak"],
        "roll_rms": res["roll_moment_Nm"]["rms"],
        "pitch_rms": res["pitch_moment_Nm"]["rms"],
        "moment_limit": res["thresholds"]["rms_moment_limit_Nm"],
        "pulling": left["stance_share_pulling"],
        "fz_min": left["fz_min_bw"],
        "fz_max": left["fz_max_bw"],
        "mu_median": left["mu_needed_median"],
        "twist": left["yaw_moment_over_capacity"],
        "impulse": gr["vertical_impulse_over_mgT"],
        "impulse_between": gr["vertical_impulse_between_touchdowns_over_mgT"],
        "stance": float(run.stance[run.window][:, 0].mean()),
    }


def free_row(sim: FreeSim, name: str, scale: float, params=None) -> dict:
    """One free-trunk run of a preset (or ``params``) at a residual scale (a fall is a row)."""
    params = gait.preset(name) if params is None else params
    run = sim.run(params, residual_scale=scale)
    row = {"gait": name, "scale": scale, "fell": run.fell_at is not None}
    if run.fell_at is not None:
        row["fell_after_periods"] = run.fell_at / sim.rail.n_period
        row["reason"] = run.fall_reason
        return row
    met = free_study.measure(sim, run)
    res, gr = free_study.residuals(sim, run), free_study.ground(sim, run)
    left = gr["feet"]["left"]
    row.update(
        contact=met["contact_share"],
        duty=met["duty_factor"],
        fz_max=left.get("fz_max_bw", 0.0),
        impulse=gr["vertical_impulse_over_mgT"],
        residual_impulse=res["vertical_impulse_over_mgT"],
        vertical_bw_peak=res["vertical_force_bw"]["peak"],
        force_within=res["thresholds"]["vertical_force_peak_within"],
        pitch_rms=res["pitch_moment_Nm"]["rms"],
        moment_limit=res["thresholds"]["rms_moment_limit_Nm"],
        speed=met["speed_m_s"],
        roll=met["trunk_excursion"]["roll_deg"],
        pitch=met["trunk_excursion"]["pitch_deg"],
        height=met["trunk_excursion"]["height_mm"],
        cost=met["cost_eq21"],
        effort=free_search.residual_effort(sim, run),
    )
    return row


#: Contact time constants (s) and steps (None: the model's) of the softness table.
SOFTNESS = ((None, None), (1e-3, None), (2e-3, None), (5e-3, None), (2e-3, 5e-6))


def softness(optima: list[tuple[Path, dict]]) -> list[str]:
    """The ground's softness on the body-searched optimum: does its sole stay down?"""
    best = next((r for _, r in optima if r.get("body", "free") == "free"), None)
    if best is None:
        return []
    params = gait.GaitParams(**best["params"])
    if best["free_period"]:
        params = params.with_period(best["period_s"])
    lines = [
        "",
        "## The ground's softness on the searched optimum",
        "",
        f"The first body-searched optimum above (its search on the default ground, "
        f"{defaults.FREE_GROUND['timeconst_s']:g} s), residuals x 1, run on softer contacts "
        "(the time constant of the sole and the floor: a foot pad or a yielding ground), and "
        "at half the step:",
        "",
        "| contact time constant (s) | step (s) | contact share (duty) | Fz max (BW) | feet's "
        "impulse / m g T | Eq 21 (N^2 m^2) | residual effort R (N^2 m^2) | strides kept "
        "unaided |",
        "|---|---|---|---|---|---|---|---|",
    ]
    rows = []
    for tc, step in SOFTNESS:
        sim = FreeSim(contact_timeconst=tc, timestep=step)
        r = free_row(sim, "searched optimum", 1.0, params)
        print("softness", tc, step, r)
        if r["fell"]:
            lines.append(f"| {sim.contact_timeconst:g} | {sim.dt:g} | fell |  |  |  |  |  |")
            continue
        un = free_study.unaided(sim, params)
        rows.append((sim.contact_timeconst, r))
        lines.append(
            f"| {sim.contact_timeconst:g} | {sim.dt:g} | {r['contact']:.1%} ({r['duty']:.1%}) | "
            f"{_f(r['fz_max'])} | {_f(r['impulse'])} | {_f(r['cost'])} | {_f(r['effort'])} | "
            f"{un['strides_kept']} of {un['periods_run']} |"
        )
    if len(rows) >= 2:
        (tc0, a), (tc1, b) = rows[0], max(rows, key=lambda x: x[0])
        lines += [
            "",
            f"From {tc0:g} s to {tc1:g} s the peak vertical force falls from {_f(a['fz_max'])} "
            f"to {_f(b['fz_max'])} body weights and the sole touches the floor "
            f"{b['contact']:.1%} of the period instead of {a['contact']:.1%}, against a bout "
            f"duty factor of {b['duty']:.1%}: a softer contact takes the peaks off the "
            "landings but does not keep the foot down; a stance that stays down is the gait's "
            "to make (touch-down timing, swing-leg retraction, a compliant stance leg).",
        ]
    return lines


def searches(optima: list[tuple[Path, dict]]) -> list[str]:
    """The section on the free-trunk searches, from their ``optimum.json`` files."""
    from lizard_mj.paper import FIG12_REAL_MM

    lines = [
        "",
        "## The search on the free trunk",
        "",
        "`lizard-mj optimize --trunk free` (CMA-ES, f = Eq 21 + w R + speed penalty, R the "
        "residual effort; with `--impulse-weight` w_J also w_J J^2, J the residual servos' "
        "vertical impulse over the period in m g T; lizard_mj/biomech/free_search.py), from "
        "the authors' gait:",
        "",
        "| search | evaluations (wall) | f: optimum / authors' | Eq 21 (N^2 m^2) | residual "
        "effort R (N^2 m^2) | speed (m/s) | residual vertical peak / Hicks limit (BW) | pitch "
        "RMS / limit (N m) | yaw RMS (N m) | feet's impulse / m g T | duty | strides kept "
        "unaided | Table 5 within 2 SD | Fig 12 x / y / z (mm) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for _, r in optima:
        res, gr, un = r["residuals"], r["ground"], r["without_residuals"]
        bw = res["body_weight_N"]
        e = r["tiptoe_extent_mm"]
        label = (
            f"body {r.get('body', 'free')}, budget {r['budget']}, w {r['residual_weight']:g}, "
            + (f"w_J {r['impulse_weight']:g}, " if r.get("impulse_weight") else "")
            + "period "
            + ("searched" if r["free_period"] else "held")
            + f" ({1e3 * r['period_s']:.1f} ms)"
            + (f", {r['periods']} periods a candidate" if _periods(r) != DEFAULT_PERIODS else "")
            + (", yaw free" if r.get("free_yaw") else "")
            + (f", contact {r['ground_model']['timeconst_s']:g} s" if soft(r) else "")
        )
        if r["evaluations"] < r["budget"]:  # CMA-ES stopped itself before the budget
            label += f"; CMA-ES stopped: {', '.join(r['stop'])}"
        lines.append(
            f"| {label} | {r['evaluations']} ({r['wall_s']:.0f} s) | {_f(r['objective'])} / "
            f"{_f(r['authors']['f'])} | {_f(r['cost_eq21'])} | {_f(r['residual_effort_N2m2'])} "
            f"| {_f(r['speed_m_s'])} | {_f(res['vertical_force_bw']['peak'])} / "
            f"{_f(res['thresholds']['peak_force_limit_N'] / bw)} | "
            f"{_f(res['pitch_moment_Nm']['rms'])} / {_f(res['thresholds']['rms_moment_limit_Nm'])}"
            f" | {_f(res['yaw_moment_Nm']['rms'])} | {_f(gr['vertical_impulse_over_mgT'])} | "
            f"{r['duty_factor']:.1%} | "
            f"{un['strides_kept']} | {r['table5_within_2sd']} of {len(r['table5'])} | "
            f"{e['x']:.0f} / {e['y']:.0f} / {e['z']:.0f} |"
        )
    lines += [
        "",
        f"The real lizard's Fig 12 extents: {FIG12_REAL_MM['x']:g} / {FIG12_REAL_MM['y']:g} / "
        f"{FIG12_REAL_MM['z']:g} mm. The searches, as each `optimum.json` records its command:",
        "",
    ]
    for folder, r in optima:
        cmd = ["DIR" if c == str(folder) else c for c in r["command"]]
        lines.append(f"* `{' '.join(cmd)}`")
    return lines


#: How each ``--body`` reads in a sentence.
BODY_WORDS = {"free": "searched", "straight": "held straight", "authors": "at the authors' sines"}


def _peak_bw(r: dict) -> float:
    """The feet's largest vertical force over the measured period (body weights)."""
    return max(f["fz_max_bw"] for f in r["ground"]["feet"].values())


def _periods(r: dict) -> int:
    """The periods each candidate of a search ran (older records: the config's)."""
    return r.get("periods") or DEFAULT_PERIODS


def soft(r: dict) -> bool:
    """Whether a search ran on a contact other than the default ground's."""
    return r["ground_model"]["timeconst_s"] != defaults.FREE_GROUND["timeconst_s"]


def _change(a: float, b: float) -> str:
    """``a`` against ``b`` in words: "N % lower" or "N % higher"."""
    return f"{(1 - a / b) * 100:.0f} % lower" if a < b else f"{(a / b - 1) * 100:.0f} % higher"


def undulation(optima: list[tuple[Path, dict]]) -> list[str]:
    """The paper's question (i) on the free trunk: the searches with the body free, straight
    and at the authors' sines, at the same period setting."""
    runs = [r for _, r in optima]
    out = []

    def setting(r: dict) -> tuple:  # searches alike but for the body
        w_j = r.get("impulse_weight") or 0.0
        more = (_periods(r), bool(r.get("free_yaw")), r["ground_model"]["timeconst_s"])
        return r["free_period"], w_j, r["residual_weight"], r["budget"], *more

    for key in sorted({setting(r) for r in runs}):
        free_period, w_j, w = key[:3]
        by = {r.get("body", "free"): r for r in runs if setting(r) == key}
        if "free" not in by or len(by) < 2:
            continue
        free = by["free"]
        for other in ("straight", "authors"):
            if other not in by:
                continue
            o = by[other]
            f_change = _change(free["objective"], o["objective"])
            c_change = _change(free["cost_eq21"], o["cost_eq21"])
            r_change = _change(free["residual_effort_N2m2"], o["residual_effort_N2m2"])
            out.append(
                f"* Does undulation lower the cost on the free trunk (period "
                f"{'searched' if free_period else 'held'}"
                + (f", w {w:g}, the residuals' impulse priced at w_J {w_j:g}" if w_j else "")
                + f")? With the body's motion searched, "
                f"f = {free['objective']:.4g} and Eq 21 = {free['cost_eq21']:.4g} N^2 m^2; with "
                f"the body {BODY_WORDS[other]}, f = {o['objective']:.4g} and Eq 21 = "
                f"{o['cost_eq21']:.4g}. With the undulation the objective is {f_change}, Eq 21 "
                f"alone {c_change}, the residual effort {r_change} (searches of the same budget "
                "and seed, no restarts)."
            )
    return out


def priced(optima: list[tuple[Path, dict]]) -> list[str]:
    """What pricing the residuals' impulse (w_J) changes: each priced search beside the
    unpriced one of the same body and period setting."""
    runs = [r for _, r in optima]
    out = []
    for p in (r for r in runs if r.get("impulse_weight")):
        same = [
            r
            for r in runs
            if not r.get("impulse_weight")
            and r.get("body", "free") == p.get("body", "free")
            and r["free_period"] == p["free_period"]
        ]
        if not same:
            continue
        u = same[0]
        out.append(
            f"* Pricing the residuals' impulse (w_J {p['impulse_weight']:g}, body "
            f"{BODY_WORDS[p.get('body', 'free')]}, period "
            f"{'searched' if p['free_period'] else 'held'}, w {p['residual_weight']:g}, budget "
            f"{p['budget']} against {u['budget']}): the feet carry "
            f"{p['ground']['vertical_impulse_over_mgT']:.3g} of m g T against "
            f"{u['ground']['vertical_impulse_over_mgT']:.3g} without it, one foot is on the "
            f"ground {p['duty_factor']:.1%} of the period against {u['duty_factor']:.1%} (real "
            f"lizard's duty {REAL_DUTY:g} %), Eq 21 is {p['cost_eq21']:.3g} against "
            f"{u['cost_eq21']:.3g} N^2 m^2, "
            f"and the residual moments RMS (roll, pitch, yaw) "
            + ", ".join(
                f"{p['residuals'][f'{m}_moment_Nm']['rms']:.3g}" for m in ("roll", "pitch", "yaw")
            )
            + " against "
            + ", ".join(
                f"{u['residuals'][f'{m}_moment_Nm']['rms']:.3g}" for m in ("roll", "pitch", "yaw")
            )
            + f" N m (Hicks limit {p['residuals']['thresholds']['rms_moment_limit_Nm']:.3g})."
        )
    return out


def settling(r: dict) -> str:
    """The search's optimum run longer: the feet's share of the weight at its end."""
    st = r.get("settled")
    if st is None:  # older records lack it
        sim = FreeSim(timestep=r["timestep_s"], **free_search.sim_options(r))
        st = free_study.settled(sim, gait.GaitParams.from_mapping(r["params"]))
    if st["fell"]:
        return f"Run {st['periods']} periods, it falls."
    if _periods(r) >= st["periods"]:
        return f"Its measured period is the {st['periods']}th: no longer run is recorded."
    return (
        f"Run {st['periods']} periods instead of its {_periods(r)}"
        f", its feet carry {st['feet_impulse_over_mgT']:.2f} of m g T at "
        f"{st['speed_m_s']:.2f} m/s: "
        + (
            "the measured stride was still settling ([free_trunk_orbit.md](free_trunk_orbit.md))."
            if free_study.has_moved(st, r["ground"]["vertical_impulse_over_mgT"])
            else f"the measured stride had settled (within {free_study.SETTLE_TOL:g} of m g T)."
        )
    )


#: A foot's vertical force (body weights) past which the page calls the stance impacts: a
#: running animal's feet peak at a few body weights.
IMPACT_BW = 10.0


def impacts(optima: list[tuple[Path, dict]]) -> list[str]:
    """How every search's optimum carries its weight: by a stance or by impacts."""
    peaks = [_peak_bw(r) for _, r in optima]
    shares = [r["contact_share"] for _, r in optima]
    if len(optima) < 2 or min(peaks) <= IMPACT_BW:
        return []
    return [
        f"* Every one of these {len(optima)} searches carries its weight by impacts: the left "
        f"sole is on the floor {min(shares):.2%} to {max(shares):.2%} of the period and the "
        f"feet's force peaks at {min(peaks):.3g} to {max(peaks):.3g} body weights. The search's "
        "f prices Eq 21 and the residuals, not the contact, and with this gait family's braced "
        "servo legs the optima it finds are gaits whose feet tap the floor."
    ]


def verdict(optima: list[tuple[Path, dict]]) -> list[str]:
    """What the searches say (or that none was given)."""
    if not optima:
        return [
            "* No free-trunk search is in this document (`--optimum DIR` adds one made by "
            "`lizard-mj optimize --trunk free --out DIR`)."
        ]
    out = []
    for _, r in optima:
        res, gr, un = r["residuals"], r["ground"], r["without_residuals"]
        th = res["thresholds"]
        within = [k.split("_")[0] for k in ("vertical_force_peak_within", "roll_moment_rms_within",
                  "pitch_moment_rms_within", "yaw_moment_rms_within") if th.get(k)]  # fmt: skip
        fz_max = _peak_bw(r)
        net_bw = th["peak_net_external_force_N"] / res["body_weight_N"]
        period = "searched" if r["free_period"] else "held"
        if r.get("impulse_weight"):
            period += f", w_J {r['impulse_weight']:g}"
        if _periods(r) != DEFAULT_PERIODS:
            period += f", {r['periods']} periods a candidate"
        if r.get("free_yaw"):
            period += ", the yaw free"
        if soft(r):
            period += f", on a contact of {r['ground_model']['timeconst_s']:g} s"
        body = r.get("body", "free")
        start = "the authors' gait" if body == "free" else "its start"
        out.append(
            f"* The search with the body {BODY_WORDS[body]} and the period {period} takes the "
            "residual "
            f"effort from {r['authors']['residual_effort']:.3g} ({start}) to "
            f"{r['residual_effort_N2m2']:.3g} N^2 m^2 at {r['speed_m_s']:.2f} m/s; the feet then "
            f"carry {gr['vertical_impulse_over_mgT']:.2f} of m g T, the left sole on the floor "
            f"{r['contact_share']:.2%} of the period, the feet's vertical force up to {fz_max:.3g} "
            "body weights; of the Hicks thresholds (vertical force, roll, pitch and yaw "
            f"moments; they scale with the peak net external force, {net_bw:.3g} body weights "
            f"here) it meets {', '.join(within) or 'none'}; without its residuals it keeps "
            f"{un['strides_kept']} stride{'' if un['strides_kept'] == 1 else 's'}. " + settling(r)
        )
        if len(within) == 4 and fz_max > IMPACT_BW:
            out[-1] += (
                " All four thresholds met is not a lizard's stance here: the impacts that carry "
                "its weight set the peak net external force the thresholds scale with, where a "
                f"running lizard's feet peak at a few body weights over a duty of {REAL_DUTY:g} %."
            )
    out += impacts(optima)
    out += undulation(optima)
    out += priced(optima)
    out.append(
        "* So the search moves toward a lizard that carries itself, and has not reached one: a "
        "gait that keeps its stride with no residual at all (a periodic orbit, or a balance "
        "feedback whose torque counts in Eq 21) is still to find. Shooting for a periodic "
        "orbit from the body-searched optimum's stride finds none "
        "([free_trunk_orbit.md](free_trunk_orbit.md): the stride map jumps where a sole's "
        "contact comes or goes, and the orbit is lost well before the residual servos are "
        "gone); a balance feedback through the stance legs, its gains searched from zero, is "
        "measured in [free_trunk_balance.md](free_trunk_balance.md), the swing leg's foot "
        "placement in [free_trunk_placement.md](free_trunk_placement.md), and the legs' "
        "fore-aft sweep timed against the stance in [free_trunk_timed.md](free_trunk_timed.md), "
        "with the foot placement in "
        "[free_trunk_timed_placement.md](free_trunk_timed_placement.md). "
        "Those pages measure why the speed falls: the compliant gait's feet skid over the floor "
        "while they touch it and the ground brakes the run; with its sweep timed, a searched "
        "gait's feet slip less and its speed holds, but it keeps fewer strides. "
        "The paper's question (i) is "
        "asked above of gaits that still lean on their residuals; (ii), whether the stride "
        "lengthens with the undulation, and (iii), waist against tail, are asked of such "
        "gaits in [free_trunk_sweeps.md](free_trunk_sweeps.md) (`lizard-mj sweep fig13|fig10 "
        "--trunk free`)."
    )
    return out


def _f(v, digits=3) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{digits}g}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--doc", type=Path, default=None, help="write this markdown file")
    ap.add_argument(
        "--optimum",
        type=Path,
        action="append",
        default=[],
        help="a finished `lizard-mj optimize --trunk free --out DIR` folder (repeatable)",
    )
    args = ap.parse_args()
    # each search's optimum.json, read once
    optima = [(f, json.loads((f / "optimum.json").read_text())) for f in args.optimum]
    lines = [
        "# The lizard carrying its own weight",
        "",
        "Written by `python experiments/free_trunk_study.py --doc docs/free_trunk.md`; every "
        'number below is from that run. The free trunk: `make_spec(trunk="free")` '
        "(lizard_mj/biomech/model.py), run by `lizard_mj.biomech.free.FreeSim` and "
        "`lizard-mj gait --trunk free`.",
        "",
        "## The ground model and why",
        "",
        f"* MuJoCo's own contacts: the floor and a sole box on each hind foot (the foot's length, "
        f"width and thickness, its ground face through the toe), elliptic friction cone, "
        f"torsional friction mu x half the foot's width. mu = {defaults.FREE_GROUND['mu']:g} "
        "by default (MuJoCo's own default; rough sand and rock are not slippery, and the "
        "paper's welded foot is the limit of large mu); `--mu` changes it.",
        f"* Contact time constant {defaults.FREE_GROUND['timeconst_s']:g} s "
        f"({defaults.FREE_GROUND['timeconst_s'] / FreeSim().dt:.0f} steps of the model's step), "
        "critically damped; its effect is measured below.",
        "* The trunk's three segments touch the floor too (a fall); the legs do not.",
        "* Every servo follows the rail's plan with the swing set-up; the hind legs are braced "
        "with the gains of the whole animal's inertia about each joint (they carry its weight: "
        "with the swing gains, a foot's own inertia, the ankles give way under it).",
        f"* A fall: the trunk's roll or pitch past {defaults.FREE_FALL_TILT_DEG:g} deg, or the "
        "trunk on the ground.",
        "",
    ]
    stand = standing.stand(FreeSim(), 0.2)
    lines += [
        "## Standing",
        "",
        f"Servos hold a standing posture on both hind feet, no residual servo: after 0.2 s the "
        f"feet's vertical force is {stand['vertical_force_N'] / stand['body_weight_N']:.6f} of "
        f"the weight ({stand['body_weight_N']:.4f} N), the least contact normal force "
        f"{stand['least_normal_force_N']:g} N, the largest tilt "
        f"{math.degrees(stand['tilt_max_rad']):.4f} deg, warnings {stand['warnings'] or 'none'}.",
        "",
        "## On the paper's rail",
        "",
        "| gait | slides' vertical force peak (BW) | roll / pitch moment RMS (N m) | Hicks RMS "
        "limit (N m) | stance pulled | Fz min / max (BW) | mu needed (median) | twist / patch | "
        "feet's impulse / m g T (between touch-downs) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name in PRESETS:
        r = rail_row(name)
        print("rail", r)
        lines.append(
            f"| {name} | {_f(r['vertical_bw_peak'])} | {_f(r['roll_rms'])} / {_f(r['pitch_rms'])} "
            f"| {_f(r['moment_limit'])} | {r['pulling']:.0%} | {_f(r['fz_min'])} / "
            f"{_f(r['fz_max'])} | {_f(r['mu_median'])} | {_f(r['twist'])} | "
            f"{_f(r['impulse'])} ({_f(r['impulse_between'])}) |"
        )
    lines += [
        "",
        "The feet's impulse counts the touch-downs' impacts; between them the ground pulls. "
        "The slides take the rest: feet and slides together give m g T (tests/test_loads.py).",
        "",
        "## On the free trunk, residual servos scaled",
        "",
        "| gait | residuals x | fell | contact share (duty) | Fz max (BW) | feet's impulse / m g T "
        "| residual's impulse / m g T | residual vertical peak (BW, within Hicks?) | pitch RMS / "
        "limit (N m) | speed (m/s) | trunk roll / pitch / height range | Eq 21 |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    sim = FreeSim()
    for name in PRESETS:
        for scale in SCALES:
            r = free_row(sim, name, scale)
            print("free", r)
            if r["fell"]:
                lines.append(
                    f"| {name} | {scale:g} | after {r['fell_after_periods']:.2f} periods: "
                    f"{r['reason']} |  |  |  |  |  |  |  |  |  |"
                )
                continue
            up = "no" if r["contact"] > 0 else "no: airborne, no contact in the last period"
            lines.append(
                f"| {name} | {scale:g} | {up} | {r['contact']:.1%} ({r['duty']:.1%}) | "
                f"{_f(r['fz_max'])} | {_f(r['impulse'])} | {_f(r['residual_impulse'])} | "
                f"{_f(r['vertical_bw_peak'])} ({_f(r['force_within'])}) | {_f(r['pitch_rms'])} / "
                f"{_f(r['moment_limit'])} | {_f(r['speed'])} | {_f(r['roll'])} / "
                f"{_f(r['pitch'])} deg / {_f(r['height'])} mm | {_f(r['cost'])} |"
            )
        un = free_study.unaided(sim, gait.preset(name))
        lines.append(
            f"| {name} | 0, {un['periods_run']} periods | strides kept: {un['strides_kept']}; "
            f"up {un['periods_up']:.2f} periods"
            + (f" ({un['fall_reason']})" if un["fell"] else "")
            + f", peak COM height {un['peak_height_mm']:.0f} mm |  |  |  |  |  |  |  |  |  |"
        )
    lines += [
        "",
        "## The ground model's settings, authors' gait, residuals x 1",
        "",
        "| setting | contact share | feet's impulse / m g T | residual vertical peak (BW) | "
        "Eq 21 |",
        "|---|---|---|---|---|",
    ]
    settings = {}
    for label, kw in (
        ("time constant 1e-4 s", {"contact_timeconst": 1e-4}),
        ("time constant 2e-4 s (default)", {}),
        ("time constant 4e-4 s", {"contact_timeconst": 4e-4}),
        ("mu 0.5", {"mu": 0.5}),
        ("mu 2", {"mu": 2.0}),
    ):
        r = free_row(FreeSim(**kw), "authors", 1.0)
        print(label, r)
        settings[label] = r
        if r["fell"]:
            lines.append(f"| {label} | fell after {r['fell_after_periods']:.2f} periods |  |  |  |")
            continue
        lines.append(
            f"| {label} | {r['contact']:.1%} | {_f(r['impulse'])} | {_f(r['vertical_bw_peak'])} | "
            f"{_f(r['cost'])} |"
        )
    if optima:
        lines += searches(optima)
        lines += softness(optima)
    lines += [
        "",
        "## What this says",
        "",
        "* The paper's gaits are not strides of a lizard that carries its weight. On the rail "
        "the welded feet are pulled on for most of their stance and the slides carry the "
        "weight; on real ground the same joint motions touch it for a few per cent of the "
        "period, and with the residual servos taken away the lizard keeps no stride: the "
        "authors' gait launches it into the air, the optimum's tips it over.",
        "* The outcome is not settled by the ground model at this step: between the contact "
        "time constants 1e-4 and 4e-4 s the feet's impulse goes from "
        f"{_f(settings['time constant 1e-4 s'].get('impulse'))} to "
        f"{_f(settings['time constant 4e-4 s'].get('impulse'))} m g T, and the friction "
        f"coefficient 0.5 or 2 gives {_f(settings['mu 0.5'].get('impulse'))} or "
        f"{_f(settings['mu 2'].get('impulse'))} (the table above). A gait that is a steady "
        "stride on this ground would show whether the model, not the gait, is the sensitive "
        "part.",
        *verdict(optima),
        "",
        "Versions: "
        + ", ".join(f"{k} {v}" for k, v in versions().items() if k in ("lizard_mj", "mujoco"))
        + ".",
        "",
    ]
    text = "\n".join(lines)
    if args.doc is not None:
        path = args.doc if args.doc.is_absolute() else ROOT / args.doc
        write_atomic(path, text)
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
