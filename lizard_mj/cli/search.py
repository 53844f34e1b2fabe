"""``lizard-mj optimize``: the Eq 21 search (CMA-ES, SLSQP polish), rail or free trunk.

A thin command over :mod:`lizard_mj.biomech.search` (and :mod:`lizard_mj.cli.free_trunk`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lizard_mj import defaults
from lizard_mj.biomech.gait import GaitConfig
from lizard_mj.cli.argtypes import integer, number, seed
from lizard_mj.cli.common import command_line, refuse_free_only
from lizard_mj.cli.help_text import HELP_OPTIMIZE
from lizard_mj.cli.options import (
    PERIOD_RANGE,
    T,
    add_engine,
    add_free_model,
    add_period,
    add_speed,
    eval_spec,
    free_model_given,
    speed_hold,
)

_OPT = defaults.OPTIMIZE


def add_parsers(sub) -> None:
    """Add ``optimize`` to the ``lizard-mj`` subparsers."""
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
        "--impulse-weight",
        type=number("--impulse-weight"),
        default=0.0,
        help="--trunk free: w_J of a term w_J J^2 added to f, J the residual servos' vertical "
        "impulse over a period in m g T (the weight the feet leave to them; >= 0, default "
        "%(default)s: none)",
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
        "--periods",
        type=integer("--periods", 2, 1000),
        default=None,
        help="--trunk free: stride periods each candidate runs from the rail's state, the "
        f"last measured (2-1000; default {GaitConfig().periods}, the rail's)",
    )
    add_free_model(o)
    o.add_argument(
        "--mu",
        type=number("--mu"),
        default=defaults.FREE_GROUND["mu"],
        help="--trunk free: friction coefficient of the ground (> 0; default %(default)s)",
    )
    add_engine(o, "1e-5 = T/3000")


def cmd_optimize(args) -> int:
    """Run ``lizard-mj optimize``."""
    from lizard_mj.biomech.search import run_optimize

    if args.trunk == "free":
        from lizard_mj.cli.free_trunk import optimize_free

        return optimize_free(args, speed_hold(args))
    refuse_free_only(
        (
            ("--residual-weight", args.residual_weight, defaults.FREE_SEARCH["residual_weight"]),
            ("--impulse-weight", args.impulse_weight, 0.0),
            ("--body", args.body, "free"),
            ("--mu", args.mu, defaults.FREE_GROUND["mu"]),
            ("--periods", args.periods, None),
            *free_model_given(args),
        )
    )

    spec = eval_spec(args, None)
    hold = speed_hold(args)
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


COMMANDS = {"optimize": cmd_optimize}
