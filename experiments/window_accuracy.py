"""How far the search's evaluation is from a settled run, and how many steps it takes.

For a fixed spread of gaits (Fig 10 grid points at the sweep's step, the authors' gait
perturbed near and far, the optimum preset, gaits with a period of their own; the weld
stance with the yaw held, and the ``stance`` yaw hold and ``connect`` stance), it compares
``GaitSim.evaluate`` (:mod:`lizard_mj.biomech.window`) and the rule it replaced (one whole
period from the step by which both hind feet have landed once, the plan started at its step 0)
with the last of six periods of one long run: the relative cost and speed error, and the
run's steps in periods.

It then runs Fig 10 panel rows as ``sweep fig10`` does, each a chain of warm-started
evaluations (:mod:`lizard_mj.biomech.warm`), at the paper's 40 phases a row and at a coarse 8,
against the same points run from rest and, every fifth point, the long run's last period.

Writes ``docs/evaluation_window.md`` (``--doc``) and prints each gait's row.

Usage: python experiments/window_accuracy.py [--doc FILE] [--periods N]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from lizard_mj.biomech import gait as bgait
from lizard_mj.biomech import sweep_checks, sweeps
from lizard_mj.biomech.parallel import EvalSpec
from lizard_mj.biomech.warm import COST_TOL, PERIODIC_TOL, Chain
from lizard_mj.biomech.window import SETTLE_TOL
from lizard_mj.errors import LizardInputError
from lizard_mj.records import versions

ROOT = Path(__file__).resolve().parent.parent


def gait_sets(seed: int = 1) -> dict[str, tuple[float | None, list[np.ndarray]]]:
    """Named sets of Table 4 vectors (rad; a tenth value is the period, s) and their step."""
    a = bgait.preset("authors").vector()
    rng = np.random.default_rng(seed)
    grid = sweeps.fig10_points(sweeps.FIG10_AMPLITUDES_DEG, sweeps.FIG10_RESOLUTION)
    pick = rng.choice(len(grid), 8, replace=False)
    return {
        "Fig 10 grid (2e-5 s)": (2e-5, [sweeps.fig10_vector(a, grid[i]) for i in pick]),
        "authors + N(0, 0.05 rad)": (None, [a + rng.normal(0, 0.05, 9) for _ in range(6)]),
        "authors + N(0, 0.15 rad)": (None, [a + rng.normal(0, 0.15, 9) for _ in range(8)]),
        "optimum preset": (None, [bgait.preset("optimum").vector()]),
        "period free (22-60 ms)": (
            None,
            [np.r_[a + rng.normal(0, 0.05, 9), rng.uniform(0.022, 0.06)] for _ in range(5)],
        ),
    }


def previous_rule(gs, plan) -> tuple[int, int]:
    """The window of the rule replaced: one period from both feet's first landing."""
    st = plan.stance
    k0 = max(int(np.argmax(st[:, i])) if st[:, i].any() else 0 for i in range(2))
    return k0, k0 + gs.n_period


def window_metrics(gs, fw, a: int, b: int) -> tuple[float, float]:
    """Eq 21 cost (N^2 m^2) and mean horizontal speed (m/s) of steps [a, b) of a run."""
    acting = gs._acting(fw.start[a:b], fw.after[a:b], fw.sensor[a:b], fw.stance[a:b])[2]
    cost = float((acting[:, gs.layout.cost_cols] ** 2).sum(axis=1).mean())
    vel = gs.layout.sensor(fw.sensor[a:b], "com_vel")[:, :2].mean(axis=0)
    return cost, float(np.linalg.norm(vel))


def settled_run(gs, plan, periods: int):
    """A run of ``periods`` periods and the cost and speed of its last (the reference)."""
    n = gs.n_period
    fw = gs.forward(plan, periods * n)
    return fw, window_metrics(gs, fw, (periods - 1) * n, periods * n)


