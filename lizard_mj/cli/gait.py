"""``lizard-mj gait``: one gait of the 33-DOF biomechanical model (sections 3-4)."""

from __future__ import annotations

import argparse
from pathlib import Path

from lizard_mj.cli.argtypes import integer, number
from lizard_mj.cli.common import add_gait_source, command_line, gait_params, refuse_free_only
from lizard_mj.cli.options import (
    PERIOD_RANGE,
    T,
    add_free_model,
    add_model,
    add_period,
    free_model_given,
)
from lizard_mj.defaults import (
    FREE_FALL_TILT_DEG,
    FREE_GROUND,
    FREE_RESIDUAL_SCALE,
    FREE_STANCE_BOUNDS,
    INTEGRATORS,
)

HELP_GAIT = f"""\
Biomechanical model (paper sections 3-4, appendix A2): 15 bodies, 33 DOFs, run forward in
MuJoCo with sine joint motions (Eq 3, Table 3), no-slip hind-foot stance and PD servos; the
joint torques come from mj_inverse. Writes OUT/gait.json (Table 5 quantities, Eq 21 cost,
physics checks), OUT/series.npz (joint angles and torques in the paper's order q1..q33, toe
positions, contact flags, reaction forces) and the figures fig12_tiptoe.png and torques.png,
and prints Table 5 beside the paper's model and the real lizard.

The nine gait parameters (Table 4, radians): waist_amplitude, waist_phase, tail_amplitude,
tail_phase, hip_z_amplitude, hip_z_offset, hip_x_amplitude, hip_y_amplitude, knee_amplitude;
optionally period_s, the stride period in s ({PERIOD_RANGE}; without it T = {T:g} s). --period
runs the same joint motion at another period (3000 steps a period whatever it is).

--trunk free: the lizard carries its own weight. The trunk is free in all six DOFs, gravity
acts, and the hind feet stand on the floor through MuJoCo's frictional contacts (elliptic
cone, torsional friction, --mu), so the ground only pushes; every servo follows the same plan,
the stance ankle driven, from the rail's periodic state. Residual servos on the trunk's height,
roll and pitch (and the GRM servo on its yaw) act at --residuals times their gains: 1 is near
the rail, 0 none. gait.json then says what they supply (residuals, beside the Hicks et al.
2015 thresholds), what the ground does (ground), the trunk's excursions, the periodicity
error and how many periods the lizard keeps going with no residuals at all. A gait that
tips the trunk past {FREE_FALL_TILT_DEG:g} deg or puts it on the ground is an error.

examples:
  lizard-mj gait --preset authors --out results/gait
  lizard-mj gait --preset authors --morphology authors-code --out results/gait-code
  lizard-mj gait --params my_gait.json --out results/mine
  lizard-mj gait --preset authors --period 0.08 --out results/gait-80ms
  lizard-mj gait --preset authors --trunk free --out results/gait-free
  lizard-mj gait --params results/gait/gait.json --out results/again   (a gait.json is a
                                                                        parameter file)"""


def add_parsers(sub) -> None:
    """Add ``gait`` to the ``lizard-mj`` subparsers."""
    g = sub.add_parser(
        "gait",
        help="run the 33-DOF biomechanical model for one gait (Table 5, Fig 12, Eq 21)",
        description=HELP_GAIT,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_gait_source(
        g, "JSON file with the nine parameters by name, in radians (flat, or under 'params')"
    )
    g.add_argument("--out", type=Path, required=True, help="output folder")
    g.add_argument(
        "--periods",
        type=integer("--periods", 2, 1000),
        default=4,
        help=f"stride periods to simulate, the last measured (default %(default)s; T = {T:g} s "
        "each)",
    )
    g.add_argument(
        "--integrator",
        default=INTEGRATORS[0],
        help=f"MuJoCo integrator, one of {', '.join(INTEGRATORS)}: discrete (the default: "
        "constraints and implicit servos solved together, stable with a welded foot), "
        "implicitfast or implicit; Euler is unstable with these servo gains",
    )
    add_model(g, "1e-5 = T/3000")
    add_period(g, f"the parameters' period_s, or T = {T:g} s")
    g.add_argument(
        "--trunk",
        choices=("rail", "free"),
        default="rail",
        help="'rail': the paper's virtual slides hold the trunk's height, roll and pitch and the "
        "welded feet may pull (the default); 'free': six free DOFs on a floor that only pushes",
    )
    g.add_argument(
        "--mu",
        type=number("--mu"),
        default=FREE_GROUND["mu"],
        help="--trunk free: friction coefficient of the ground (> 0, dimensionless; default "
        "%(default)s, MuJoCo's)",
    )
    g.add_argument(
        "--residuals",
        type=number("--residuals"),
        default=FREE_RESIDUAL_SCALE,
        metavar="SCALE",
        help="--trunk free: the residual servos' gains, times the servos' own (0 to 1; "
        "default %(default)s)",
    )
    lo, hi = FREE_STANCE_BOUNDS["stiffness"]
    g.add_argument(
        "--stance-stiffness",
        type=number("--stance-stiffness"),
        default=None,
        metavar="SHARE",
        help=f"--trunk free: the share of their gains the hind legs' servos keep in their "
        f"planned stance ({lo:g} to {hi:g}, dimensionless; default 1, braced)",
    )
    g.add_argument(
        "--stance-depth",
        type=number("--stance-depth"),
        default=None,
        metavar="M",
        help="--trunk free: how far below the floor the stance ankle plans the toe (m, 0 to "
        f"{FREE_STANCE_BOUNDS['depth_m'][1]:g}; default 0, on the floor)",
    )
    g.add_argument(
        "--stance-sweep-phase",
        type=number("--stance-sweep-phase"),
        default=None,
        metavar="RAD",
        help="--trunk free: the phase of the hind legs' fore-aft sweep (hip z) against Table "
        "3's, the touch-down timing (rad, -pi to pi; default 0, the paper's)",
    )
    add_free_model(g)
    g.add_argument("--no-figures", action="store_true", help="write no figures")
    g.add_argument("--quiet", action="store_true", help="print nothing but errors")


def cmd_gait(args) -> int:
    """Run ``lizard-mj gait``."""
    from lizard_mj.biomech import gait, model, study

    params = gait_params(args)
    if args.period is not None:
        params = params.with_period(args.period)
    morph = model.morphology(args.morphology)
    cfg = gait.GaitConfig(
        periods=args.periods, yaw_hold=args.yaw_hold, stance=args.stance
    ).validate()
    out = args.out
    if args.trunk == "rail":
        refuse_free_only(
            (
                ("--stance-stiffness", args.stance_stiffness, None),
                ("--stance-depth", args.stance_depth, None),
                ("--stance-sweep-phase", args.stance_sweep_phase, None),
                *free_model_given(args),
            )
        )
    if args.trunk == "free":
        from lizard_mj.cli.free_trunk import gait_free

        return gait_free(args, params, morph, cfg)
    rec = study.run_gait(
        params,
        preset=(
            args.preset
            if args.preset is None or args.period is None
            else f"{args.preset} at period {args.period:g} s"
        ),
        morph=morph,
        cfg=cfg,
        integrator=args.integrator,
        timestep=args.timestep,
        grm_at=args.grm_at,
        out_dir=out,
        figures=not args.no_figures,
        command=command_line(),
    )
    if not args.quiet:
        source = args.preset or args.params
        print(
            f"gait: {source}, morphology {morph.name}, {args.stance} stance, yaw held "
            f"{args.yaw_hold}"
        )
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


COMMANDS = {"gait": cmd_gait}
