"""``lizard-mj sweep fig10|fig13``: the paper's sweeps, on the rail or the free trunk.

A thin command over :mod:`lizard_mj.biomech.sweeps`.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from lizard_mj import defaults, paper
from lizard_mj.cli.argtypes import integer, number, seed
from lizard_mj.cli.common import command_line
from lizard_mj.cli.help_text import HELP_SWEEP
from lizard_mj.cli.options import (
    PERIOD_RANGE,
    T,
    add_engine,
    add_speed,
    check_timestep,
    eval_spec,
    speed_hold,
)
from lizard_mj.errors import LizardInputError

_F10 = {"resolution": paper.FIG10_RESOLUTION, "flush_every_s": defaults.FIG10_FLUSH_S}
_F13 = defaults.FIG13


def add_parsers(sub) -> None:
    """Add ``sweep`` to the ``lizard-mj`` subparsers."""
    s = sub.add_parser(
        "sweep",
        help="the paper's sweeps: fig10 (cost maps) or fig13 (stride vs undulation)",
        description=HELP_SWEEP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    s.add_argument("figure", choices=("fig10", "fig13"), help="which sweep")
    s.add_argument("--out", type=Path, required=True, help="output folder")
    s.add_argument(
        "--resume",
        action="store_true",
        help="finish a sweep already in --out, computing only the missing points",
    )
    s.add_argument(
        "--resolution",
        type=integer("--resolution", 1, 400),
        default=None,
        help=f"fig10: phase samples per axis in each panel (default {_F10['resolution']}, the "
        "paper's)",
    )
    s.add_argument(
        "--amplitudes",
        type=number("amplitude"),
        nargs="+",
        default=None,
        metavar="DEG",
        help="fig10: panel amplitudes in deg (default 10 20 30 40); fig13: the amplitudes "
        "(default 2 4 ... 40)",
    )
    s.add_argument(
        "--budget",
        type=integer("--budget", 1, 10**6),
        default=None,
        help=f"fig13: CMA-ES evaluations per amplitude and pass (default {_F13['budget']}, "
        "as reproduce runs; the summary says whether each pass alone gives the trend, "
        "stride_trend_settled)",
    )
    s.add_argument(
        "--seed", type=seed(), default=None, help="fig13: random seed, 1 .. 2^32-1 (default 1)"
    )
    s.add_argument(
        "--passes",
        type=integer("--passes", 1, 2),
        default=None,
        help="fig13: 1 (up the amplitudes) or 2 (up, then back down from the "
        "largest; each amplitude keeps the better search). Default 2 with the "
        "period free, 1 with --fixed-period",
    )
    s.add_argument(
        "--fixed-period",
        action="store_const",
        const=True,
        default=None,
        help=f"fig13: hold the stride period at T = {T:g} s (default: searched with "
        f"the legs, {PERIOD_RANGE}, as the paper's Fig 13 has it)",
    )
    s.add_argument(
        "--flush-every",
        type=number("--flush-every"),
        default=None,
        metavar="S",
        help=f"fig10: seconds between writes of finished points to disk (default "
        f"{_F10['flush_every_s']:g}; "
        "0 writes every point)",
    )
    s.add_argument(
        "--no-warm-start",
        action="store_const",
        const=True,
        default=None,
        help="fig10: run every grid point from rest (default: each panel row is a chain whose "
        "points start on the state their neighbours predict, about half the steps; the "
        "summary's warm_start_check gives the cost difference, within 0.1 %%)",
    )
    s.add_argument(
        "--trunk",
        choices=("rail", "free"),
        default="rail",
        help="'rail', the paper's model (the default); 'free', the lizard carrying its own "
        "weight on a floor that only pushes, the residual servos at full gains, every gait "
        "from the rail's periodic state: the table gains residual_effort R (N^2 m^2) and "
        "fig13's searches minimise Eq 21 + w R + the speed penalty (w "
        f"{defaults.FREE_SEARCH['residual_weight']:g}, optimize --trunk free's); the time "
        "step defaults to 1e-5 s",
    )
    s.add_argument(
        "--mu",
        type=number("--mu"),
        default=None,
        help=f"--trunk free: friction coefficient of the ground (> 0; default "
        f"{defaults.FREE_GROUND['mu']:g})",
    )
    add_speed(s, unset=True)
    add_engine(s, "2e-5 (T/1500; docs/models.md), 1e-5 with --trunk free")


#: Flags each sweep uses, and their defaults; a flag of the other sweep is refused.
SWEEP_FLAGS = {
    "fig10": {
        "resolution": _F10["resolution"],
        "flush_every": _F10["flush_every_s"],
        "no_warm_start": False,
    },
    "fig13": {
        "budget": _F13["budget"],
        "seed": _F13["seed"],
        "speed": paper.RUN_SPEED,
        "speed_tol": defaults.SPEED_TOL,
        "fixed_period": not _F13["free_period"],
        "passes": _F13["passes"],
    },
}


def _free_spec(args):
    """The free trunk's evaluation of ``sweep --trunk free`` (rail-only flags refused)."""
    from lizard_mj.biomech.free_search import FreeEvalSpec

    for flag, value, default in (
        ("--grm-at", args.grm_at, defaults.GRM_PLACES[0]),
        ("--stance", args.stance, defaults.STANCE_MODELS[0]),
        ("--yaw-hold", args.yaw_hold, defaults.YAW_HOLDS[0]),
    ):
        if value != default:
            raise LizardInputError(f"sweep --trunk free takes {flag} {default} only")
    if args.no_warm_start:  # None for fig13, which refuses the flag as fig10's
        raise LizardInputError(
            "--no-warm-start is for the rail: sweep fig10 --trunk free runs every point from "
            "the rail's periodic state"
        )
    mu = defaults.FREE_GROUND["mu"] if args.mu is None else args.mu
    if not (math.isfinite(mu) and mu > 0):
        raise LizardInputError(f"--mu must be a finite number > 0, got {mu:g}")
    return FreeEvalSpec(morphology=args.morphology, timestep=args.timestep, mu=mu)


