"""The paper's Fig 10 and Fig 13 questions asked again on the free trunk, beside the rail.

Reads sweep folders made by ``lizard-mj sweep`` and writes one page:

* Fig 10 (which of waist and tail matters more?): ``sweep fig10 --resolution 8`` on the rail
  and ``sweep fig10 --trunk free --resolution 8`` on the free trunk (the same grid, the
  authors' legs): the waist's amplitude effect and phase spread over the tail's, on Eq 21 and,
  on the free trunk, on the residual servos' effort R;
* Fig 13 (does the optimal stride lengthen with the body's amplitude at a held 4 m/s?):
  ``sweep fig13 --trunk free --amplitudes ...`` and the rail's at the same amplitudes: per
  amplitude the kept search's stride, period, Eq 21, R and contact, and the trends.

Usage: python experiments/free_trunk_sweeps.py --rail-fig10 DIR --free-fig10 DIR
       --rail-fig13 DIR --free-fig13 DIR [--doc FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from lizard_mj import defaults
from lizard_mj.biomech.sweeps import best_per_amplitude, fig13_trend
from lizard_mj.records import versions
from lizard_mj.report_sections import fig13_verdict
from lizard_mj.store import read_table


def _f(v, digits: int = 3) -> str:
    return "n/a" if v is None or not math.isfinite(v) else f"{v:.{digits}g}"


def _summary(folder: Path, name: str) -> tuple[list[dict], dict, dict]:
    rows, meta = read_table(folder / f"{name}.parquet")
    return rows, meta, json.loads((folder / f"{name}_summary.json").read_text())


def _command(meta: dict) -> str:
    """The sweep's command line and the step it ran at (a default step may change)."""
    step = (meta.get("model") or {}).get("timestep") or defaults.REFERENCE_TIMESTEP
    return f"`{' '.join(meta.get('command') or [])}` at {step:g} s"


def fig10_section(rail: Path, free: Path) -> list[str]:
    """Waist against tail on the two trunks (the paper: the waist dominates)."""
    rr, rmeta, rs = _summary(rail, "fig10")
    fr, fmeta, fs = _summary(free, "fig10")
    ok = [r for r in fr if r["ok"]]
    out = [
        "## Fig 10: which of waist and tail matters more?",
        "",
        f"* rail: {_command(rmeta)} ({len(rr)} points, {rs['failed']} not runnable)",
        f"* free trunk: {_command(fmeta)} ({len(fr)} points, {fs['failed']} not runnable: "
        "the plan refuses them or the trunk falls)",
        "",
        "Both on the authors' legs, waist and tail amplitudes "
        f"{', '.join(f'{a:g}' for a in rmeta['settings']['amplitudes_deg'])} deg, "
        f"{rmeta['settings']['resolution']} phases each. A ratio above 1: the waist moves the "
        "quantity more than the tail (the paper's reading of its Fig 10).",
        "",
        "| trunk | quantity | mean over the grid | waist / tail amplitude effect | "
        "waist / tail phase spread (largest panel) |",
        "|---|---|---|---|---|",
    ]

    def row(trunk: str, what: str, s: dict, values: list[float]) -> str:
        a = s["amplitude_effect"]["waist_over_tail"]
        p = s["phase_spread_top"]["waist_over_tail"]
        return f"| {trunk} | {what} | {_f(float(np.mean(values)))} | {_f(a)} | {_f(p)} |"

    out.append(row("rail", "Eq 21 (N² m²)", rs, [r["cost_eq21"] for r in rr if r["ok"]]))
    out.append(row("free", "Eq 21 (N² m²)", fs, [r["cost_eq21"] for r in ok]))
    out.append(
        row(
            "free",
            "residual effort R (N² m²)",
            fs["residual_effort"],
            [r["residual_effort"] for r in ok],
        )
    )
    share = np.array([r["contact_share"] for r in ok])
    peak = np.array([r["residual_vertical_peak_bw"] for r in ok])
    fa = fs["amplitude_effect"]["waist_over_tail"]
    ra = rs["amplitude_effect"]["waist_over_tail"]
    ga = fs["residual_effort"]["amplitude_effect"]["waist_over_tail"]

    def who(x: float) -> str:
        return "the waist" if x > 1 else "the tail"

    out += [
        "",
        "On the free trunk a hind foot is on the ground for a median "
        f"{100 * np.median(share):.1f} % of the period (range {100 * share.min():.1f}-"
        f"{100 * share.max():.1f} %) and the "
        f"residual servos' vertical force peaks at a median {np.median(peak):.3g} body weights: "
        "these are gaits the residuals still carry, not strides of a lizard that carries "
        "itself.",
        "",
        f"**Answer.** On the rail {who(ra)}'s amplitude moves Eq 21 more ({_f(ra)} ×). On the "
        f"free trunk {who(fa)}'s amplitude moves Eq 21 more ({_f(fa)} ×), and {who(ga)}'s moves "
        f"what the trunk needs from outside, R, more ({_f(ga)} ×).",
        "",
    ]
    return out


