"""``lizard-mj optimize``, ``lizard-mj sweep`` and ``lizard-mj reproduce``.

Thin commands over :mod:`lizard_mj.biomech.search`, :mod:`lizard_mj.biomech.sweeps` and
:mod:`lizard_mj.report`.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from lizard_mj import defaults, paper
from lizard_mj.cli.argtypes import integer, number, seed
from lizard_mj.cli.common import command_line
from lizard_mj.cli.help_text import HELP_OPTIMIZE, HELP_REPRODUCE, HELP_SWEEP
from lizard_mj.cli.options import (
    PERIOD_RANGE,
    T,
    add_backend,
    add_model,
    add_period,
    add_speed,
)
from lizard_mj.errors import LizardInputError

_OPT = defaults.OPTIMIZE
_F10 = {"resolution": paper.FIG10_RESOLUTION, "flush_every_s": defaults.FIG10_FLUSH_S}
_F13 = defaults.FIG13


def _add_engine(p: argparse.ArgumentParser, default_timestep: str) -> None:
    add_backend(p)
    add_model(p, default_timestep)
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary")


def add_parsers(sub) -> None:
    """Add ``optimize``, ``sweep`` and ``reproduce`` to the ``lizard-mj`` subparsers."""
    o = sub.add_parser(
        "optimize",
        help="CMA-ES search for the torque-minimising gait (Eq 21)",
        description=HELP_OPTIMIZE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    o.add_argument("--out", type=Path, required=True, help="output folder")
    o.add_argument(
        "--budget",
        type=integer("--budget", 1, 10**7),
        default=_OPT["budget"],
        help="most gait evaluations, all restarts together (default %(default)s)",
    )
    o.add_argument(
        "--seed",
        type=seed(),
        default=_OPT["seed"],
        help="random seed, 1 .. 2^32-1 (default %(default)s)",
    )
    o.add_argument(
        "--sigma0",
        type=number("--sigma0"),
        default=_OPT["sigma0"],
        help="initial CMA-ES step in units of each parameter's bound width (default %(default)s)",
    )
    o.add_argument(
        "--start",
        choices=("authors", "random"),
        default=_OPT["start"],
        help="start at the authors' preset or a random point of the box (default %(default)s)",
    )
    o.add_argument(
        "--restarts",
        type=integer("--restarts", 0, 100),
        default=_OPT["restarts"],
        help="CMA-ES restarts after the first run (IPOP, default %(default)s)",
    )
    o.add_argument(
        "--polish",
        action="store_true",
        help="polish the CMA-ES optimum with SLSQP (forward-difference gradients)",
    )
    o.add_argument(
        "--free-period",
        action="store_true",
        help=f"search the stride period too (period_s in {PERIOD_RANGE}, starting at {T:g} s)",
    )
    add_period(o, f"T = {T:g} s, section 4")
    add_speed(o)
    o.add_argument(
        "--trunk",
        choices=("rail", "free"),
        default="rail",
        help="'rail': the paper's model (the default); 'free': the lizard carrying its own "
        "weight on a floor that only pushes, Eq 21 plus the residual servos' effort "
        "(lizard_mj.biomech.free_search; one CMA-ES run on a process pool of --workers, "
        f"default budget {defaults.FREE_SEARCH['budget']})",
    )
    o.add_argument(
        "--residual-weight",
        type=number("--residual-weight"),
        default=defaults.FREE_SEARCH["residual_weight"],
        help="--trunk free: what a residual costs, times a joint torque of the same size "
        "(>= 0; default %(default)s)",
    )
    o.add_argument(
        "--body",
        choices=("free", "straight", "authors"),
        default="free",
        help="--trunk free: search the waist and tail with the legs ('free', the default), or "
        "hold them straight or at the authors' sines (the paper's question: does undulation "
        "lower Eq 21?)",
    )
    o.add_argument(
        "--mu",
        type=number("--mu"),
        default=defaults.FREE_GROUND["mu"],
        help="--trunk free: friction coefficient of the ground (> 0; default %(default)s)",
    )
    _add_engine(o, "1e-5 = T/3000")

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
        help=f"fig13: CMA-ES evaluations per amplitude and pass (default {_F13['budget']}; "
        f"reproduce runs {defaults.FIG13_SETTLED_BUDGET}; the summary says whether each pass "
        "alone gives the trend, stride_trend_settled)",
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
    _add_engine(s, "2e-5 for fig10 (T/1500; docs/models.md), 1e-5 for fig13 and fig10 --trunk free")

    r = sub.add_parser(
        "reproduce",
        help="the main job: every study and report.md",
        description=HELP_REPRODUCE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    r.add_argument("--out", type=Path, required=True, help="output folder")
    r.add_argument("--quick", action="store_true", help="coarse grids, small budgets")
    r.add_argument("--resume", action="store_true", help="resume the sweeps already in --out")
    r.add_argument(
        "--seed",
        type=seed(),
        default=_OPT["seed"],
        help="random seed, 1 .. 2^32-1 (default %(default)s)",
    )
    add_backend(r)
    r.add_argument(
        "--docs",
        type=Path,
        default=None,
        metavar="DIR",
        help="also publish the report as DIR/results.md with its figures in "
        "DIR/results/ (the project's docs/results.md is made this way); with --quick only "
        "its answers, as DIR/results/verdicts_quick.json",
    )
    r.add_argument(
        "--crosscheck",
        type=Path,
        default=None,
        metavar="FILE",
        help="a crosscheck.json of 'lizard-mj crosscheck' (GNU Octave and the "
        "authors' code; not run here) whose table the report includes",
    )
    r.add_argument("--quiet", action="store_true", help="no progress bars")


def _spec(args, default_timestep: float | None):
    from lizard_mj.biomech.model import morphology
    from lizard_mj.biomech.parallel import EvalSpec

    morphology(args.morphology)  # a clear error for an unknown name, before any worker
    step = args.timestep if args.timestep is not None else default_timestep
    return EvalSpec(
        morphology=args.morphology,
        grm_at=args.grm_at,
        stance=args.stance,
        yaw_hold=args.yaw_hold,
        timestep=step,
    )


def _hold(args):
    from lizard_mj.biomech.optimize import SpeedHold

    return SpeedHold(target=args.speed, tol=args.speed_tol).validate()


def _check_timestep(spec) -> None:
    """Build one simulator here: a bad time step is one clear error, not one per worker."""
    spec.build()


def cmd_optimize(args) -> int:
    """Run ``lizard-mj optimize``."""
    from lizard_mj.biomech.search import run_optimize

    if args.trunk == "free":
        from lizard_mj.cli.free_trunk import optimize_free

        return optimize_free(args, _hold(args))

    spec = _spec(args, None)
    hold = _hold(args)
    out = args.out
    rec = run_optimize(
        out,
        spec=spec,
        backend=args.backend,
        workers=args.workers,
        address=args.address,
        budget=args.budget,
        seed=args.seed,
        sigma0=args.sigma0,
        start=args.start,
        restarts=args.restarts,
        polish=args.polish,
        hold=hold,
        quiet=args.quiet,
        command=command_line(),
        free_period=args.free_period,
        period=args.period,
    )
    folder = Path(rec["folder"])
    if not args.quiet:
        print_optimum(rec)
        print(f"wrote {folder / 'optimum.json'}")
    if rec["interrupted"]:
        print(
            f"lizard-mj: interrupted after {rec['evaluations']} evaluations: the best so far "
            f"is in {folder}; a finished result in {out} is untouched",
            file=sys.stderr,
        )
        return 130
    return 0


def print_optimum(rec: dict) -> None:
    """A few lines on an optimum."""
    print(
        f"optimum: Eq 21 cost {rec['cost_eq21']:.4g} N^2 m^2 at {rec['speed_m_s']:.3f} m/s "
        f"(authors' preset {rec['authors_cost_eq21']:.4g} at {rec['authors_speed_m_s']:.3f} "
        f"m/s; ratio {rec['cost_ratio_vs_authors']:.3f}); {rec['evaluations']} evaluations "
        f"in {rec['wall_s']:.1f} s; stop: {rec['stop']}"
    )
    if rec["polish"]:
        p = rec["polish"]
        verdict = "helped" if p["improved"] else "did not help"
        print(
            f"SLSQP polish {verdict}: f {p['before_f']:.5g} -> {p['after_f']:.5g} "
            f"({100 * p['relative_change']:+.2f} %, {p['evaluations']} evaluations)"
        )
    print("params (deg): " + ", ".join(f"{k} {v:.2f}" for k, v in rec["params_deg"].items()))
    if "period_s" in rec:
        held = "held" if rec.get("period_held_s") is not None else "searched"
        print(f"stride period {1e3 * rec['period_s']:.2f} ms ({held})")
    if rec.get("table5"):
        print(
            f"Table 5: {rec['table5_within_2sd']} of {len(rec['table5'])} rows within 2 SD "
            "of the real lizard: "
            + ", ".join(
                f"{r['quantity'].lower()} {r['ours']:.1f} {r['unit']}" for r in rec["table5"]
            )
        )
    c = rec.get("timestep_check") or {}
    if c.get("ok"):
        print(
            f"half the step ({c['half_timestep_s']:.3g} s) changes the cost by "
            f"{100 * c['cost_rel_change']:+.2f} % and the stride by "
            f"{100 * c['stride_rel_change']:+.2f} %"
        )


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
    if getattr(args, "no_warm_start", False):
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
    if args.figure == "fig10":
        free = args.trunk == "free"
        spec = _free_spec(args) if free else _spec(args, 2e-5)
        _check_timestep(spec)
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
                check_timestep=None if free else 1e-5,
            )
        if not args.quiet:
            print(
                f"fig10: {s['points']} points ({s['computed']} computed now, "
                f"{s['failed']} not runnable) in {s['wall_s']:.1f} s; cost "
                f"{s['cost_min']:.3g} .. {s['cost_max']:.3g} N^2 m^2"
            )
            print(f"wrote {s['table']} and {out / 'fig10.png'}")
        return 0
    spec = _free_spec(args) if args.trunk == "free" else _spec(args, None)
    _check_timestep(spec)
    amps = args.amplitudes or sweeps.FIG13_AMPLITUDES_DEG
    with Evaluator(spec, args.backend, args.workers, args.address) as ev:
        s = sweeps.run_fig13(
            out,
            ev,
            start=gait.preset("authors"),
            amplitudes_deg=amps,
            budget=args.budget,
            seed=args.seed,
            hold=_hold(args),
            resume=args.resume,
            progress=not args.quiet,
            command=command,
            free_period=not args.fixed_period,
            passes=args.passes,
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


def cmd_reproduce(args) -> int:
    """Run ``lizard-mj reproduce``."""
    from lizard_mj import report
    from lizard_mj.reproduce import reproduce

    out = args.out
    if args.crosscheck is not None:
        report.read_crosscheck(args.crosscheck)  # a bad file is one line, before any study
    path = reproduce(
        out,
        quick=args.quick,
        resume=args.resume,
        seed=args.seed,
        backend=args.backend,
        workers=args.workers,
        address=args.address,
        quiet=args.quiet,
        crosscheck=args.crosscheck,
    )
    if args.docs is not None:
        path = report.publish(out, args.docs)
    if not args.quiet:
        print(f"wrote {path}")
    return 0


COMMANDS = {"optimize": cmd_optimize, "sweep": cmd_sweep, "reproduce": cmd_reproduce}