def _sweep_flags(args) -> None:
    """Refuse the other sweep's flags (never silently ignore them); fill in the defaults."""
    if args.mu is not None and args.trunk != "free":
        raise LizardInputError("--mu is for --trunk free only")
    other = "fig13" if args.figure == "fig10" else "fig10"
    for name in SWEEP_FLAGS[other]:
        if getattr(args, name) is not None:
            flag = "--" + name.replace("_", "-")
            raise LizardInputError(
                f"{flag} is for sweep {other} only; sweep {args.figure} does not use it"
            )
    for name, default in SWEEP_FLAGS[args.figure].items():
        if getattr(args, name) is None:
            setattr(args, name, default)
    if args.figure == "fig10" and args.flush_every < 0:
        raise LizardInputError(f"--flush-every must be >= 0 s, got {args.flush_every:g}")


def cmd_sweep(args) -> int:
    """Run ``lizard-mj sweep fig10|fig13``."""
    from lizard_mj.biomech import gait, sweeps
    from lizard_mj.biomech.parallel import Evaluator

    _sweep_flags(args)
    out = args.out
    command = command_line()
    free = args.trunk == "free"
    if args.figure == "fig10":
        spec = _free_spec(args) if free else eval_spec(args, defaults.FIG10_TIMESTEP)
        check_timestep(spec)
        amps = args.amplitudes or sweeps.FIG10_AMPLITUDES_DEG
        with Evaluator(spec, args.backend, args.workers, args.address) as ev:
            s = sweeps.run_fig10(
                out,
                ev,
                legs=gait.preset("authors"),
                amplitudes_deg=amps,
                resolution=args.resolution,
                resume=args.resume,
                progress=not args.quiet,
                command=command,
                flush_every_s=args.flush_every,
                warm_start=not (args.no_warm_start or free),
                check_timestep=None if free else defaults.REFERENCE_TIMESTEP,
            )
        if not args.quiet:
            print(
                f"fig10: {s['points']} points ({s['computed']} computed now, "
                f"{s['failed']} not runnable) in {s['wall_s']:.1f} s; cost "
                f"{s['cost_min']:.3g} .. {s['cost_max']:.3g} N^2 m^2"
            )
            print(f"wrote {s['table']} and {out / 'fig10.png'}")
        return 0
    spec = _free_spec(args) if free else eval_spec(args, defaults.FIG13_TIMESTEP)
    check_timestep(spec)
    amps = args.amplitudes or sweeps.FIG13_AMPLITUDES_DEG
    with Evaluator(spec, args.backend, args.workers, args.address) as ev:
        s = sweeps.run_fig13(
            out,
            ev,
            start=gait.preset("authors"),
            amplitudes_deg=amps,
            budget=args.budget,
            seed=args.seed,
            hold=speed_hold(args),
            resume=args.resume,
            progress=not args.quiet,
            command=command,
            free_period=not args.fixed_period,
            passes=args.passes,
            check_timestep=None if free else defaults.REFERENCE_TIMESTEP,
        )
    if not args.quiet:
        for r in s["rows"]:
            print(
                f"  {r['amplitude_deg']:5.1f} deg: stride {r['stride_length_mm']:.1f} mm, "
                f"{r['stride_duration_ms']:.1f} ms, duty {100 * r['duty_factor']:.1f} %, "
                f"speed {r['speed_m_s']:.3f} m/s, cost {r['cost_eq21']:.4g}"
            )
        print_trend(s["trend"])
        print(
            f"wrote {s['table']}, {out / 'fig13.csv'}, {out / 'fig13.png'} and "
            f"{out / 'fig13_summary.json'}"
        )
    return 0


def print_trend(trend: dict) -> None:
    """The Fig 13 trends: Spearman rho against amplitude and end points, ours and the paper's."""
    for key, label, scale in (
        ("stride_length_mm", "stride length (mm)", 1.0),
        ("stride_duration_ms", "stride duration (ms)", 1.0),
        ("stride_frequency_hz", "stride frequency (Hz)", 1.0),
        ("duty_factor", "duty factor (%)", 100.0),
    ):
        t = trend.get(key)
        if not t:
            continue
        paper = (
            f"; paper {t['paper'][0] * scale:.1f} -> {t['paper'][1] * scale:.1f}"
            if t.get("paper")
            else ""
        )
        print(
            f"  {label}: Spearman rho {t['rho']:+.2f}, {t['first'] * scale:.1f} -> "
            f"{t['last'] * scale:.1f}{paper}"
        )
    st = trend.get("stride_trend_settled") or {}
    if st.get("settled") is not None:
        rhos = ", ".join(f"{v:+.2f}" for v in st["rho_by_pass"].values())
        word = "settled" if st["settled"] else "NOT settled (raise --budget)"
        print(f"  stride trend {st['kept']}: {word}; each pass alone: rho {rhos}")


COMMANDS = {"sweep": cmd_sweep}
