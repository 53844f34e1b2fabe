"""The long help texts of the search commands (optimize, sweep, reproduce)."""

from __future__ import annotations

from lizard_mj import defaults, paper
from lizard_mj.cli.options import PERIOD_RANGE_MS as _PERIODS_MS
from lizard_mj.reproduce import FULL, QUICK

_T_MS = f"{1e3 * paper.GAIT_PERIOD:g} ms"
_REAL_MS = f"{1e3 * paper.REAL_STRIDE_DURATION_S:g} +- {1e3 * paper.REAL_STRIDE_DURATION_SD_S:g} ms"
_A13 = paper.FIG13_AMPLITUDES_DEG
_W = defaults.SPEED_WEIGHT
_A13_LINE = f"from {_A13[0]:g} to {_A13[-1]:g} deg in {len(_A13)} steps"
_REAL = f"{1e3 * paper.REAL_STRIDE_DURATION_S:g} ms"


def _mode(m: dict) -> dict:
    """A reproduce mode's sizes as the help text names them."""
    return {
        "budget": m["budget"],
        "res": f"{m['fig10_resolution']} x {m['fig10_resolution']}",
        "amps10": " and ".join(f"{a:g}" for a in m["fig10_amplitudes"]),
        "n10": f"{len(m['fig10_amplitudes'])} x {len(m['fig10_amplitudes'])}",
        "n13": len(m["fig13_amplitudes"]),
        "b13": m["fig13_budget"],
        "free": m["free_budget"],
    }


_Q, _F = _mode(QUICK), _mode(FULL)

HELP_OPTIMIZE = f"""\
Torque-minimising gait search on the 33-DOF model (paper section 4, Eq 21, Table 4): CMA-ES
(pycma, bounds from the joint ranges in mjcf/lizard.xml, restarts with a doubled population)
over the nine Table 4 parameters, minimising the Eq 21 cost (mean over a period of the summed
squared torques of q4..q33, N^2 m^2) at the target speed. The period is fixed (T = {_T_MS})
unless --free-period makes it a tenth parameter, period_s, in {_PERIODS_MS} (Fig 13's points
have periods of their own; the real lizard's stride lasts {_REAL_MS}), or --period holds it
at another value. Every period runs on 3000 steps (the step is T/3000). The speed is the
stride the legs sweep over T; it is held by a penalty:
  f = cost_eq21 + {_W:g} N^2 m^2/(m/s)^2 * max(0, |v - speed| - speed_tol)^2.
Writes OUT/optimum.json (params by name in rad and period_s in s, cost_eq21,
authors_cost_eq21, evaluations, wall_s, seed, history, speed reached, polish outcome, table5:
ours beside the paper's model and the real lizard with whether each is within 2 SD of it,
timestep_check: the optimum at half the step), OUT/convergence.png, and the optimum's full
evaluation (4 periods, mj_inverse, Table 5, Fig 12) in OUT/gait/. Ctrl-C stops the search
after the batch in progress and writes its best so far to OUT/interrupted/ (exit 130); a
finished result in OUT stays as it was.

examples:
  lizard-mj optimize --out results/opt
  lizard-mj optimize --out results/opt --budget 3000 --seed 2 --start random --polish
  lizard-mj optimize --out results/opt-free --free-period
  lizard-mj optimize --out results/opt-80ms --period 0.08   (the real lizard's stride period)
  lizard-mj optimize --out results/opt --backend processes --workers 2"""


HELP_SWEEP = f"""\
The paper's sweeps on the 33-DOF model, written incrementally (Parquet parts renamed into
place) so that a killed sweep rerun with --resume computes only what is missing. Ctrl-C
keeps every finished point (fig13: every finished search), says where, and exits 130.

  fig10: Eq 21 cost over waist and tail motion, A sin(2 pi t/T + b) for each: one panel per
         (waist amplitude, tail amplitude) pair, each a waist-phase x tail-phase grid of
         --resolution^2 points (the paper's panels are 40 x 40). Legs: the authors' gait.
         Writes OUT/fig10.parquet, OUT/fig10.png, OUT/fig10_summary.json.
  fig13: waist = tail amplitude (tail with the authors' sign) {_A13_LINE};
         at each, the five leg parameters and the stride period ({_PERIODS_MS}) re-optimised
         by CMA-ES for Eq 21 at the held speed, warm-started from the previous amplitude
         (--fixed-period holds T at {_T_MS}); with the period free a second pass comes back
         down from {_A13[-1]:g} deg and each amplitude keeps the better of its two searches (the
         trend is then not the continuation's path). Writes OUT/fig13.parquet, OUT/fig13.csv
         (amplitude_deg, stride_length_mm, stride_duration_ms, stride_frequency_hz,
         duty_factor, period_s, speed_m_s, cost_eq21, ...), OUT/fig13.png (Fig 13 b-d
         beside the paper's end points) and OUT/fig13_summary.json (Spearman rho of each
         quantity against the amplitude, end points; timestep_check: the kept optima run
         again at 1e-5 s, their cost and speed differences).

examples:
  lizard-mj sweep fig10 --out results/fig10                 (full 4 x 4 x 40 x 40 grid)
  lizard-mj sweep fig10 --out results/fig10q --resolution 8 --amplitudes 10 40
  lizard-mj sweep fig10 --out results/fig10 --resume        (after a kill or Ctrl-C)
  lizard-mj sweep fig13 --out results/fig13
  lizard-mj sweep fig13 --out results/fig13q --budget 200 --amplitudes 2 10 20 30 40
  lizard-mj sweep fig13 --out results/fig13-30ms --fixed-period"""


HELP_REPRODUCE = f"""\
The main job: the three-link study (section 2, Figs 5-6), the authors' preset on the 33-DOF
model (Table 5, Fig 12), the torque-minimising search (Eq 21) at T = {_T_MS}, with the stride
period free and with it held at the real lizard's {_REAL}, the same search on the free trunk
(the lizard carrying its own weight: body searched, held straight and, in the full study, at
the authors' sines), the sweeps of Fig 10 and Fig 13 (period free), Table 5 at the Fig 13
optimum at 40 deg, then OUT/report.md with every figure and one table: quantity, paper's
model, real lizard, ours, difference.

  --quick: coarse grids and small budgets (about 5 minutes on 2 cores): three-link variant
           (a) only, optimize budget {_Q["budget"]} (each of the three searches), free trunk
           {_Q["free"]} each, Fig 10 {_Q["res"]} phases at {_Q["amps10"]} deg, Fig 13 at
           {_Q["n13"]} amplitudes with {_Q["b13"]} evaluations each, two passes.
  full:    all five three-link variants, optimize budget {_F["budget"]} (+ SLSQP polish at
           {_T_MS}), free trunk {_F["free"]} each, Fig 10 at {_F["n10"]} amplitudes x
           {_F["res"]} phases, Fig 13 at {_F["n13"]} amplitudes x {_F["b13"]} evaluations, two
           passes (about 30 minutes on 2 cores).

examples:
  lizard-mj reproduce --out results --quick
  lizard-mj reproduce --out results
  lizard-mj reproduce --out results --resume               (finish an interrupted run)
  lizard-mj reproduce --out results/full --docs docs       (docs/results.md: make results)"""
