"""``lizard-mj theory``: the three-link model (section 2, appendix A1, Figs 5-6)."""

from __future__ import annotations

import argparse
from pathlib import Path

from lizard_mj import defaults, paper
from lizard_mj.cli.argtypes import integer, number, parallel
from lizard_mj.cli.render import add_video_options
from lizard_mj.errors import LizardInputError

HELP_THEORY = """\
Three-link theoretical model (paper section 2, appendix A1): find the waist and tail
undulation J_d,i = a_i sin(2 pi t/Tp + b_i) (Eq 1) that minimises the squared joint torque
F = integral of Tbw^2 + Tbt^2 over one period (Eq 2) with SLSQP, while the pelvis yaw
follows q2 = 20 deg sin(2 pi t/Tp), Tp = 0.092 s, and the ground pushes with the sine forces
of Fig 4. Writes OUT/theory.json, OUT/series.npz and the figures (Fig 5 snapshots, Fig 6
phase comparison, torques). With --variant all, one sub-folder per variant and a summary.

Angles: amplitudes in degrees, phases in radians relative to the pelvis sine, both joints
counter-clockwise seen from above, relative to the posterior body.

examples:
  lizard-mj theory --variant a --out results/theory/a
  lizard-mj theory --variant all --out results/theory
  lizard-mj theory --evaluate 28 -3.12 28 3.12 --out results/eval --no-integrator-check
  lizard-mj theory --lengths 70 42 90 --masses 4 4 2.5 --grm-max min --out results/custom"""


