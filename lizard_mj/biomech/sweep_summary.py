"""Summaries of the Fig 10 and Fig 13 sweeps: panel ratios, kept optima, trends."""

from __future__ import annotations

import math

import numpy as np

from lizard_mj.biomech.gait import (
    FREE_PERIOD_NAMES,
    PARAM_NAMES,
    PERIOD_PARAM,
)

LEG_PARAMS = PARAM_NAMES[4:]


#: Fig 13's quantities whose trend with amplitude :func:`fig13_trend` measures.
FIG13_TRENDS = (
    "stride_length_mm",
    "stride_duration_ms",
    "stride_frequency_hz",
    "duty_factor",
    "flight_share",
    "period_s",
    "speed_m_s",
    "cost_eq21",
)


def fig10_summary(rows: list[dict]) -> dict:
    """Per panel: cheapest point, mean cost, and how much each phase moves the cost.

    ``waist_phase_spread`` is the cost's range over the waist phase (max - min at a fixed
    tail phase), averaged over the tail phase; ``tail_phase_spread`` the other way round
    (N^2 m^2). The paper reads Fig 10 as "the waist motion matters more than the tail's".
    """
    by_panel: dict[tuple[float, float], list[dict]] = {}
    for r in rows:
        by_panel.setdefault((r["waist_amplitude_deg"], r["tail_amplitude_deg"]), []).append(r)
    panels = []
    for key, rs in sorted(by_panel.items()):
        ok = [r for r in rs if r["ok"]]
        if not ok:
            continue
        best = min(ok, key=lambda r: r["cost_eq21"])
        wp = sorted({r["waist_phase_rad"] for r in rs})
        tp = sorted({r["tail_phase_rad"] for r in rs})
        grid = np.full((len(wp), len(tp)), np.nan)
        for r in ok:
            grid[wp.index(r["waist_phase_rad"]), tp.index(r["tail_phase_rad"])] = r["cost_eq21"]
        with np.errstate(all="ignore"):
            w_spread = float(np.nanmean(np.nanmax(grid, 0) - np.nanmin(grid, 0)))
            t_spread = float(np.nanmean(np.nanmax(grid, 1) - np.nanmin(grid, 1)))
        panels.append(
            {
                "waist_amplitude_deg": key[0],
                "tail_amplitude_deg": key[1],
                "min_cost_eq21": best["cost_eq21"],
                "waist_phase_rad": best["waist_phase_rad"],
                "tail_phase_rad": best["tail_phase_rad"],
                "mean_cost_eq21": float(np.mean([r["cost_eq21"] for r in ok])),
                "waist_phase_spread": w_spread,
                "tail_phase_spread": t_spread,
                "failed": len(rs) - len(ok),
            }
        )
    costs = [r["cost_eq21"] for r in rows if r["ok"]]
    return {
        "failed": sum(not r["ok"] for r in rows),
        "cost_min": min(costs) if costs else math.nan,
        "cost_max": max(costs) if costs else math.nan,
        "panels": panels,
        **_fig10_dominance(panels),
    }


def _fig10_dominance(panels: list[dict]) -> dict:
    """Which of waist and tail moves the Fig 10 cost more (the paper: the waist).

    ``amplitude_effect``: the range of the panel mean cost over the waist amplitudes and over
    the tail amplitudes (N^2 m^2) and their ratio; ``phase_spread_top``: in the panel of the
    largest amplitudes, the cost's spread over the waist phase over that over the tail phase.
    """
    if not panels:
        return {"amplitude_effect": None, "phase_spread_top": None}

    def mean_over(key: str, val: float) -> float:
        vs = [p["mean_cost_eq21"] for p in panels if p[key] == val]
        return sum(vs) / len(vs)

    ranges = {}
    for key in ("waist_amplitude_deg", "tail_amplitude_deg"):
        means = [mean_over(key, a) for a in sorted({p[key] for p in panels})]
        ranges[key] = max(means) - min(means)
    w, t = ranges["waist_amplitude_deg"], ranges["tail_amplitude_deg"]
    top = max(panels, key=lambda p: (p["waist_amplitude_deg"], p["tail_amplitude_deg"]))
    return {
        "amplitude_effect": {
            "waist_range": w,
            "tail_range": t,
            "waist_over_tail": w / t if t > 0 else math.inf,
        },
        "phase_spread_top": {
            "waist_amplitude_deg": top["waist_amplitude_deg"],
            "tail_amplitude_deg": top["tail_amplitude_deg"],
            "waist_over_tail": top["waist_phase_spread"] / top["tail_phase_spread"],
        },
    }


def best_per_amplitude(rows: list[dict]) -> list[dict]:
    """Of each amplitude's searches (one per pass), the one with the lowest objective.

    In amplitude order; an amplitude none of whose searches ran keeps its last failed row.
    """
    by: dict[float, list[dict]] = {}
    for r in rows:
        by.setdefault(float(r["amplitude_deg"]), []).append(r)
    out = []
    for a in sorted(by):
        rs = by[a]
        ok = [r for r in rs if r["ok"]]
        out.append(min(ok, key=lambda r: r["objective"]) if ok else rs[-1])
    return out


