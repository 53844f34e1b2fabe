"""``lizard-mj crosscheck``: the 33-DOF model against the authors' own code (GNU Octave)."""

from __future__ import annotations

import argparse
from pathlib import Path

from lizard_mj.cli.common import command_line
from lizard_mj.errors import LizardInputError

HELP = """\
Run the authors' public MATLAB code (imationzzz/LizardSimulation, RunLizard.m) under GNU
Octave for each gait and compare it with this project's 33-DOF model: their joint points,
stance flags, ground height and centre of mass step by step against their stance rule run
on our model's kinematics; stride length (mm), speed (m/s), stride width (mm), duty factor,
hip height (mm) beside our no-slip models; their joint-space inertia and gravity vector
against MuJoCo's; their joint torques (N m) over a window of steps against their own
flight and stance rules evaluated on MuJoCo's dynamics. Nothing of theirs is copied: a
derived script is written to a temporary folder and run with their folder on Octave's path.
Each gait takes about a minute (their kinematics) plus about a second per torque step.

Needs GNU Octave (Debian/Ubuntu: apt-get install octave) and a checkout of their repository:
  git clone https://github.com/imationzzz/LizardSimulation

Writes OUT/crosscheck.json (per quantity the largest difference and where), OUT/crosscheck.md
(the tables) and per gait toe_paths_<gait>.png and torques_<gait>.png. Without --preset or
--params: five gaits (authors, optimum, authors-body-still, authors-body-40,
authors-long-legs; lizard_mj.crosscheck.study.default_gaits).

examples:
  lizard-mj crosscheck --authors-repo ~/LizardSimulation --out results/crosscheck
  lizard-mj crosscheck --authors-repo ~/LizardSimulation --preset authors \\
      --torque-window 3170:3200 --out results/xc"""


def add_parsers(sub) -> None:
    """Add ``crosscheck`` to the ``lizard-mj`` subparsers."""
    c = sub.add_parser(
        "crosscheck",
        help="compare the 33-DOF model with the authors' code (GNU Octave)",
        description=HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    c.add_argument(
        "--authors-repo",
        type=Path,
        required=True,
        metavar="DIR",
        help="checkout of imationzzz/LizardSimulation",
    )
    c.add_argument("--out", type=Path, required=True, help="output folder")
    c.add_argument(
        "--preset",
        action="append",
        default=[],
        metavar="NAME",
        help="a named gait (authors, optimum); repeatable",
    )
    c.add_argument(
        "--params",
        action="append",
        default=[],
        type=Path,
        metavar="FILE.json",
        help="a parameter file (nine Table 4 values, rad); repeatable",
    )
    c.add_argument(
        "--torque-window",
        metavar="START:STOP",
        help="their steps (1-based, STOP exclusive, at most 400) whose torques are "
        "compared; default: 40 steps around the left lift-off in the last period",
    )
    c.add_argument(
        "--docs",
        type=Path,
        metavar="DIR",
        help="also write DIR/crosscheck.md and its figures (DIR/crosscheck/); with "
        "--no-gaits DIR/crosscheck_fig10.md",
    )
    c.add_argument(
        "--fig10",
        type=Path,
        metavar="FIG10.parquet",
        help="also compare this `sweep fig10` table with their Fig 10 spreadsheets (per "
        "panel Spearman rho under 16 phase conventions, waist dominance, spread; no Octave "
        "needed); best at a resolution dividing 40, e.g. --resolution 8",
    )
    c.add_argument(
        "--no-gaits",
        action="store_true",
        help="run no gait under Octave (with --fig10: the Fig 10 comparison alone)",
    )
    c.add_argument("--quiet", action="store_true", help="no progress bars")


def cmd_crosscheck(args) -> int:
    """Run ``lizard-mj crosscheck``."""
    from lizard_mj.biomech.gait import GaitParams, preset
    from lizard_mj.crosscheck import authors_run, study
    from lizard_mj.outputs import OutputSet
    from lizard_mj.records import writable_dir

    authors_run.check_repo(args.authors_repo)
    if args.no_gaits and (args.preset or args.params):
        raise LizardInputError("--no-gaits runs no gait: drop --preset and --params")
    if args.no_gaits and args.fig10 is None:
        raise LizardInputError("--no-gaits leaves nothing to compare: give --fig10 TABLE")
    if args.fig10 is not None:
        from lizard_mj.crosscheck import fig10

        fig10.read_our_table(args.fig10)
        fig10.read_authors_fig10(args.authors_repo)
    if not args.no_gaits:
        authors_run.find_octave()
    window = study.parse_window(args.torque_window)
    gaits = [(n, preset(n)) for n in args.preset]
    gaits += [(p.stem, GaitParams.from_json(p)) for p in args.params]
    if not gaits and not args.no_gaits:
        gaits = study.default_gaits()
    writable_dir(args.out)
    with OutputSet(args.out) as out:
        doc = study.run_crosscheck(
            args.authors_repo,
            gaits,
            out,
            window,
            command_line(),
            progress=not args.quiet,
            fig10_table=args.fig10,
        )
        out.commit(last=["crosscheck.json"])
    if args.docs is not None:
        import shutil

        writable_dir(args.docs)
        # the Fig 10 comparison alone goes beside the gaits' cross-check, not over it
        stem = "crosscheck_fig10" if args.no_gaits else "crosscheck"
        with OutputSet(args.docs) as docs:
            pngs = sorted(p.name for p in args.out.glob("*.png"))
            for name in pngs:
                shutil.copyfile(args.out / name, docs.path(f"crosscheck/{name}"))
            shutil.copyfile(args.out / "crosscheck.json", docs.path(f"crosscheck/{stem}.json"))
            md = (args.out / "crosscheck.md").read_text(encoding="utf-8")
            md += "\n" + "\n".join(f"![{n}](crosscheck/{n})" for n in pngs) + "\n"
            docs.write_text(f"{stem}.md", md)
            docs.commit(last=[f"{stem}.md"])
    for r in doc["gaits"]:
        k, m = r["kinematics"], r["metrics"]["stride_length_mm"]
        print(
            f"{r['gait']}: stride theirs {m['authors_code']:.2f} mm, our replica "
            f"{m['our_sliding_replica']:.2f}, our forward {m['our_forward_model']:.2f}; "
            f"J points {k['points_J1_J20_m']['max_abs']:.2g} m, flags differing "
            f"{k['stance_flag_mismatches']}"
        )
    if doc["fig10"] is not None:
        f = doc["fig10"]
        best = f["best_convention"]
        print(
            f"Fig 10: mean per-panel rho {f['conventions'][best]['mean_rho']:+.3f} with their "
            f"phases read as {best}; waist dominance ours {f['waist_dominance']['ours']:.2f}, "
            f"theirs {f['waist_dominance']['theirs']:.2f}"
        )
    print(f"wrote {args.out / 'crosscheck.json'} and crosscheck.md")
    return 0


COMMANDS = {"crosscheck": cmd_crosscheck}
