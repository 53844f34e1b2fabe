"""The free lizard with no residual servo: a compliant stance, and a search for a stride.

Reads a finished ``lizard-mj optimize --trunk free --out DIR`` (its optimum is the start),
shows where the weight goes in its planned stance (the toe's height and the feet's force),
runs :func:`lizard_mj.biomech.unaided_search.search` (CMA-ES over Table 4 and the hind legs'
stance stiffness and depth, with ``--sweep-phase`` also the phase of their fore-aft sweep,
with ``--balance stance|swing|all|kp`` also those gains of a balance feedback through the hind
legs, every candidate with the residual servos taken away), and runs
the best gait longer with and without its stance. Writes one page (``--doc``) and the
records (``--json``); every number on the page is from this run.

Usage: python experiments/compliant_stance.py --optimum DIR [--budget N] [--periods N]
       [--check-periods N] [--sweep-phase] [--balance stance|swing|all|kp] [--doc FILE]
       [--json FILE]
       python experiments/compliant_stance.py --from-json FILE [--doc FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import pages
from pages import fmt as _f

from lizard_mj.biomech import free_search, free_study, unaided_search
from lizard_mj.biomech.balance import GAIN_SETS, Balance
from lizard_mj.biomech.compliant import Stance
from lizard_mj.biomech.free import FreeSim
from lizard_mj.biomech.gait import GaitParams
from lizard_mj.biomech.model import compile_model
from lizard_mj.biomech.optimize import param_bounds
from lizard_mj.errors import LizardInputError
from lizard_mj.mjutil import quiet_mujoco
from lizard_mj.records import versions

#: The stance the search starts from: a tenth of the braced gains, the toe 0.1 mm in.
START = Stance(stiffness=0.1, depth_m=1e-4)
#: A planned stance in which the toe touches the floor less than this share of the time skims.
SKIM_SHARE = 0.2
#: Periods the best gait, and the start, run with no residual servo after the search.
CHECK_PERIODS = 30


def skim(sim: FreeSim, params: GaitParams) -> dict:
    """The search's optimum, residuals x 1, last period: the planned-stance toe and its force."""
    plan, k0, qpos, qvel = sim.start_state(params)
    run = sim.run_from(plan, k0, qpos, qvel, params, residual_scale=1.0)
    w, n = run.window, sim.rail.n_period
    planned = plan.stance[(k0 + np.arange(w.start, w.stop)) % n]
    out = {}
    for i, side in enumerate(("left", "right")):
        s = planned[:, i]
        toe = run.toe[w][s, i, 2]
        touch = run.stance[w][s, i]
        out[side] = {
            "planned_stance_share": float(s.mean()),
            "touching_share_of_planned": float(touch.mean()),
            "toe_height_median_mm": float(np.median(toe) * 1e3),
            "toe_height_max_mm": float(toe.max() * 1e3),
        }
    out["rows"] = unaided_search.period_rows(sim, run)[-1:]
    return out


def row_table(rows: list[dict]) -> list[str]:
    """Markdown rows, a period each (the ground's push and the toe's slip where recorded)."""
    slip = bool(rows) and "toe_slip_m_s" in rows[0]
    out = [
        "| period | feet's impulse / m g T | speed (m/s) | trunk height range (mm) | roll / "
        "pitch range (deg) | contact share | Fz max (BW) | Eq 21 (N^2 m^2) |"
        + (" ground's push (m/s) | toe's slip (m/s, median in contact) |" if slip else ""),
        "|---|---|---|---|---|---|---|---|" + ("---|---|" if slip else ""),
    ]
    for r in rows:
        out.append(
            f"| {r['period']} | {_f(r['feet_impulse_over_mgT'])} | {_f(r['speed_m_s'])} | "
            f"{_f(r['height_range_mm'])} | {_f(r['roll_range_deg'], 2)} / "
            f"{_f(r['pitch_range_deg'], 2)} | {_f(r['contact_share'], 2)} | "
            f"{_f(r['fz_max_bw'])} | {_f(r['cost_eq21'])} |"
            + (
                f" {_f(r['ground_push_m_s'])} | "
                f"{'-' if r['toe_slip_m_s'] is None else _f(r['toe_slip_m_s'])} |"
                if slip
                else ""
            )
        )
    return out


