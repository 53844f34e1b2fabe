"""The free-trunk optimum's stride map: how much help its stride needs, and shooting for none.

Reads finished ``lizard-mj optimize --trunk free --out DIR`` folders and runs
:func:`lizard_mj.biomech.shooting.study` on each optimum (a section each): forward runs of
20 periods with the residual servos at 1 down to 0 times their gains; the least help that
keeps a steady stride;
Newton's method on the stride map there; continuation toward no residual; Newton with none;
the map's smoothness and the decay of a small change of the start. Writes one page
(``--doc``) and the studies' records (``--json``), and prints each stage.

Usage: python experiments/stride_map.py --optimum DIR [--optimum DIR ...] [--doc FILE]
       [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from lizard_mj.biomech import free_search, free_study, shooting
from lizard_mj.biomech.free import FreeSim
from lizard_mj.biomech.gait import GaitParams
from lizard_mj.errors import LizardInputError
from lizard_mj.jsonfile import read_json
from lizard_mj.outputs import write_atomic
from lizard_mj.records import versions


def _f(v, digits: int = 3) -> str:
    return "n/a" if v is None or not math.isfinite(v) else f"{v:.{digits}g}"


#: The Hicks thresholds' keys in a scan row and their short names.
HICKS = {
    "vertical_force_peak_within": "vertical",
    "roll_moment_rms_within": "roll",
    "pitch_moment_rms_within": "pitch",
    "yaw_moment_rms_within": "yaw",
}


#: A map whose gain at some size of change is this many times its gain at the smallest has a
#: jump there (a smooth map's gain is about the same at every small size).
JUMP_RATIO = 10.0


def _hicks(row: dict) -> str:
    return ", ".join(name for key, name in HICKS.items() if row["hicks"].get(key)) or "none"


#: A speed change over the last period (m/s) and a change of the feet's share of m g T from
#: the measured period to the last that say the stride has not settled.
SETTLED = {"speed_m_s": free_study.SETTLE_SPEED_M_S, "feet_share": free_study.SETTLE_TOL}


def settled_text(win: dict, one: dict) -> str:
    """Whether the search's measured stride is the steady one, from the 20-period run."""
    drift = one["speed_change_last_period_m_s"]
    moved = abs(win.get("feet_impulse_over_mgT", math.nan) - one["feet_impulse_over_mgT"])
    if abs(drift) <= SETTLED["speed_m_s"] and moved <= SETTLED["feet_share"]:
        return (
            f"The measured stride has settled: over the last period the speed changes by "
            f"{_f(drift)} m/s, and the feet's share is within {SETTLED['feet_share']:g} of it."
        )
    parts = []
    if moved > SETTLED["feet_share"]:
        parts.append(f"its feet's share moves by {_f(moved)} of m g T after the measured period")
    parts.append(
        f"the speed still changes by {_f(drift)} m/s a period at the end (the state's change "
        "over a period weighs a rate by the period, so a slow drift of the speed can pass as "
        "steady in the table above)"
    )
    return "The search's stride is not yet the steady one: " + "; ".join(parts) + "."