def measure(periods: int) -> list[dict]:
    """One row per gait and model setting."""
    settings = {
        "weld, yaw held": {},
        "weld, yaw held in stance only": {"yaw_hold": "stance"},
        "connect": {"stance": "connect"},
    }
    rows = []
    for setting, kw in settings.items():
        sims = {}
        for name, (step, xs) in gait_sets().items():
            if kw and not name.startswith("authors + N(0, 0.05"):
                continue
            gs = sims.setdefault(step, EvalSpec(timestep=step, **kw).build())
            n = gs.n_period
            for x in xs:
                p = bgait.GaitParams.from_vector(x)
                try:
                    ev = gs.evaluate(p)
                    plan = gs.plan(p)
                    fw, ref = settled_run(gs, plan, periods)
                except LizardInputError:
                    continue
                a, b = previous_rule(gs, plan)
                old = window_metrics(gs, fw, a, b)
                row = {
                    "setting": setting,
                    "set": name,
                    "cost_err": ev["cost_eq21"] / ref[0] - 1,
                    "speed_err": ev["speed_m_s"] / ref[1] - 1,
                    "steps_periods": ev["steps"] / n,
                    "previous_cost_err": old[0] / ref[0] - 1,
                    "previous_speed_err": old[1] / ref[1] - 1,
                    "previous_steps_periods": b / n,
                }
                rows.append(row)
                print(
                    f"{setting:30s} {name:26s} cost {row['cost_err']:+.1e} (previous "
                    f"{row['previous_cost_err']:+.1e}), steps {row['steps_periods']:.2f} "
                    f"({row['previous_steps_periods']:.2f}) periods",
                    flush=True,
                )
    return rows


#: Panel rows of the warm-start check per resolution, spread over the grid.
WARM_ROWS = {40: 8, 8: 4}


def measure_warm(periods: int) -> list[dict]:
    """One row per Fig 10 panel row run as a warm-started chain, at each resolution."""
    a = bgait.preset("authors").vector()
    gs = EvalSpec(timestep=2e-5).build()
    n = gs.n_period
    out = []
    for res, k in WARM_ROWS.items():
        grid = sweeps.fig10_points(sweeps.FIG10_AMPLITUDES_DEG, res)
        for r0, r1 in sweep_checks.spread(sweeps.fig10_rows(grid, res), k):
            pts = grid[r0:r1]
            chain, errs, settled_errs, steps, single = Chain(), [], [], [], 0
            for j, p in enumerate(pts):
                gp = bgait.GaitParams.from_vector(sweeps.fig10_vector(a, p))
                w = gs.evaluate(gp, chain)
                c = gs.evaluate(gp)
                errs.append(w["cost_eq21"] / c["cost_eq21"] - 1)
                steps.append(w["steps"])
                single += w["steps"] == n // 2
                if j % 5 == 0:
                    ref = settled_run(gs, gs.plan(gp), periods)[1][0]
                    settled_errs.append(w["cost_eq21"] / ref - 1)
            p0 = pts[0]
            row = {
                "resolution": res,
                "row": f"{p0['waist_amplitude_deg']:g}/{p0['tail_amplitude_deg']:g} deg, "
                f"waist phase {np.degrees(p0['waist_phase_rad']):.0f} deg",
                "worst_vs_cold": float(np.abs(errs).max()),
                "worst_vs_settled": float(np.abs(settled_errs).max()),
                "steps_periods": float(np.mean(steps)) / n,
                "one_window": single / len(pts),
            }
            out.append(row)
            print(
                f"warm {res:3d} {row['row']:34s} vs cold {row['worst_vs_cold']:.1e}, vs "
                f"settled {row['worst_vs_settled']:.1e}, {row['steps_periods']:.2f} periods, "
                f"{100 * row['one_window']:.0f} % one window",
                flush=True,
            )
    return out