def pass_gain(rows: list[dict]) -> dict:
    """How much the second pass changed.

    The objective of pass 2 over pass 1 per amplitude, and the stride's Spearman rho with
    amplitude in each pass alone.
    """
    one = {r["amplitude_deg"]: r for r in rows if r.get("pass", 1) == 1 and r["ok"]}
    two = {r["amplitude_deg"]: r for r in rows if r.get("pass", 1) == 2 and r["ok"]}
    both = sorted(set(one) & set(two))
    if not both:
        return {}
    ratio = [two[a]["objective"] / one[a]["objective"] for a in both]
    # Each pass alone: how much of the trend is the path the continuation took.
    rho = {
        str(k): fig13_trend(list(d.values()))["stride_length_mm"].get("rho", math.nan)
        for k, d in ((1, one), (2, two))
    }
    return {
        "amplitudes": len(both),
        "objective_ratio_min": float(min(ratio)),
        "objective_ratio_max": float(max(ratio)),
        "pass2_better": int(sum(x < 1 for x in ratio)),
        "stride_length_rho_by_pass": rho,
    }


#: A stride trend "rises" (or "falls") where its Spearman rho is above +0.5 (below -0.5).
TREND_RHO = 0.5


def trend_direction(rho: float) -> str:
    """``rises``, ``falls`` or ``flat`` for a Spearman rho (:data:`TREND_RHO`)."""
    if rho > TREND_RHO:
        return "rises"
    if rho < -TREND_RHO:
        return "falls"
    return "flat"


def trend_settled(trend: dict, gain: dict) -> dict:
    """Whether the stride's trend with amplitude is the model's and not the search's.

    The sweep's two passes come at each amplitude from opposite neighbours; where each pass
    alone gives the trend the kept points give (:func:`trend_direction` of its rho), the
    answer does not hang on the path the searches took. With one pass it cannot be checked
    (``settled`` None).
    """
    kept = trend_direction(trend["stride_length_mm"].get("rho", math.nan))
    by_pass = {k: float(v) for k, v in (gain.get("stride_length_rho_by_pass") or {}).items()}
    if len(by_pass) < 2:
        return {"settled": None, "kept": kept, "rho_by_pass": by_pass, "rule": "one pass"}
    return {
        "settled": all(trend_direction(v) == kept for v in by_pass.values()),
        "kept": kept,
        "rho_by_pass": by_pass,
        "rule": f"each pass alone {kept} as the kept points do (|rho| > {TREND_RHO:g})",
    }


def fig13_trend(rows: list[dict], bounds: tuple | None = None) -> dict:
    """Spearman rank correlation of each Fig 13 quantity with the amplitude, and end points.

    Over the rows that ran (``ok``): per quantity ``rho`` and its two-sided ``p`` (scipy's
    ``spearmanr``), ``first`` and ``last`` (at the smallest and largest amplitude) and the
    paper's end points where Fig 13 gives them (2 -> 40 deg). A quantity that does not vary
    (a held period) has no rank correlation: ``rho`` is NaN. With the search box ``bounds``
    (:func:`~.optimize.param_bounds`, with or without the period row), ``on_bound`` lists,
    per searched parameter, the amplitudes whose optimum lies within 0.5 % of the box width of
    a bound: what may stop a trend.
    """
    from scipy.stats import spearmanr

    from lizard_mj.paper import FIG13_PAPER

    ok = sorted((r for r in rows if r.get("ok")), key=lambda r: r["amplitude_deg"])
    out: dict = {"amplitudes": len(ok), "failed": len(rows) - len(ok)}
    if not ok:
        return out
    amp = [r["amplitude_deg"] for r in ok]
    out["amplitude_deg"] = [amp[0], amp[-1]]
    for key in FIG13_TRENDS:
        v = np.array([float(r[key]) for r in ok])
        rho = p = math.nan
        if len(v) >= 3 and np.ptp(v) > 0:
            res = spearmanr(amp, v)
            rho, p = float(res[0]), float(res[1])
        out[key] = {
            "rho": rho,
            "p": p,
            "first": float(v[0]),
            "last": float(v[-1]),
            "min": float(v.min()),
            "max": float(v.max()),
            "paper": list(FIG13_PAPER[key]) if key in FIG13_PAPER else None,
        }
    if bounds is not None:
        lo, hi = (np.asarray(b, dtype=float) for b in bounds)
        names = (*LEG_PARAMS, *([PERIOD_PARAM] if len(lo) > len(PARAM_NAMES) else []))
        on = {}
        for n in names:
            j = FREE_PERIOD_NAMES.index(n)
            tol = 0.005 * (hi[j] - lo[j])
            on[n] = [r["amplitude_deg"] for r in ok if min(r[n] - lo[j], hi[j] - r[n]) <= tol]
        out["on_bound"] = on
    return out
