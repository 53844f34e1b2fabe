"""The free lizard with no residual servo, balanced through its hind legs: a feedback searched.

Reads a finished ``lizard-mj optimize --trunk free --out DIR`` (its gait, braced stance) or,
with ``--compliant FILE``, the record of ``experiments/compliant_stance.py --json FILE`` (its
searched gait and compliant stance), and searches the gains of a
:class:`lizard_mj.biomech.balance.Balance` (CMA-ES in units of each gain's scale, bounded,
seeded) with the residual servos taken away: ``--gains stance`` the stance leg's seven (the
default), ``swing`` the swing leg's five (its foot placement), ``all`` the twelve, ``kp``
the seven proportional ones of both legs. The score of a run of ``--periods`` periods:
``(periods - strides kept) + (1 - periods up / periods)``: 0 when every stride is kept and
the lizard never falls. The start (no feedback) and the best
are each measured period by period (the feet's impulse, speed, contact, peak force, Eq 21
with the feedback's torques in it) from the run the search scored. Writes one page
(``--doc``) and the record (``--json``); every number on the page is from this run.

Usage: python experiments/balance_feedback.py --optimum DIR [--compliant FILE] [--budget N]
       [--periods N] [--tick S] [--seed N] [--sigma0 X] [--gains stance|swing|all|kp]
       [--doc FILE] [--json FILE]
       python experiments/balance_feedback.py --from-json FILE [--doc FILE]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import cma
import numpy as np
import pages
from pages import fmt as _f

from lizard_mj.biomech import free_search, free_study, unaided_search
from lizard_mj.biomech.balance import (
    GAIN_BOUND,
    GAIN_SETS,
    GAINS,
    STANCE_GAINS,
    SWING_GAINS,
    Balance,
)
from lizard_mj.biomech.compliant import Stance
from lizard_mj.biomech.free import FreeSim
from lizard_mj.biomech.gait import GaitParams
from lizard_mj.errors import LizardInputError
from lizard_mj.jsonfile import read_json
from lizard_mj.mjutil import quiet_mujoco
from lizard_mj.records import versions

#: CMA-ES population, and its initial step's default (in units of each gain's scale).
POPSIZE, SIGMA0 = 10, 0.5
_COUNT = {5: "five", 7: "seven", 12: "twelve"}


def score(unaided: dict) -> float:
    """The search's score of a run's unaided record (the module's text): 0 is every stride."""
    periods = unaided["periods_run"]
    return (periods - unaided["strides_kept"]) + (1.0 - unaided["periods_up"] / periods)


def summary(sim: FreeSim, run, periods: int, balance: Balance | None) -> dict:
    """A run's record, its periods' rows and the feedback it ran with."""
    return {
        "balance": None if balance is None else balance.as_dict(),
        **free_study.unaided_record(sim, run, periods),
        "rows": unaided_search.period_rows(sim, run),
        "warnings": run.warnings,
    }


def search(
    sim, run_with, periods: int, budget: int, tick: float, seed: int, sigma0, t0, names=GAINS
):
    """CMA-ES over the gains ``names`` (scaled) from zero, ``run_with(balance)`` a candidate's run.

    Returns the search's record and the records of the start's run (no feedback) and the
    best's, each run once.
    """
    opts = {"bounds": [-GAIN_BOUND, GAIN_BOUND], "seed": seed, "popsize": POPSIZE}
    es = cma.CMAEvolutionStrategy(np.zeros(len(names)), sigma0, {**opts, "verbose": -9})
    # the start, no feedback, counts: the search reports no worse
    without = summary(sim, run_with(None), periods, None)
    best_u, best_f, best = np.zeros(len(names)), score(without), None
    evals, history = 1, [[1, best_f]]
    while evals < budget and not es.stop():
        xs = es.ask()
        fs = []
        for u in xs:
            bal = Balance.from_scaled(u, names, tick)
            rec = summary(sim, run_with(bal), periods, bal)
            fs.append(score(rec))
            evals += 1
            if fs[-1] < best_f:
                best_f, best_u, best = fs[-1], np.asarray(u).copy(), rec
        es.tell(xs, fs)
        history.append([evals, best_f])
        print(f"{time.perf_counter() - t0:7.1f} s  {evals:4d} evaluations, best {best_f:.4g}")
    balance = Balance.from_scaled(best_u, names, tick)
    if best is None:  # no candidate beat the start: its run is the best's, zero gains
        best = {**without, "balance": balance.as_dict()}
    res = {
        "balance": balance.as_dict(),
        "score": best_f,
        "evaluations": evals,
        "sigma0": sigma0,
        **({} if names == STANCE_GAINS else {"gains": list(names)}),
        "stop": {k: str(v) for k, v in es.stop().items()},
        "history": history,
    }
    return res, without, best


def _row(label: str, r: dict) -> str:
    rows = r["rows"]
    kept = rows[: r["strides_kept"]] or rows
    mean = (lambda k: float(np.mean([x[k] for x in kept]))) if kept else (lambda k: math.nan)
    peak = max((x["fz_max_bw"] for x in rows), default=math.nan)
    last = rows[-1]["feet_impulse_over_mgT"] if rows else math.nan
    speed = f"{_f(rows[0]['speed_m_s'])} -> {_f(rows[-1]['speed_m_s'])}" if rows else "n/a"
    slip = [x["toe_slip_m_s"] for x in kept if x.get("toe_slip_m_s") is not None]
    return (
        f"| {label} | {r['strides_kept']} | {_f(r['periods_up'])} | {r['fall_reason'] or '-'} "
        f"| {_f(mean('contact_share'), 2)} | {_f(peak)} | {_f(last)} | {speed} "
        f"| {_f(mean('cost_eq21'))} |"
        + (
            f" {_f(mean('ground_push_m_s'))} | {_f(float(np.median(slip))) if slip else '-'} |"
            if rows and "ground_push_m_s" in rows[0]
            else ""
        )
    )


def searched(rec: dict) -> tuple[str, ...]:
    """The gains a record's search varied (a record without the key: the stance leg's)."""
    return tuple(rec["search"].get("gains", STANCE_GAINS))


def verdict(rec: dict) -> str:
    """What the search found, from its numbers."""
    none, best = rec["without"], rec["with"]
    names = searched(rec)
    gains = ", ".join(f"{g} {_f(best['balance'][g])}" for g in names)
    gain = best["strides_kept"] - none["strides_kept"]
    legs = "the stance legs" if names == STANCE_GAINS else "the hind legs"
    if not any(best["balance"][g] for g in names):
        return (
            f"* No feedback of this family does better than none: in "
            f"{rec['search']['evaluations']} evaluations (CMA-ES from zero gains, step "
            f"{_f(rec['search']['sigma0'])} of each gain's scale) none kept more strides, or as "
            f"many and stayed up longer, than the gait alone ({none['strides_kept']} strides of "
            f"{rec['periods']})."
        )
    return (
        f"* The searched feedback ({gains}; tick {_f(best['balance']['tick_s'])} s) keeps "
        f"{best['strides_kept']} strides of {rec['periods']} where the same gait without it "
        f"keeps {none['strides_kept']} ({'+' if gain >= 0 else ''}{gain})."
        + (
            " It keeps every stride it is run for."
            if best["strides_kept"] >= rec["periods"]
            else f" A feedback of this family through {legs} does not give this gait a steady "
            "stride."
        )
    )


def page(rec: dict, command: str) -> str:
    """The markdown page of a run's record."""
    names = searched(rec)
    pushes = "ground_push_m_s" in (rec["without"]["rows"] or [{}])[0]
    what = (
        "shifts the stance leg's hip and knee targets with the trunk's pitch, roll, height and "
        "speed every tick"
        if set(names) <= set(STANCE_GAINS)
        else "shifts the swing leg's hip targets with the trunk's pitch, roll and speed every "
        "tick, to place the foot for the next touch-down"
        if set(names) <= set(SWING_GAINS)
        else "shifts the hind legs' hip and knee targets every tick: the stance leg's with the "
        "trunk's pitch, roll, height and speed, the swing leg's hips with its pitch, roll and "
        "speed, to place the foot for the next touch-down"
        + ("" if any(g.endswith("_kd") for g in names) else " (in proportion to them alone)")
    )
    return "\n".join(
        [
            "# The free lizard balanced through its hind legs"
            + (": the swing foot placed" if names == SWING_GAINS else ""),
            "",
            f"`{command}` ({_f(rec['wall_s'])} s). The residual servos are taken away; a "
            f"feedback {what} (`lizard_mj.biomech.balance`), so its torques are joint "
            "torques, counted in Eq 21, and the ground is the only external force. "
            f"The gait: {rec['start']}.",
            "",
            f"CMA-ES over the {_COUNT[len(names)]} gains: {rec['search']['evaluations']} "
            "evaluations of "
            f"{rec['periods']} periods each, best score {_f(rec['search']['score'])} (0: every "
            "stride kept, never fallen).",
            "",
            "| run | strides kept | periods up | why it stopped | contact share (mean over the "
            "kept periods) | feet's peak vertical force (BW) | feet's impulse / m g T, last "
            "period | speed, first -> last period (m/s) | Eq 21 (N^2 m^2, mean over the kept "
            "periods) |"
            + (
                " ground's push (m/s a period, mean over the kept periods) | toe's slip (m/s, "
                "median of the kept periods' medians in contact) |"
                if pushes
                else ""
            ),
            "|---|---|---|---|---|---|---|---|---|" + ("---|---|" if pushes else ""),
            _row("no feedback", rec["without"]),
            _row("the searched feedback", rec["with"]),
            "",
            "## What this says",
            "",
            verdict(rec),
            *([why] if (why := pages.skid(rec["without"]["rows"])) else []),
            "",
            f"Versions: {', '.join(f'{k} {v}' for k, v in rec['versions'].items())}.",
            "",
        ]
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--optimum", type=Path, help="an optimize --trunk free --out DIR")
    ap.add_argument("--compliant", type=Path, help="a compliant_stance.py --json record")
    ap.add_argument("--budget", type=int, default=120, help="CMA-ES evaluations (default 120)")
    ap.add_argument("--periods", type=int, default=20, help="periods a run (default 20)")
    ap.add_argument("--tick", type=float, default=2.5e-4, help="feedback tick, s (2.5e-4)")
    ap.add_argument("--seed", type=int, default=1, help="CMA-ES seed (default 1)")
    ap.add_argument(
        "--sigma0", type=float, default=SIGMA0, help=f"CMA-ES step, gain scales ({SIGMA0})"
    )
    ap.add_argument(
        "--gains",
        choices=tuple(GAIN_SETS),
        default="stance",
        help="the gains searched: the stance leg's, the swing leg's or all (default stance)",
    )
    ap.add_argument("--doc", type=Path, help="write this markdown file")
    ap.add_argument("--json", type=Path, help="write the record here")
    ap.add_argument("--from-json", type=Path, help="write the page of a saved record, no run")
    a = ap.parse_args()
    if a.from_json is not None:
        pages.rerender("balance_feedback", a.from_json, a.doc, page)
        return
    try:
        if a.optimum is None:
            raise LizardInputError("--optimum DIR is needed (or --from-json FILE)")
        if a.budget < 1 or not 2 <= a.periods <= 1000:
            raise LizardInputError("budget must be >= 1 and periods in [2, 1000]")
        if not (math.isfinite(a.sigma0) and 0.0 < a.sigma0 <= GAIN_BOUND):
            raise LizardInputError(f"sigma0 must be in (0, {GAIN_BOUND:g}], got {a.sigma0:g}")
        Balance(tick_s=a.tick).validate()
        best = pages.free_optimum(a.optimum)
        params, stance = GaitParams.from_mapping(best["params"]), Stance()
        start = f"the optimum of {a.optimum}, braced"
        if a.compliant is not None:
            found = read_json(a.compliant, "the compliant-stance record")["search"]
            params = GaitParams.from_mapping(found["params"])
            stance = Stance(**found["stance"]).validate()
            start = f"the compliant-stance search's best of {a.compliant}, its stance"
    except (LizardInputError, KeyError, TypeError) as exc:
        print(f"balance_feedback: {exc}", file=sys.stderr)
        sys.exit(2)
    quiet_mujoco()
    t0 = time.perf_counter()
    sim = FreeSim(**free_search.sim_options(best))
    res, without, best = search(
        sim,
        lambda b: unaided_search.unaided_run(sim, params, stance, a.periods, b),
        a.periods,
        a.budget,
        a.tick,
        a.seed,
        a.sigma0,
        t0,
        GAIN_SETS[a.gains],
    )
    rec = {"optimum": str(a.optimum), "start": start, "periods": a.periods}
    rec["stance"], rec["params"] = stance.as_dict(), params.as_dict()
    rec["without"], rec["with"], rec["search"] = without, best, res
    rec["versions"] = versions()
    rec["wall_s"] = time.perf_counter() - t0
    rec["command"] = " ".join(
        ["python experiments/balance_feedback.py --optimum", str(a.optimum)]
        + ([f"--compliant {a.compliant}"] if a.compliant else [])
        + [f"--budget {a.budget} --periods {a.periods} --tick {a.tick:g} --seed {a.seed}"]
        + [f"--sigma0 {a.sigma0:g}"]
        + ([f"--gains {a.gains}"] if a.gains != "stance" else [])
    )
    text = page(rec, rec["command"] + (f" --doc {a.doc}" if a.doc else ""))
    pages.publish(rec, text, a.doc, a.json)


if __name__ == "__main__":
    main()