def add_parsers(sub) -> None:
    """Add ``theory`` to the ``lizard-mj`` subparsers."""
    t = sub.add_parser(
        "theory",
        help="three-link model: SQP minimisation of the waist and tail torques (Figs 5, 6)",
        description=HELP_THEORY,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    t.add_argument(
        "--variant",
        metavar="{a,b,c,d,e,all}",
        default="a",
        help="Fig 5 morphology a, b, c, d, e, or 'all' for every one (default: a)",
    )
    t.add_argument(
        "--out",
        metavar="DIR",
        type=Path,
        default=Path("results/theory"),
        help="output folder (default: results/theory)",
    )
    for flag, quantity, letter, unit, extra in (
        ("--lengths", "length", "L", "mm", ""),
        ("--masses", "mass", "M", "g", ""),
        ("--widths", "width", "W", "mm", "; default 16.5 13 4.5"),
    ):
        t.add_argument(
            flag,
            nargs=3,
            type=number(quantity),
            metavar=tuple(f"{letter}{i}" for i in (1, 2, 3)),
            help=f"override anterior, posterior, tail {quantity} ({unit}){extra}",
        )
    undulation = ("A1_DEG", "B1_RAD", "A2_DEG", "B2_RAD")
    t.add_argument(
        "--evaluate",
        nargs=4,
        type=number("undulation value"),
        metavar=undulation,
        help="evaluate this waist amplitude (deg), waist phase (rad), tail "
        "amplitude (deg), tail phase (rad) instead of optimising",
    )
    t.add_argument(
        "--start",
        nargs=4,
        type=number("start value"),
        action="append",
        metavar=undulation,
        help="SLSQP start (repeatable); default: 15 deg with every in/anti-phase "
        "pairing of waist and tail (4 starts)",
    )
    t.add_argument(
        "--grm-max",
        metavar="{rigid,min,none,N_M}",
        default="min",
        help="bound on the peak ground reaction moment |M_z|: 'min' (default: 5%% above "
        "the smallest reachable peak, the paper's 'GRM set to a minimum value', section "
        "2C), 'rigid' (the unbent body's peak; it never binds), 'none', or a value in N m",
    )
    t.add_argument(
        "--first-stance",
        choices=("left", "right"),
        default="left",
        help="foot in mid-stance at t = 0 of the pelvis sine (default: left, as the "
        "paper's section 2B implies; 'right' for a sensitivity check)",
    )
    t.add_argument(
        "--integrator",
        metavar="{" + ",".join(defaults.THREE_LINK_INTEGRATORS) + "}",
        default=defaults.THREE_LINK_INTEGRATORS[0],
        help="MuJoCo integrator: "
        + ", ".join(defaults.THREE_LINK_INTEGRATORS)
        + " (default %(default)s, the paper's)",
    )
    t.add_argument(
        "--timestep",
        metavar="S",
        type=number("timestep"),
        default=None,
        help=f"integration step (s); must divide Tp = {paper.THEORY_PERIOD:g} s (default: the "
        "model file's 2.5e-5)",
    )
    t.add_argument(
        "--warmup-periods",
        metavar="N",
        type=integer("--warmup-periods", 0, 100),
        default=1,
        help="periods simulated before the measured one (default: 1)",
    )
    t.add_argument(
        "--threads",
        metavar="N",
        type=parallel("--threads"),
        default=None,
        help="threads for the batched rollouts (default: all cores)",
    )
    t.add_argument(
        "--no-integrator-check",
        action="store_true",
        help="skip re-evaluating the optimum under every MuJoCo integrator",
    )
    t.add_argument("--no-figures", action="store_true", help="write no figures")
    t.add_argument("--quiet", action="store_true", help="no progress bar, no table")
    t.add_argument(
        "--video",
        type=Path,
        default=None,
        metavar="FILE.mp4",
        help="also render the (first) variant's optimum offscreen to this MP4 "
        "(see lizard-mj render --help)",
    )
    add_video_options(
        t, slowdown=defaults.THEORY_VIDEO["slowdown"], camera=defaults.THEORY_VIDEO["camera"]
    )


def _morphology(args, base):
    from lizard_mj.three_link.model import Morphology

    lengths = tuple(v * 1e-3 for v in args.lengths) if args.lengths else base.lengths
    masses = tuple(v * 1e-3 for v in args.masses) if args.masses else base.masses
    widths = tuple(v * 1e-3 for v in args.widths) if args.widths else base.widths
    return Morphology(lengths=lengths, masses=masses, widths=widths).validate()


def _deg_vector(v):
    from lizard_mj.three_link.sim import Undulation

    return Undulation.from_degrees(*v).vector()


def cmd_theory(args) -> int:
    """Run ``lizard-mj theory``."""
    from lizard_mj.three_link import model, optimize, study
    from lizard_mj.three_link.sim import TheoryConfig

    names = list(model.VARIANTS) if args.variant == "all" else [args.variant]
    bases = {n: model.variant(n) for n in names}
    custom = bool(args.lengths or args.masses or args.widths)
    morphs = {n: _morphology(args, b) for n, b in bases.items()}
    grm = study.parse_grm_max(args.grm_max)
    evaluate = _deg_vector(args.evaluate) if args.evaluate else None
    starts = (
        tuple(tuple(_deg_vector(s)) for s in args.start) if args.start else optimize.DEFAULT_STARTS
    )
    if args.warmup_periods < 0:
        raise LizardInputError(f"--warmup-periods must be >= 0, got {args.warmup_periods}")
    if args.threads is not None and args.threads < 1:
        raise LizardInputError(f"--threads must be >= 1, got {args.threads}")
    cfg = TheoryConfig(first_stance=args.first_stance, warmup_periods=args.warmup_periods)
    if args.video is not None:
        from lizard_mj.render import check_video

        runs = cfg.warmup_periods + cfg.measure_periods
        video = (args.camera, args.fps, args.slowdown, args.width, args.height)
        check_video(args.video, *video, runs * cfg.period, "video")  # before any work
    from lizard_mj.three_link.sim import ThreeLinkSim

    # The integrator and the step are checked here, before the progress bar and any work;
    # the video renders on this simulator.
    sim = ThreeLinkSim(
        morphs[names[0]], cfg, integrator=args.integrator, timestep=args.timestep, nthread=1
    )
    out = args.out
    records = study.run_variants(
        morphs,
        out,
        cfg,
        grm_max=grm,
        evaluate_only=evaluate,
        starts=starts,
        integrator=args.integrator,
        timestep=args.timestep,
        nthread=args.threads,
        check_integrators=not args.no_integrator_check,
        figures=not args.no_figures,
        custom=custom,
        quiet=args.quiet,
    )
    if not args.quiet:
        print(study.format_table(records))
        print(f"\nwrote {out}")
    if args.video is not None:
        from lizard_mj.render import theory_video
        from lizard_mj.three_link.sim import Undulation

        rec = records[0]
        x = Undulation.from_degrees(
            rec["waist_amplitude_deg"],
            rec["waist_phase_rad"],
            rec["tail_amplitude_deg"],
            rec["tail_phase_rad"],
        ).vector()
        info = theory_video(
            sim,
            x,
            args.video,
            camera=args.camera,
            fps=args.fps,
            slowdown=args.slowdown,
            width=args.width,
            height=args.height,
            progress=not args.quiet,
        )
        if not args.quiet:
            print(f"wrote {info['path']}: {info['frames']} frames")
    return 0


COMMANDS = {"theory": cmd_theory}