def run_summary(
    sim: FreeSim, params: GaitParams, stance: Stance, periods: int, balance=None
) -> dict:
    """An unaided run of ``periods``: how long it stays up, strides kept, its period rows.

    ``balance`` (a :class:`~lizard_mj.biomech.balance.Balance` mapping or None): the
    feedback it runs with.
    """
    fed = None if balance is None else Balance(**balance)
    run = unaided_search.unaided_run(sim, params, stance, periods, fed)
    return {
        "stance": stance.as_dict(),
        **free_study.unaided_record(sim, run, periods),
        "rows": unaided_search.period_rows(sim, run),
        "warnings": run.warnings,
    }


def verdict(longer: dict, braced: dict) -> str:
    """What the compliant stance's longer run says, from its numbers."""
    rows = longer["rows"]
    if not rows:
        return (
            f"* The search's best gait falls within its first period with no residual servo "
            f"(the braced stance: up {_f(braced['periods_up'])} periods)."
        )
    share = float(np.mean([r["contact_share"] for r in rows]))
    peak = max(r["fz_max_bw"] for r in rows)
    speeds = [r["speed_m_s"] for r in rows]
    gain = "more than" if longer["strides_kept"] > braced["strides_kept"] else "no more than"
    last = rows[-1]
    steady = (
        longer["strides_kept"] >= longer["periods_run"]
        and abs(last["feet_impulse_over_mgT"] - 1.0) <= free_study.SETTLE_TOL
        and len(speeds) > 1
        and abs(speeds[-1] - speeds[-2]) <= free_study.SETTLE_SPEED_M_S
    )
    return (
        f"* With the compliant, pressed stance the search's gait keeps "
        f"{longer['strides_kept']} strides with no residual servo at all, {gain} the same gait "
        f"braced ({braced['strides_kept']}). Its feet touch the floor {_f(share, 2)} of the "
        f"time (mean of its periods), their largest force is {_f(peak)} body weights, and its "
        + (
            f"speed goes from {_f(speeds[0])} to {_f(speeds[-1])} m/s. "
            if len(speeds) > 1
            else f"speed over its one whole period is {_f(speeds[0])} m/s. "
        )
        + (
            "That is a steady stride: both feet step every period, the last period's feet "
            "carry m g T within 1 % and its speed has settled."
            if steady
            else "That is no steady stride (both feet stepping every period, m g T within 1 % "
            "and the speed settled); what would make one: a stance whose toe stands still on "
            "the floor while it touches, and a balance the legs keep (a feedback whose torque "
            "counts in Eq 21)."
        )
    )