def fig13_section(rail: Path, free: Path) -> list[str]:
    """The stride against the body's amplitude on the two trunks."""
    out = ["## Fig 13: does the optimal stride lengthen with the body's amplitude?", ""]
    trends = {}
    for trunk, folder in (("rail", rail), ("free", free)):
        rows, meta, s = _summary(folder, "fig13")
        kept = [r for r in best_per_amplitude(rows) if r["ok"]]
        trends[trunk] = (fig13_trend(kept), s, meta, kept)
        st = meta["settings"]
        out.append(
            f"* {trunk}: {_command(meta)} ({st['budget_per_amplitude']} evaluations a search, "
            f"{len(rows)} searches)"
        )
    out += [
        "",
        "The free trunk's searches minimise Eq 21 + w R + the speed penalty (w "
        f"{trends['free'][2]['model']['residual_weight']:g}); the rail's Eq 21 + the speed "
        "penalty. Each amplitude keeps its better pass.",
        "",
        "| amplitude (deg) | rail stride (mm) | rail period (ms) | rail Eq 21 | free stride (mm) | "
        "free period (ms) | free Eq 21 | free R | free speed (m/s) | free contact share |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    rail_by = {r["amplitude_deg"]: r for r in trends["rail"][3]}
    for r in trends["free"][3]:
        q = rail_by.get(r["amplitude_deg"], {})
        out.append(
            f"| {r['amplitude_deg']:g} | {_f(q.get('stride_length_mm', math.nan), 4)} | "
            f"{_f(q.get('stride_duration_ms', math.nan), 3)} | "
            f"{_f(q.get('cost_eq21', math.nan))} | "
            f"{_f(r['stride_length_mm'], 4)} | {_f(r['stride_duration_ms'], 3)} | "
            f"{_f(r['cost_eq21'])} | {_f(r['residual_effort'])} | {_f(r['speed_m_s'])} | "
            f"{100 * r['contact_share']:.1f} % |"
        )
    out.append("")
    for trunk in ("rail", "free"):
        trend, s, meta, _ = trends[trunk]
        settled = s.get("stride_trend_settled") or {}
        L = trend["stride_length_mm"]
        budget = meta["settings"]["budget_per_amplitude"]
        passes = ", ".join(f"{v:+.2f}" for v in settled.get("rho_by_pass", {}).values())
        if settled.get("settled") is False:
            verdict = (
                f"Not settled at {budget} evaluations a search: the kept points' stride "
                f"{settled['kept']} (ρ {L['rho']:+.2f}), but each pass alone gives ρ {passes}, "
                f"and the rule asks each for the same direction ({settled['rule']})"
            )
        else:
            verdict = fig13_verdict(L, settled, budget) + f" (each pass alone ρ {passes})"
        out.append(
            f"* **{trunk}:** {verdict}. Stride {_f(L['first'], 4)} → {_f(L['last'], 4)} mm, "
            f"Spearman ρ {L['rho']:+.2f}."
        )
    t, _, _, kept = trends["free"]
    P = t["period_s"]
    share = max(r["contact_share"] for r in kept)
    out += [
        "",
        f"On the free trunk the searches' gaits keep a hind foot on the ground at most "
        f"{100 * share:.1f} % of the period; from {kept[0]['amplitude_deg']:g}° to "
        f"{kept[-1]['amplitude_deg']:g}° their period goes {1e3 * P['first']:.1f} → "
        f"{1e3 * P['last']:.1f} ms and R {_f(kept[0]['residual_effort'])} → "
        f"{_f(kept[-1]['residual_effort'])} N² m². These are gaits the residual servos carry: "
        "the answer is that of such gaits, not yet of a lizard that carries itself.",
        "",
    ]
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    for flag in ("--rail-fig10", "--free-fig10", "--rail-fig13", "--free-fig13"):
        ap.add_argument(flag, type=Path, required=True, metavar="DIR", help="a sweep folder")
    ap.add_argument("--doc", type=Path, default=None, help="write this markdown file")
    a = ap.parse_args()
    for folder in (a.rail_fig10, a.free_fig10, a.rail_fig13, a.free_fig13):
        if not folder.is_dir():
            print(f"free_trunk_sweeps: error: no sweep folder {folder}", file=sys.stderr)
            return 2
    lines = [
        "# The paper's sweeps on the lizard carrying its own weight",
        "",
        "Written by `python experiments/free_trunk_sweeps.py --doc docs/free_trunk_sweeps.md "
        "--rail-fig10 DIR --free-fig10 DIR --rail-fig13 DIR --free-fig13 DIR` from the sweeps "
        "named below; every number is read from them. The free trunk and its residual servos: "
        "[free_trunk.md](free_trunk.md).",
        "",
        *fig10_section(a.rail_fig10, a.free_fig10),
        *fig13_section(a.rail_fig13, a.free_fig13),
        "Versions: " + ", ".join(f"{k} {v}" for k, v in versions().items()) + ".",
        "",
    ]
    text = "\n".join(lines)
    print(text)
    if a.doc is not None:
        from lizard_mj.outputs import write_atomic

        write_atomic(a.doc, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