def warm_lines(rows: list[dict]) -> list[str]:
    """The warm-start section of the doc."""
    lines = [
        "## Warm-started panel rows (`sweep fig10`)",
        "",
        "Each Fig 10 panel row (a waist phase, the tail phases in order) runs as one chain "
        "(`lizard_mj/biomech/warm.py`): a point starts at its first touch-down on the deviation "
        "from plan its neighbours predict and stops after one window when the mirrored end "
        f"state is its start within {PERIODIC_TOL:g} rad, else goes on under the rule above. "
        "Per row: the worst relative cost difference against the same points run from rest "
        "and against the long run's last period (every fifth point), the mean steps in "
        "periods, and the share of points measured in one window.",
        "",
        "| phases a row | row (amplitudes, waist phase) | worst vs from rest | worst vs settled | "
        "steps (periods) | one window |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['resolution']} | {r['row']} | {r['worst_vs_cold']:.1e} | "
            f"{r['worst_vs_settled']:.1e} | {r['steps_periods']:.2f} | "
            f"{100 * r['one_window']:.0f} % |"
        )
    for res in WARM_ROWS:
        rs = [r for r in rows if r["resolution"] == res]
        lines += [
            "",
            f"At {res} phases a row, over {len(rs) * res} points: worst difference from rest "
            f"{max(r['worst_vs_cold'] for r in rs):.1e} (the sweep's bound {COST_TOL:g}), "
            f"mean {np.mean([r['steps_periods'] for r in rs]):.2f} periods a point.",
        ]
    return [*lines, ""]


def write_doc(rows: list[dict], periods: int, path: Path, warm_rows: list[dict]) -> None:
    """The table of this run, by setting and gait set."""
    lines = [
        "# The search's evaluation against a settled run",
        "",
        "Written by `python experiments/window_accuracy.py`; every number is from one run "
        f"({', '.join(f'{k} {v}' for k, v in versions().items())}).",
        "",
        "`GaitSim.evaluate` (`lizard_mj/biomech/window.py`) starts at the left foot's last "
        "stance step, measures half a period a window from its first touch-down on a "
        f"mirror-symmetric model and stops when two windows' costs agree to {SETTLE_TOL:g}. "
        "The previous rule measured one whole period from the step by which both hind feet "
        f"had landed once. Both against the last of {periods} periods of one run of the same "
        "gait: the worst relative error over the set, and the mean steps in periods.",
        "",
        "| setting | gaits | worst cost error | worst speed error | steps (periods) | "
        "previous: worst cost error | worst speed error | steps (periods) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        groups.setdefault((r["setting"], r["set"]), []).append(r)
    for (setting, name), rs in groups.items():

        def worst(key: str, rs=rs) -> str:
            return f"{max(abs(r[key]) for r in rs):.1e}"

        def mean(key: str, rs=rs) -> str:
            return f"{np.mean([r[key] for r in rs]):.2f}"

        lines.append(
            f"| {setting} | {name} ({len(rs)}) | {worst('cost_err')} | {worst('speed_err')} | "
            f"{mean('steps_periods')} | {worst('previous_cost_err')} | "
            f"{worst('previous_speed_err')} | {mean('previous_steps_periods')} |"
        )
    allw = max(abs(r["cost_err"]) for r in rows)
    allp = max(abs(r["previous_cost_err"]) for r in rows)
    lines += [
        "",
        f"Over all {len(rows)} gaits the worst cost error is {allw:.1e} (previous rule "
        f"{allp:.1e}); the mean run is {np.mean([r['steps_periods'] for r in rows]):.2f} "
        f"periods (previous {np.mean([r['previous_steps_periods'] for r in rows]):.2f}).",
        "",
        *warm_lines(warm_rows),
    ]
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".md.tmp")
    tmp.write_text("\n".join(lines))
    tmp.replace(path)


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--doc",
        type=Path,
        default=ROOT / "docs" / "evaluation_window.md",
        help="table to write (default docs/evaluation_window.md)",
    )
    p.add_argument(
        "--periods", type=int, default=6, help="periods of the settled reference run (default 6)"
    )
    args = p.parse_args()
    if args.periods < 3:
        p.error("--periods must be at least 3")
    rows = measure(args.periods)
    warm_rows = measure_warm(args.periods)
    write_doc(rows, args.periods, args.doc, warm_rows)
    print(f"wrote {args.doc}")


if __name__ == "__main__":
    main()