def page(rec: dict, command: str) -> str:
    sk, res = rec["skim"], rec["search"]
    longer, braced = rec["best_unaided"], rec["best_braced"]
    start = rec["start_unaided"]
    st = res["stance"]
    left = sk["left"]
    ok = [r for r in longer["rows"] if abs(r["feet_impulse_over_mgT"] - 1) <= 0.2]
    lines = [
        "# The free lizard with no residual servo: a compliant stance"
        + (", its sweep timed" if rec.get("sweep") else ""),
        "",
        f"Written by `{command}`; every number below is from that run (its wall time "
        f"{rec['wall_s']:.0f} s). Tools: `lizard_mj.biomech.compliant` and "
        "`lizard_mj.biomech.unaided_search`.",
        "",
        "## Where the weight goes in the planned stance",
        "",
        f"The start is the optimum of `{' '.join(rec['optimum_command'])}`. Run with its "
        "residual servos (x 1), over its last period the plan has the left foot in stance "
        f"{_f(100 * left['planned_stance_share'])} % of the time; in that stance the toe "
        f"stands {_f(left['toe_height_median_mm'])} mm above the floor (median; at most "
        f"{_f(left['toe_height_max_mm'])} mm) and touches it "
        f"{_f(100 * left['touching_share_of_planned'])} % of the planned stance"
        + (
            ". The plan puts the toe on the floor and the braced servos hold it there, so the "
            "foot skims the floor with no force: the feet carry the weight by the impacts of "
            "their touch-downs"
            if left["touching_share_of_planned"] < SKIM_SHARE
            else ""
        )
        + f" (Fz max {_f(sk['rows'][0]['fz_max_bw'])} BW, contact share "
        f"{_f(sk['rows'][0]['contact_share'], 2)}). Taken away the residual servos, it stays "
        f"up {_f(start['periods_up'])} of {start['periods_run']} periods "
        f"({start['fall_reason'] or 'to the end'}), strides kept: {start['strides_kept']}.",
        "",
        "## A compliant, pressed stance",
        "",
        "`lizard_mj.biomech.compliant.Stance`: while the plan has a foot in stance its leg's "
        "servos keep a share of their gains (`stiffness`) and the stance ankle plans the toe "
        "`depth_m` below the floor"
        + (
            "; `sweep_phase` turns the phase of the hind legs' fore-aft sweep (hip z) against "
            "the stance the hip x and knee make (touch-down timing)"
            if rec.get("sweep")
            else ""
        )
        + ". The search: CMA-ES over the nine Table 4 parameters, "
        "log10 of the stiffness and the depth"
        + (" and the sweep phase" if rec.get("sweep") else "")
        + (
            f" and the {rec['balance_gains']} gains of a balance feedback through the hind legs "
            f"(`lizard_mj.biomech.balance`; from zero, within {_f(rec['balance_box'])} of each "
            "gain's scale; its torques are joint torques)"
            if rec.get("balance_gains")
            else ""
        )
        + ", every candidate run with no residual servo for "
        f"{res['settings']['periods']} periods from the rail's state and scored (module "
        "docstring of `lizard_mj.biomech.unaided_search`) on the strides it keeps and, period "
        "by period, the feet's impulse against m g T, the speed against 4 m/s, and the "
        f"trunk's height and tilt ranges; {res['evaluations']} evaluations in "
        f"{res['settings'].get('restarts', 1)} independent runs (seeds from "
        f"{res['settings']['seed']}; their best scores "
        + ", ".join(_f(v) for v in res["restart_best_scores"])
        + f"), "
        f"{res['wall_s']:.0f} s, from stiffness "
        f"{rec['start_stance']['stiffness']:g} and depth "
        f"{1e3 * rec['start_stance']['depth_m']:g} mm.",
        "",
        f"Its best: stiffness {_f(st['stiffness'])} of the braced gains, the toe "
        f"{_f(st['depth_m'] * 1e3)} mm into the floor"
        + (
            f", the sweep turned by {_f(math.degrees(st.get('sweep_phase', 0.0)))} deg"
            if rec.get("sweep")
            else ""
        )
        + (
            ", the feedback "
            + ", ".join(f"{g} {_f(v)}" for g, v in res["balance"].items() if g != "tick_s" and v)
            if res.get("balance")
            else ""
        )
        + f", score {_f(res['best']['score'])}. Run "
        f"{longer['periods_run']} periods with no residual servo it stays up "
        f"{_f(longer['periods_up'])} periods ({longer['fall_reason'] or 'to the end'}), "
        f"strides kept: {longer['strides_kept']}; in {len(ok)} of its "
        f"{len(longer['rows'])} whole periods the feet carry m g T within 20 %. Period by "
        "period:",
        "",
        *row_table(longer["rows"]),
        "",
        "The same gait with the braced stance (stiffness 1, toe on the floor"
        + ("; its sweep phase kept" if rec.get("sweep") else "")
        + "): up "
        f"{_f(braced['periods_up'])} periods ({braced['fall_reason'] or 'to the end'}), "
        f"strides kept: {braced['strides_kept']}.",
        "",
        "## What this says",
        "",
        (
            "* The plan's stance carries no weight on the free trunk: the toe is planned on "
            "the floor and held there, so force comes only from the touch-downs' impacts."
            if left["touching_share_of_planned"] < SKIM_SHARE
            else "* The start's planned stance keeps its foot on the floor."
        )
        + (
            f" With the residual servos taken away it falls after {_f(start['periods_up'])} "
            "periods."
            if start["fell"]
            else ""
        ),
        verdict(longer, braced),
        *([why] if (why := pages.skid(longer["rows"])) else []),
        "",
        f"The gait: {json.dumps(res['params'])}; its stance: {json.dumps(st)}.",
        "",
        "Versions: " + ", ".join(f"{k} {v}" for k, v in rec["versions"].items()) + ".",
        "",
    ]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--optimum", type=Path, help="an optimize --trunk free folder")
    ap.add_argument(
        "--budget",
        type=int,
        default=unaided_search.UNAIDED_SEARCH["budget"],
        help="CMA-ES evaluations (default %(default)s)",
    )
    ap.add_argument(
        "--periods",
        type=int,
        default=unaided_search.UNAIDED_SEARCH["periods"],
        help="periods a candidate runs, scored (default %(default)s)",
    )
    ap.add_argument(
        "--check-periods",
        type=int,
        default=CHECK_PERIODS,
        help="periods the best gait runs afterwards (default %(default)s)",
    )
    ap.add_argument(
        "--sweep-phase",
        action="store_true",
        help="search the phase of the hind legs' fore-aft sweep too (rad, default: Table 3's)",
    )
    ap.add_argument(
        "--balance",
        choices=tuple(GAIN_SETS),
        default=None,
        help="search these gains of a balance feedback with the gait (default: no feedback)",
    )
    ap.add_argument("--doc", type=Path, default=None, help="write this markdown file")
    ap.add_argument("--json", type=Path, default=None, help="write the records here")
    ap.add_argument(
        "--from-json",
        type=Path,
        default=None,
        help="write the page of a saved record (--json of an earlier run) without running",
    )
    a = ap.parse_args()
    if a.from_json is not None:
        pages.rerender("compliant_stance", a.from_json, a.doc, page)
        return
    try:
        if a.optimum is None:
            raise LizardInputError("--optimum DIR is needed (or --from-json FILE)")
        if a.budget < 1 or not 2 <= a.periods <= 1000 or not 2 <= a.check_periods <= 1000:
            raise LizardInputError("budget must be >= 1 and periods in [2, 1000]")
        best = pages.free_optimum(a.optimum)
        params = GaitParams.from_mapping(best["params"])
    except LizardInputError as exc:
        print(f"compliant_stance: {exc}", file=sys.stderr)
        sys.exit(2)
    quiet_mujoco()
    t0 = time.perf_counter()
    sim = FreeSim(**free_search.sim_options(best))
    settings = {**unaided_search.UNAIDED_SEARCH, "budget": a.budget, "periods": a.periods}
    rec = {"optimum": str(a.optimum), "optimum_command": best.get("command") or ["?"]}
    rec["skim"] = skim(sim, params)
    rec["start_unaided"] = run_summary(sim, params, Stance(), a.check_periods)
    rec["start_stance"] = START.as_dict()
    if a.sweep_phase:
        rec["sweep"] = True
    names = GAIN_SETS[a.balance] if a.balance else ()
    if names:
        rec["balance_gains"], rec["balance_box"] = a.balance, unaided_search.BALANCE_BOX
    try:
        res = unaided_search.search(
            sim,
            params,
            START,
            param_bounds(compile_model()),
            settings,
            progress=lambda e, f: print(
                f"{time.perf_counter() - t0:7.1f} s  {e:5d} evaluations, best score {f:.4g}",
                flush=True,
            ),
            sweep=a.sweep_phase,
            balance=names,
        )
    except LizardInputError as exc:
        print(f"compliant_stance: {exc}", file=sys.stderr)
        sys.exit(2)
    rec["search"] = res
    fed = res["balance"]  # the feedback, if searched, runs in both
    rec["best_unaided"] = run_summary(sim, res["params"], res["stance"], a.check_periods, fed)
    braced = Stance(sweep_phase=res["stance"].sweep_phase)  # the gait's timing kept
    rec["best_braced"] = run_summary(sim, res["params"], braced, a.check_periods, fed)
    rec["versions"] = versions()
    rec["wall_s"] = time.perf_counter() - t0
    res["stance"], res["params"] = res["stance"].as_dict(), res["params"].as_dict()
    given = unaided_search.UNAIDED_SEARCH
    rec["command"] = (
        "python experiments/compliant_stance.py --optimum "
        + str(a.optimum)
        + (f" --budget {a.budget}" if a.budget != given["budget"] else "")
        + (f" --periods {a.periods}" if a.periods != given["periods"] else "")
        + (f" --check-periods {a.check_periods}" if a.check_periods != CHECK_PERIODS else "")
        + (" --sweep-phase" if a.sweep_phase else "")
        + (f" --balance {a.balance}" if a.balance else "")
    )
    text = page(rec, rec["command"] + (f" --doc {a.doc}" if a.doc else ""))
    pages.publish(rec, text, a.doc, a.json)


if __name__ == "__main__":
    main()
