"""``lizard-mj``: a thin command line over the library.

Every error in the input comes out as one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from lizard_mj.argtypes import number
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


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line: ``lizard-mj: error: ...``, exit 2."""

    def error(self, message: str):
        self.exit(2, f"lizard-mj: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``lizard-mj``."""
    p = _Parser(
        prog="lizard-mj",
        description="MuJoCo testbed for the biomechanics of bipedal running lizards "
        "(Kim, Kim, Park & Seo, PLOS ONE 2020).",
    )
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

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
        default="rigid",
        help="bound on the peak ground reaction moment |M_z|: 'rigid' (the unbent "
        "body's peak, default), 'min' (5%% above the smallest reachable peak), "
        "'none', or a value in N m",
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
        metavar="{RK4,Euler,implicit,implicitfast}",
        default="RK4",
        help="MuJoCo integrator: RK4 (the paper's, default), Euler, implicit, implicitfast",
    )
    t.add_argument(
        "--timestep",
        metavar="S",
        type=number("timestep"),
        default=None,
        help="integration step (s); must divide Tp = 0.092 s (default 2.5e-5)",
    )
    t.add_argument(
        "--warmup-periods",
        metavar="N",
        type=int,
        default=1,
        help="periods simulated before the measured one (default: 1)",
    )
    t.add_argument(
        "--threads",
        metavar="N",
        type=int,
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
    t.add_argument("--video", type=Path, default=None, metavar="FILE.mp4",
                   help="also render the (first) variant's optimum offscreen to this MP4 "
                   "(see lizard-mj render --help)")  # fmt: skip
    from lizard_mj.cli_render import add_video_options

    add_video_options(t, slowdown=10.0, camera="top")

    g = sub.add_parser(
        "gait",
        help="run the 33-DOF biomechanical model for one gait (Table 5, Fig 12, Eq 21)",
        description=HELP_GAIT,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    src = g.add_mutually_exclusive_group(required=True)
    src.add_argument("--preset", help="a named gait: 'authors' (the authors' published "
                     "optimum) or 'optimum' (our CMA-ES optimum of Eq 21 at 4 m/s)")
    src.add_argument(
        "--params",
        type=Path,
        metavar="FILE.json",
        help="JSON file with the nine parameters by name, in radians (flat, or under 'params')",
    )
    g.add_argument("--out", type=Path, required=True, help="output folder")
    g.add_argument(
        "--morphology",
        default="paper",
        help="'paper' (Table 2, default) or 'authors-code' (lengths 55/44/80 mm, masses "
        "4.4/2.76/2.0 g, shoulder/hip offsets of the authors' code)",
    )
    g.add_argument(
        "--periods", type=int, default=4, help="stride periods to simulate, the last measured "
        "(default 4; T = 0.03 s each)",
    )  # fmt: skip
    g.add_argument(
        "--timestep", type=number("timestep"), default=None,
        help="MuJoCo time step in s (default 1e-5 = T/3000); must divide T = 0.03 s",
    )  # fmt: skip
    g.add_argument(
        "--integrator", default="implicitfast",
        help="MuJoCo integrator: implicitfast (default) or implicit (10x better momentum "
        "conservation in flight, 1.5x slower); Euler is unstable with these servo gains",
    )  # fmt: skip
    g.add_argument(
        "--yaw-hold", choices=("always", "stance"), default="always",
        help="when the GRM servo holds the pelvis yaw: all stride as the paper prescribes "
        "(default) or only while a hind foot is on the ground",
    )  # fmt: skip
    g.add_argument(
        "--grm-at", choices=("root", "pelvis"), default="root",
        help="where the GRM (the external yaw moment holding the pelvis yaw) acts: on the "
        "paper's virtual yaw joint q3 at the head (default), or on the pelvis, where the stance "
        "legs attach (then the waist no longer carries it)",
    )  # fmt: skip
    g.add_argument("--no-figures", action="store_true", help="write no figures")
    g.add_argument("--quiet", action="store_true", help="print nothing but errors")

    from lizard_mj.cli_render import add_parsers as add_render
    from lizard_mj.cli_search import add_parsers

    add_parsers(sub)
    add_render(sub)
    return p


HELP_GAIT = """\
Biomechanical model (paper sections 3-4, appendix A2): 15 bodies, 33 DOFs, run forward in
MuJoCo with sine joint motions (Eq 3, Table 3), no-slip hind-foot stance and PD servos; the
joint torques come from mj_inverse. Writes OUT/gait.json (Table 5 quantities, Eq 21 cost,
physics checks), OUT/series.npz (joint angles and torques in the paper's order q1..q33, toe
positions, contact flags, reaction forces) and the figures fig12_tiptoe.png and torques.png,
and prints Table 5 beside the paper's model and the real lizard.

The nine gait parameters (Table 4, radians): waist_amplitude, waist_phase, tail_amplitude,
tail_phase, hip_z_amplitude, hip_z_offset, hip_x_amplitude, hip_y_amplitude, knee_amplitude.

examples:
  lizard-mj gait --preset authors --out results/gait
  lizard-mj gait --preset authors --morphology authors-code --out results/gait-code
  lizard-mj gait --params my_gait.json --out results/mine
  lizard-mj gait --params results/gait/gait.json --out results/again   (a gait.json is a
                                                                        parameter file)"""


def _writable(out: Path) -> Path:
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write_test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise LizardInputError(f"cannot write to output folder {out}: {exc.strerror}") from None
    return out


def _morphology(args, base):
    from lizard_mj.three_link.model import Morphology

    lengths = tuple(v * 1e-3 for v in args.lengths) if args.lengths else base.lengths
    masses = tuple(v * 1e-3 for v in args.masses) if args.masses else base.masses
    widths = tuple(v * 1e-3 for v in args.widths) if args.widths else base.widths
    return Morphology(lengths=lengths, masses=masses, widths=widths).validate()


def _deg_vector(v):
    from lizard_mj.three_link.sim import Undulation

    return Undulation.from_degrees(*v).vector()


TABLE_KEYS = (
    ("variant", "{}"),
    ("waist_amplitude_deg", "{:.1f}"),
    ("waist_phase_rad", "{:+.3f}"),
    ("tail_amplitude_deg", "{:.1f}"),
    ("tail_phase_rad", "{:+.3f}"),
    ("cost", "{:.3e}"),
    ("cost_ratio_vs_rigid", "{:.2e}"),
    ("grm_peak_Nm", "{:.4f}"),
    ("s_shape", "{}"),
    ("phase_error_waist_T", "{:.3f}"),
    ("phase_error_tail_T", "{:.3f}"),
    ("converged", "{}"),
)


def format_table(records: list[dict]) -> str:
    """Markdown table of the key results, one row per variant."""
    head = "| " + " | ".join(k for k, _ in TABLE_KEYS) + " |"
    rule = "|" + "---|" * len(TABLE_KEYS)
    rows = []
    for r in records:
        cells = []
        for k, fmt in TABLE_KEYS:
            v = r.get(k)
            cells.append("n/a" if v is None else fmt.format(v))
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join([head, rule, *rows])


def cmd_theory(args) -> int:
    """Run ``lizard-mj theory``."""
    from tqdm import tqdm

    from lizard_mj.records import json_default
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

        if args.video.suffix.lower() != ".mp4":
            raise LizardInputError(f"--video must name an .mp4 file, got {args.video}")
        check_video(args.camera, args.fps, args.slowdown, args.width, args.height)
    out = _writable(args.out)

    records = []
    per_variant = (1 if evaluate is not None else len(starts)) + (
        0 if args.no_integrator_check else len(study.INTEGRATORS) + 1
    )
    if grm == "min":  # the search for the smallest GRM, and one more start from its point
        per_variant += len(optimize.DEFAULT_STARTS) + (0 if evaluate is not None else 1)
    total = len(names) * per_variant
    with tqdm(total=total, desc="theory", unit="run", disable=args.quiet, file=sys.stderr) as bar:
        for n in names:
            bar.set_postfix_str(f"variant {n}")
            folder = out / n if len(names) > 1 else out
            rec = study.run_theory(
                n + (" (custom)" if custom else ""),
                morphs[n],
                cfg,
                grm_max=grm,
                evaluate_only=evaluate,
                starts=starts,
                integrator=args.integrator,
                timestep=args.timestep,
                nthread=args.threads,
                check_integrators=not args.no_integrator_check,
                out_dir=folder,
                figures=not args.no_figures,
                progress=bar.update,
            )
            if evaluate is not None:
                bar.update(1)
            records.append(rec)
    table = format_table(records)
    if len(names) > 1:
        (out / "summary.json").write_text(json.dumps(records, indent=2, default=json_default))
        (out / "summary.md").write_text(table + "\n")
    if not args.quiet:
        print(table)
        print(f"\nwrote {out}")
    if args.video is not None:
        from lizard_mj.render import theory_video
        from lizard_mj.three_link.sim import ThreeLinkSim, Undulation

        rec = records[0]
        x = Undulation.from_degrees(rec["waist_amplitude_deg"], rec["waist_phase_rad"],
                                    rec["tail_amplitude_deg"], rec["tail_phase_rad"]).vector()
        sim = ThreeLinkSim(morphs[names[0]], cfg, integrator=args.integrator,
                           timestep=args.timestep, nthread=1)  # fmt: skip
        info = theory_video(sim, x, args.video, camera=args.camera, fps=args.fps,
                            slowdown=args.slowdown, width=args.width, height=args.height,
                            progress=not args.quiet)  # fmt: skip
        if not args.quiet:
            print(f"wrote {info['path']}: {info['frames']} frames")
    return 0


def cmd_gait(args) -> int:
    """Run ``lizard-mj gait``."""
    from lizard_mj.biomech import gait, model, study

    params = gait.preset(args.preset) if args.preset else gait.GaitParams.from_json(args.params)
    morph = model.morphology(args.morphology)
    cfg = gait.GaitConfig(periods=args.periods, yaw_hold=args.yaw_hold).validate()
    out = _writable(args.out)
    rec = study.run_gait(
        params,
        preset=args.preset,
        morph=morph,
        cfg=cfg,
        integrator=args.integrator,
        timestep=args.timestep,
        grm_at=args.grm_at,
        out_dir=out,
        figures=not args.no_figures,
        command=["lizard-mj", *sys.argv[1:]],
    )
    if not args.quiet:
        source = args.preset or args.params
        print(f"gait: {source}, morphology {morph.name}, GRM on the {args.grm_at}")
        print(study.table5(rec))
        print(
            f"\ncost Eq 21 {rec['cost_eq21']:.4g} N^2 m^2, "
            f"GRM peak {rec['grm_peak_Nm']:.3g} N m, "
            f"GRF peak {rec['grf_peak_N']:.3g} N, toe slip {rec['toe_slip_mm_max']:.3f} mm, "
            f"tracking rms {rec['tracking_rms_deg']:.2f} deg, "
            f"fwd/inv {rec['fwd_inv_max_rel_err']:.1e}"
        )
        print(f"wrote {out / 'gait.json'}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``lizard-mj`` console script."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:  # MuJoCo opens the MUJOCO_GL backend's library when it is imported
        import mujoco  # noqa: F401
    except Exception as exc:
        from lizard_mj.render import _gl_help

        print(f"lizard-mj: error: {_gl_help(exc)}", file=sys.stderr)
        return 2
    # MuJoCo prints its warnings (and appends them to MUJOCO_LOG.TXT in the working folder);
    # the simulators count them per run and stop with one clear line, so keep them quiet here.
    from lizard_mj.mjutil import quiet_mujoco

    quiet_mujoco()
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "theory":
            return cmd_theory(args)
        if args.command == "gait":
            return cmd_gait(args)
        from lizard_mj.cli_render import dispatch as dispatch_render
        from lizard_mj.cli_search import dispatch

        rc = dispatch(args)
        if rc is None:
            rc = dispatch_render(args)
        if rc is not None:
            return rc
    except LizardInputError as exc:
        print(f"lizard-mj: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("lizard-mj: interrupted", file=sys.stderr)
        return 130
    parser.error(f"unknown command {args.command}")
    return 2


if __name__ == "__main__":
    sys.exit(main())
