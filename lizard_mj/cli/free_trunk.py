"""``lizard-mj gait --trunk free`` and ``lizard-mj optimize --trunk free``: the free trunk.

The commands' own modules parse the options and hand the free-trunk runs here
(:mod:`lizard_mj.biomech.free`, :mod:`lizard_mj.biomech.free_study`,
:mod:`lizard_mj.biomech.free_search`).
"""

from __future__ import annotations

from lizard_mj import defaults
from lizard_mj.cli.common import command_line
from lizard_mj.errors import LizardInputError


def gait_free(args, params, morph, cfg) -> int:
    """``lizard-mj gait --trunk free``."""
    from lizard_mj.biomech import free, free_study
    from lizard_mj.biomech.compliant import Stance

    if not (0.0 <= args.residuals <= 1.0):
        raise LizardInputError(f"--residuals must be in [0, 1], got {args.residuals:g}")
    if args.grm_at != "root":
        raise LizardInputError("--trunk free takes the GRM at the root (--grm-at root)")
    sim = free.FreeSim(
        morph,
        cfg,
        integrator=args.integrator,
        timestep=args.timestep,
        mu=args.mu,
        contact_timeconst=args.contact_timeconst,
        free_yaw=args.free_yaw,
    )
    given = {
        "stiffness": args.stance_stiffness,
        "depth_m": args.stance_depth,
        "sweep_phase": args.stance_sweep_phase,
    }
    sim.stance = Stance(**{k: v for k, v in given.items() if v is not None}).validate()
    rec = free_study.run_free_gait(
        params,
        preset=args.preset,
        sim=sim,
        residual_scale=args.residuals,
        out_dir=args.out,
        figures=not args.no_figures,
        command=command_line(),
    )
    if not args.quiet:
        from lizard_mj.biomech import study

        r, g, u = rec["residuals"], rec["ground"], rec["without_residuals"]
        print(
            f"gait: {args.preset or args.params} on the free trunk, residuals x{args.residuals:g}"
            + (
                ""
                if sim.stance == Stance()
                else f", stance stiffness {sim.stance.stiffness:g}, depth {sim.stance.depth_m:g} m"
            )
            + (", the yaw free (no GRM servo)" if sim.free_yaw else "")
        )
        print(study.table5(rec))
        print(
            f"\nresidual peak vertical force {r['vertical_force_bw']['peak']:.3g} BW, feet's "
            f"vertical impulse {g['vertical_impulse_over_mgT']:.3g} m g T; trunk excursion "
            f"{rec['trunk_excursion']['height_mm']:.2f} mm, roll "
            f"{rec['trunk_excursion']['roll_deg']:.2f} deg, pitch "
            f"{rec['trunk_excursion']['pitch_deg']:.2f} deg; with no residuals it keeps "
            f"{u['strides_kept']} strides of {u['periods_run']}"
            + (
                f", then falls after {u['periods_up']:.2f} periods ({u['fall_reason']})"
                if u["fell"]
                else ""
            )
        )
        print(f"wrote {args.out / 'gait.json'}")
    return 0


def optimize_free(args, hold) -> int:
    """``lizard-mj optimize --trunk free`` (``hold``: the speed hold of the command)."""
    from lizard_mj.biomech import free_search

    if args.polish or args.address or args.backend == "ray":
        raise LizardInputError(
            "--trunk free runs one CMA-ES on its own process pool (--workers): drop --polish, "
            "--address and --backend ray"
        )
    if args.period is not None or args.stance != "weld" or args.grm_at != "root":
        raise LizardInputError(
            "--trunk free takes the period free (--free-period) or T, the weld rail's plan and "
            "the GRM at the root: drop --period, --stance and --grm-at"
        )
    budget = (
        args.budget
        if args.budget != defaults.OPTIMIZE["budget"]
        else defaults.FREE_SEARCH["budget"]
    )
    rec = free_search.optimize_free(
        args.out,
        budget=budget,
        seed=args.seed,
        sigma0=args.sigma0,
        free_period=args.free_period,
        hold=hold,
        body=args.body,
        residual_weight=args.residual_weight,
        impulse_weight=args.impulse_weight,
        morph=args.morphology,
        timestep=args.timestep,
        mu=args.mu,
        periods=args.periods,
        contact_timeconst=args.contact_timeconst,
        free_yaw=args.free_yaw,
        workers=args.workers,
        quiet=args.quiet,
        command=command_line(),
    )
    if not args.quiet:
        r, u = rec["residuals"], rec["without_residuals"]
        print(
            f"free-trunk optimum: f {rec['objective']:.4g} (authors' {rec['authors']['f']:.4g}), "
            f"Eq 21 {rec['cost_eq21']:.4g} N^2 m^2, residual effort "
            f"{rec['residual_effort_N2m2']:.4g} N^2 m^2 at {rec['speed_m_s']:.3f} m/s; "
            f"{rec['evaluations']} evaluations in {rec['wall_s']:.1f} s"
            + (
                f" (CMA-ES stopped itself before the budget: {', '.join(rec['stop'])})"
                if rec["evaluations"] < rec["budget"]
                else ""
            )
        )
        print(
            f"residual vertical peak {r['vertical_force_bw']['peak']:.3g} BW (Hicks limit "
            f"{r['thresholds']['peak_force_limit_N'] / r['body_weight_N']:.3g} BW); without "
            f"residuals it keeps {u['strides_kept']} strides; Table 5: "
            f"{rec['table5_within_2sd']} of {len(rec['table5'])} rows within 2 SD"
        )
        print(f"wrote {args.out / 'optimum.json'}")
    return 0