def section(rec: dict, params: GaitParams) -> list[str]:
    """The markdown section of one study record."""
    scan, win = rec["scan"], rec["search_window"]
    periods = rec["scan_settings"]["periods"]
    one = next(r for r in scan if r["residual_scale"] == 1.0)
    lines = [
        f"## `{' '.join(rec['search_command'])}`",
        "",
        f"Its optimum: Eq 21 {rec['search_cost_eq21']:.4g} N^2 m^2, each candidate measured "
        f"at its period {win['periods']}; this study {rec['wall_s']:.0f} s.",
        "",
        f"### Forward runs, {periods} periods, residual servos scaled",
        "",
        "The residual servos' gains (trunk height, roll, pitch, and the GRM yaw servo) times "
        "the scale; the same open-loop targets for every joint. *Change over the last "
        "period*: the scaled norm of the state's change over the last whole period (m and rad; "
        "rates times the period); a steady stride keeps both feet stepping every period and "
        f"changes less than {rec['scan_settings']['steady_closure']:g}.",
        "",
        "| residuals x | up (periods) | strides kept | change over the last period | feet's "
        "impulse / m g T | residuals' impulse / m g T | speed (m/s) | its change over the last "
        "period (m/s) | Hicks thresholds met |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in scan:
        if r["fell"]:
            lines.append(
                f"| {r['residual_scale']:g} | {r['periods_up']:.2f} ({r['fall_reason']}) | "
                f"{r['strides_kept']} | {_f(r['last_period_change'])} |  |  |  |  |  |"
            )
            continue
        lines.append(
            f"| {r['residual_scale']:g} | {r['periods_up']:.0f} | {r['strides_kept']} | "
            f"{_f(r['last_period_change'])} | {_f(r['feet_impulse_over_mgT'])} | "
            f"{_f(r['residual_impulse_over_mgT'])} | {_f(r['speed_m_s'])} | "
            f"{_f(r['speed_change_last_period_m_s'])} | {_hicks(r)} |"
        )
    lines += [
        "",
        f"The search measures the gait's period {win['periods']} with the residuals x 1: "
        f"there its feet carry {_f(win.get('feet_impulse_over_mgT'))} of m g T at "
        f"{_f(win.get('speed_m_s'))} m/s; after {periods} periods they carry "
        f"{_f(one.get('feet_impulse_over_mgT'))} at {_f(one.get('speed_m_s'))} m/s. Period "
        "by period, residuals x 1 (the feet's vertical impulse over m g T, the speed in m/s):",
        "",
        "| period | " + " | ".join(str(p["period"]) for p in rec["aided_by_period"]) + " |",
        "|---|" + "---|" * len(rec["aided_by_period"]),
        "| feet's impulse / m g T | "
        + " | ".join(_f(p["feet_impulse_over_mgT"]) for p in rec["aided_by_period"])
        + " |",
        "| speed (m/s) | " + " | ".join(_f(p["speed_m_s"]) for p in rec["aided_by_period"]) + " |",
        "",
        settled_text(win, one),
        "",
    ]
    least = rec["least_help_scale"]
    if least is None:
        lines += ["No scale keeps a steady stride: there is no orbit to shoot from.", ""]
        return lines
    row = next(r for r in scan if r["residual_scale"] == least)
    nl, fine = rec["newton_least_help"], rec["newton_least_help_fd_1e-6"]
    sm, dec, fo, un = rec["smoothness"], rec["decay"], rec["follow"], rec["newton_unaided"]
    st = rec["shooting_settings"]
    jumpy = max(e["gain_max"] for e in sm) / sm[0]["gain_max"]
    worst = max(sm, key=lambda e: e["gain_max"])
    if jumpy > JUMP_RATIO:
        smooth = (
            f"The map is not smooth at that orbit: at {worst['change']:g} the image moves "
            f"{jumpy:.0f} times as much per unit of change as at {sm[0]['change']:g}, a jump "
            f"of up to {_f(worst['gain_max'] * worst['change'])} (scaled): a contact that comes "
            "or goes between two nearby starts, which no Jacobian describes."
        )
    else:
        smooth = (
            f"Between changes of {sm[0]['change']:g} and {sm[-1]['change']:g} the map's gain "
            f"stays within a factor {jumpy:.1f} (no jump larger than the sizes tried)."
        )
    closed_here = nl["closure_history"][-1] < st["tol"]
    if fo["failed_at"] == least:
        cont = (
            f"Newton does not close the orbit at x {least:g} itself to the tolerance: there is "
            "no continuation toward no residual."
        )
    else:
        cont = (
            "Continuation toward no residual (steps from 0.005, halved down to 0.0005): closed "
            f"at the scales {', '.join(f'{v:g}' for v in fo['scales_closed'])}; the step to "
            f"{_f(fo['failed_at'])} stalls at closure {_f(fo['failed_closure'])} "
            f"({fo['map_evaluations']} periods simulated, {fo['wall_s']:.0f} s)."
        )
    if math.isinf(un["closure_history"][0]):
        unaided = (
            f"With no residual at all, from the orbit at x {un['from_scale']:g}, the lizard "
            "falls within one period: there is no Newton step to take."
        )
    else:
        unaided = (
            f"Newton with no residual at all, from the orbit at x {un['from_scale']:g}: closure "
            + " -> ".join(_f(c) for c in un["closure_history"])
            + "."
        )
    found = un["closure_history"][-1] < st["tol"]
    lightest = min(
        (r for r in scan if r["residual_scale"] in rec["steady_scales"]),
        key=lambda r: abs(r["residual_impulse_over_mgT"]),
    )
    lines += [
        "### Shooting",
        "",
        f"The least help that keeps a steady stride: residuals x {least:g}; the residual "
        f"servos then carry {_f(row['residual_impulse_over_mgT'])} of m g T and the feet "
        f"{_f(row['feet_impulse_over_mgT'])}.",
        "",
        f"* Newton's method on P(z) - z there (forward-difference step {st['fd_step']:g}, "
        f"trust region {st['max_step']:g}, tolerance {st['tol']:g}): closure "
        + " -> ".join(_f(c) for c in nl["closure_history"])
        + f" ({'closed' if closed_here else 'not closed'}); largest multipliers of that "
        "Jacobian "
        + ", ".join(_f(v) for v in nl["multipliers_abs_top"])
        + "; with the step 1e-6 "
        + ", ".join(_f(v) for v in fine["multipliers_abs_top"])
        + (
            " (across the jumps below these are not the orbit's Floquet multipliers)."
            if jumpy > JUMP_RATIO
            else " (the orbit's Floquet multipliers where the two agree)."
        ),
        "* "
        + smooth
        + " Image change over start change (median / largest of 6 random changes): "
        + "; ".join(f"{e['change']:g}: {_f(e['gain_median'])} / {_f(e['gain_max'])}" for e in sm)
        + ".",
        f"* Forward, a change of 1e-6 of the start {'dies out' if dec and dec[-1] < 1 else 'grows'}"
        ": stride after stride it is " + ", ".join(_f(v) for v in dec) + " times its size.",
        "* " + cont,
        "* " + unaided,
        "",
        "### What this says",
        "",
        f"* With the residual servos at {least:g} of their gains the optimum keeps a steady "
        f"stride, and those servos still carry {_f(row['residual_impulse_over_mgT'])} of its "
        "weight over the period. Below that the stride is lost (a foot stops stepping, the "
        "lizard slows, or the trunk tips over).",
        f"* Of the steady strides (residuals x {', '.join(f'{v:g}' for v in rec['steady_scales'])})"
        f", the one that leaves the least of the weight to the residual servos is at x "
        f"{lightest['residual_scale']:g}: they carry {_f(lightest['residual_impulse_over_mgT'])}"
        f" of m g T, the feet {_f(lightest['feet_impulse_over_mgT'])}; its Hicks thresholds "
        f"met: {_hicks(lightest)}.",
        "* "
        + (
            "Shooting finds an unaided orbit."
            if found
            else "Shooting finds no unaided orbit near it"
            + (
                ": the stride map jumps where a sole's contact comes or goes, so Newton "
                "stalls at the size of the jumps."
                if jumpy > JUMP_RATIO
                else "."
            )
            + " A stride that carries itself needs a stance that stays down (no grazing "
            "contact), or a balance feedback whose torque counts in Eq 21."
        ),
        "",
        f"The gait's parameters: {json.dumps(params.as_dict())}.",
        "",
    ]
    return lines


def summary(records: list[dict]) -> list[str]:
    """One row a search: its measured period, the 20-period run, the help, shooting unaided."""
    out = [
        "| search's measured period | Eq 21 (N^2 m^2) | feet's impulse / m g T, measured / "
        "20th period | speed change over the 20th (m/s) | least help (residuals x) | "
        "no residual: up (periods), strides | Newton's closure, no residual |",
        "|---|---|---|---|---|---|---|",
    ]
    for rec in records:
        win = rec["search_window"]
        one = next(r for r in rec["scan"] if r["residual_scale"] == 1.0)
        zero = next(r for r in rec["scan"] if r["residual_scale"] == 0.0)
        un = rec.get("newton_unaided", {}).get("closure_history")
        out.append(
            f"| {win['periods']} | {rec['search_cost_eq21']:.4g} | "
            f"{_f(win.get('feet_impulse_over_mgT'))} / {_f(one.get('feet_impulse_over_mgT'))} | "
            f"{_f(one.get('speed_change_last_period_m_s'))} | {_f(rec['least_help_scale'])} | "
            f"{zero['periods_up']:.2f}, {zero['strides_kept']} | "
            + (
                "n/a (no steady stride to start from)"
                if un is None
                else " -> ".join(_f(c) for c in un)
                if math.isfinite(un[0])
                else "falls in a period"
            )
            + " |"
        )
    return [*out, ""]


def _load(folder: Path) -> tuple[dict, GaitParams]:
    """A free-trunk search's optimum.json and its gait."""
    best = read_json(folder / "optimum.json", "the optimum")
    if best.get("trunk") != "free":
        raise LizardInputError(f"{folder} is not a free-trunk search (trunk {best.get('trunk')})")
    return best, GaitParams.from_mapping(best["params"])  # with its period_s, if searched


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--optimum",
        type=Path,
        action="append",
        required=True,
        help="an optimize --trunk free folder (repeatable: a section each)",
    )
    ap.add_argument("--doc", type=Path, default=None, help="write this markdown file")
    ap.add_argument("--json", type=Path, default=None, help="write the studies' records here")
    a = ap.parse_args()
    try:
        searches = [(f, *_load(f)) for f in a.optimum]
    except LizardInputError as exc:
        print(f"stride_map: {exc}", file=sys.stderr)
        sys.exit(2)
    t0 = time.perf_counter()
    lines = [
        "# The free-trunk optimum's stride map",
        "",
        "Written by `python experiments/stride_map.py "
        + " ".join(f"--optimum {f}" for f in a.optimum)
        + " --doc docs/free_trunk_orbit.md`; every number below is from that run. The gaits: "
        "the optima of the `lizard-mj optimize --trunk free` searches named in each section "
        "(docs/free_trunk.md has the first); the tools: `lizard_mj.biomech.shooting`.",
        "",
    ]
    records, sections = [], []
    for folder, best, params in searches:
        rec = shooting.study(
            FreeSim(**free_search.sim_options(best)),
            params,
            progress=lambda s: print(f"{time.perf_counter() - t0:7.1f} s  {s}"),
        )
        rec["optimum"] = str(folder)
        rec["search_command"] = best.get("command") or ["(not recorded)"]
        rec["search_cost_eq21"] = best["cost_eq21"]
        rec["params"] = params.as_dict()
        records.append(rec)
        sections += section(rec, params)
    lines += summary(records) + sections
    lines += ["Versions: " + ", ".join(f"{k} {v}" for k, v in versions().items()) + ".", ""]
    text = "\n".join(lines)
    if a.json:
        blob = {"studies": records, "versions": versions()}
        write_atomic(a.json, json.dumps(blob, indent=1, default=float) + "\n")
    if a.doc:
        write_atomic(a.doc, text)
    else:
        print(text)


if __name__ == "__main__":
    main()
