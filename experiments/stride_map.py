"""The free-trunk optimum's stride map: how much help its stride needs, and shooting for none.

Reads a finished ``lizard-mj optimize --trunk free --out DIR`` folder and runs
:func:`lizard_mj.biomech.shooting.study` on its optimum: forward runs of 20 periods with the
residual servos at 1 down to 0 times their gains; the least help that keeps a steady stride;
Newton's method on the stride map there; continuation toward no residual; Newton with none;
the map's smoothness and the decay of a small change of the start. Writes one page
(``--doc``) and the study's record (``--json``), and prints each stage.

Usage: python experiments/stride_map.py --optimum DIR [--doc FILE] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from lizard_mj.biomech import shooting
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


def _hicks(row: dict) -> str:
    return ", ".join(name for key, name in HICKS.items() if row["hicks"].get(key)) or "none"


def page(rec: dict, folder: Path, params: GaitParams) -> str:
    """The markdown page of one study record."""
    scan, win = rec["scan"], rec["search_window"]
    periods = rec["scan_settings"]["periods"]
    one = next(r for r in scan if r["residual_scale"] == 1.0)
    lines = [
        "# The free-trunk optimum's stride map",
        "",
        f"Written by `python experiments/stride_map.py --optimum {folder} --doc "
        "docs/free_trunk_orbit.md`; every number below is from that run "
        f"({rec['wall_s']:.0f} s). The gait: the optimum of `{' '.join(rec['search_command'])}`"
        f" (Eq 21 {rec['search_cost_eq21']:.4g} N^2 m^2; docs/free_trunk.md); the tools: "
        "`lizard_mj.biomech.shooting`.",
        "",
        f"## Forward runs, {periods} periods, residual servos scaled",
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
        "The search's stride is not yet the steady one: its measured period is still on the way, "
        "and at 20 periods the speed still drifts (the table above: the state's change over a "
        "period weighs a rate by the period, so a slow drift of the speed passes as steady).",
        "",
    ]
    least = rec["least_help_scale"]
    if least is None:
        lines += ["No scale keeps a steady stride: there is no orbit to shoot from.", ""]
        return "\n".join(lines)
    row = next(r for r in scan if r["residual_scale"] == least)
    nl, fine = rec["newton_least_help"], rec["newton_least_help_fd_1e-6"]
    sm, dec, fo, un = rec["smoothness"], rec["decay"], rec["follow"], rec["newton_unaided"]
    st = rec["shooting_settings"]
    jump = max(sm, key=lambda e: e["gain_max"] * e["change"])
    lines += [
        "## Shooting",
        "",
        f"The least help that keeps a steady stride: residuals x {least:g}; the residual "
        f"servos then carry {_f(row['residual_impulse_over_mgT'])} of m g T and the feet "
        f"{_f(row['feet_impulse_over_mgT'])}.",
        "",
        f"* Newton's method on P(z) - z there (forward-difference step {st['fd_step']:g}, "
        f"trust region {st['max_step']:g}, tolerance {st['tol']:g}): closure "
        + " -> ".join(_f(c) for c in nl["closure_history"])
        + "; largest multipliers of that Jacobian "
        + ", ".join(_f(v) for v in nl["multipliers_abs_top"])
        + "; with the step 1e-6 "
        + ", ".join(_f(v) for v in fine["multipliers_abs_top"])
        + ".",
        "* The map is not smooth at that orbit. Image change over start change (median / "
        "largest of 6 random changes): "
        + "; ".join(f"{e['change']:g}: {_f(e['gain_median'])} / {_f(e['gain_max'])}" for e in sm)
        + f". At {jump['change']:g} the image jumps by up to "
        f"{_f(jump['gain_max'] * jump['change'])} (scaled), a contact that comes or goes "
        "between two nearby starts: no Jacobian describes the map across it, and the two "
        "steps' multipliers above disagree.",
        "* Forward, the orbit is stable: a change of 1e-6 of the start is, stride after "
        "stride, " + ", ".join(_f(v) for v in dec) + " times its size.",
        f"* Continuation toward no residual (steps from 0.005, halved down to 0.0005): closed "
        f"at the scales {', '.join(f'{s:g}' for s in fo['scales_closed'])}; the step to "
        f"{_f(fo['failed_at'])} stalls at closure {_f(fo['failed_closure'])} "
        f"({fo['map_evaluations']} periods simulated, {fo['wall_s']:.0f} s).",
        f"* Newton with no residual at all, from the orbit at x {un['from_scale']:g}: closure "
        + " -> ".join(_f(c) for c in un["closure_history"])
        + ".",
        "",
        "## What this says",
        "",
        f"* With the residual servos at {least:g} of their gains the optimum keeps a steady "
        f"stride, and those servos still carry {_f(row['residual_impulse_over_mgT'])} of its "
        "weight over the period: a softer servo lets the trunk sink until it pulls as much. "
        "Below that the stride is lost (a foot stops stepping, or the trunk tips over).",
        "* Shooting finds no unaided orbit near it: the stride map jumps where the sole's "
        "contact comes or goes, so Newton stalls at the size of the jumps and the orbit "
        "cannot be followed to no residual. A stride that carries itself needs a stance that "
        "stays down (no grazing contact), or a balance feedback whose torque counts in Eq 21.",
        "",
        f"The gait's parameters: {json.dumps(params.as_dict())}.",
        "",
        "Versions: " + ", ".join(f"{k} {v}" for k, v in versions().items()) + ".",
        "",
    ]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--optimum", type=Path, required=True, help="an optimize --trunk free folder")
    ap.add_argument("--doc", type=Path, default=None, help="write this markdown file")
    ap.add_argument("--json", type=Path, default=None, help="write the study's record here")
    a = ap.parse_args()
    try:
        best = read_json(a.optimum / "optimum.json", "the optimum")
        if best.get("trunk") != "free":
            raise LizardInputError(
                f"{a.optimum} is not a free-trunk search (trunk {best.get('trunk')})"
            )
        params = GaitParams(**best["params"])
        if best.get("free_period"):
            params = params.with_period(best["period_s"])
    except LizardInputError as exc:
        print(f"stride_map: {exc}", file=sys.stderr)
        sys.exit(2)
    t0 = time.perf_counter()
    rec = shooting.study(
        FreeSim(), params, progress=lambda s: print(f"{time.perf_counter() - t0:7.1f} s  {s}")
    )
    rec["optimum"] = str(a.optimum)
    rec["search_command"] = best.get("command") or ["(not recorded)"]
    rec["search_cost_eq21"] = best["cost_eq21"]
    rec["params"] = params.as_dict()
    rec["versions"] = versions()
    text = page(rec, a.optimum, params)
    if a.json:
        write_atomic(a.json, json.dumps(rec, indent=1, default=float) + "\n")
    if a.doc:
        write_atomic(a.doc, text)
    else:
        print(text)


if __name__ == "__main__":
    main()
