"""Option sets the commands share, their defaults and ranges read from the library's constants.

One definition for each fact: a default here is the library's own (:mod:`lizard_mj.defaults`,
:mod:`lizard_mj.paper`), a range is the constant the library checks against, and the help
strings show them through ``%(default)s`` or the constant's value.
"""

from __future__ import annotations

import argparse

from lizard_mj import defaults, paper
from lizard_mj.biomech.gait import PERIOD_BOUNDS_S
from lizard_mj.cli.argtypes import number, parallel

#: The stride period's bounds as help strings show them.
PERIOD_RANGE = f"{PERIOD_BOUNDS_S[0]:g}-{PERIOD_BOUNDS_S[1]:g} s"
PERIOD_RANGE_MS = f"{1e3 * PERIOD_BOUNDS_S[0]:g}-{1e3 * PERIOD_BOUNDS_S[1]:g} ms"
#: The paper's stride period T (s), section 4.
T = paper.GAIT_PERIOD


def add_free_model(p) -> None:
    """``--contact-timeconst`` and ``--free-yaw``: the free trunk's ground and yaw."""
    p.add_argument(
        "--contact-timeconst",
        type=number("--contact-timeconst"),
        default=None,
        metavar="S",
        help="--trunk free: the time constant of the soles' contact with the floor (s, 2 steps "
        f"to {defaults.FREE_TIMECONST_MAX_S:g} s: a foot pad or a yielding ground; default "
        f"{defaults.FREE_GROUND['timeconst_s']:g})",
    )
    p.add_argument(
        "--free-yaw",
        action="store_true",
        help="--trunk free: no GRM servo at any --residuals: the residuals hold the trunk's "
        "height, roll and pitch only, and the yaw is what the body and the feet's friction "
        "make of it",
    )


def free_model_given(args) -> tuple:
    """:func:`add_free_model`'s flags as ``(flag, value, default)`` for ``refuse_free_only``."""
    return (
        ("--free-yaw", args.free_yaw, False),
        ("--contact-timeconst", args.contact_timeconst, None),
    )


def add_backend(p: argparse.ArgumentParser) -> None:
    """``--backend``, ``--workers``, ``--address``: where the gait evaluations run."""
    p.add_argument(
        "--backend",
        choices=defaults.BACKENDS,
        default=defaults.DEFAULT_BACKEND,
        help="where the gait evaluations run: serial, a thread pool, spawned processes, or Ray "
        "(local instance, or a cluster with --address); default %(default)s",
    )
    p.add_argument(
        "--workers",
        type=parallel("--workers"),
        default=None,
        help="parallel workers (default: every core)",
    )
    p.add_argument(
        "--address",
        default=None,
        help="Ray cluster address, e.g. ray://head:10001 (--backend ray only)",
    )


def add_contact_model(p: argparse.ArgumentParser) -> None:
    """``--stance`` and ``--yaw-hold``: the stance contact and when the pelvis yaw is held."""
    p.add_argument(
        "--stance",
        choices=defaults.STANCE_MODELS,
        default=defaults.STANCE_MODELS[0],
        help="stance contact: 'weld' (the paper's Eq 11: the foot held in position, heading "
        "and roll, pitching about the toe; the ground's moment on it is the GRM) or 'connect' "
        "(the toe alone pinned; the GRM servo at the head holds the yaw); default %(default)s",
    )
    p.add_argument(
        "--yaw-hold",
        choices=defaults.YAW_HOLDS,
        default=defaults.YAW_HOLDS[0],
        help="when the pelvis yaw is held on 20 deg sin(2 pi t/T): all stride as the paper "
        "prescribes ('always'; in flight by the GRM servo at the head) or only while a hind "
        "foot is on the ground ('stance': no external moment in flight); default %(default)s",
    )


def add_model(p: argparse.ArgumentParser, default_timestep: str) -> None:
    """The model of an evaluation: morphology, contact, where the GRM acts, the time step."""
    p.add_argument(
        "--morphology",
        default="paper",
        help=f"one of {', '.join(defaults.MORPHOLOGY_NAMES)}: 'paper' is Table 2, "
        "'authors-code' the lengths, masses and shoulder/hip offsets of the authors' code; "
        "default %(default)s",
    )
    add_contact_model(p)
    p.add_argument(
        "--grm-at",
        choices=defaults.GRM_PLACES,
        default=defaults.GRM_PLACES[0],
        help="where the GRM (the external yaw moment holding the pelvis yaw) acts: on the "
        "paper's virtual yaw joint q3 at the head ('root'), or on the pelvis, where the stance "
        "legs attach (then the waist no longer carries it); default %(default)s",
    )
    p.add_argument(
        "--timestep",
        type=number("--timestep"),
        default=None,
        help=f"MuJoCo time step in s (default {default_timestep}); must divide T = {T:g} s "
        "(a gait with a period of its own keeps the same steps per period)",
    )


def add_speed(p: argparse.ArgumentParser, unset: bool = False) -> None:
    """``--speed`` and ``--speed-tol`` (SpeedHold's); ``unset``: the command fills them in."""
    target, tol = paper.RUN_SPEED, defaults.SPEED_TOL
    p.add_argument(
        "--speed",
        type=number("--speed"),
        default=None if unset else target,
        help=f"target speed v* in m/s (default {target:g}, section 4)",
    )
    p.add_argument(
        "--speed-tol",
        type=number("--speed-tol", allow_inf=True),
        default=None if unset else tol,
        help=f"half-width in m/s of the speed band with no penalty (default {tol:g}; 'inf' "
        "switches the speed hold off)",
    )


def add_period(p: argparse.ArgumentParser, default: str) -> None:
    """``--period S``: the stride period held (s), within the library's bounds."""
    p.add_argument(
        "--period",
        type=number("--period"),
        default=None,
        metavar="S",
        help=f"stride period in s, {PERIOD_RANGE} (default: {default})",
    )


def add_engine(p: argparse.ArgumentParser, default_timestep: str) -> None:
    """Where and on what model the gait evaluations run, and ``--quiet``."""
    add_backend(p)
    add_model(p, default_timestep)
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary")


def eval_spec(args, default_timestep: float | None):
    """The rail model's :class:`~lizard_mj.biomech.parallel.EvalSpec` of the model options."""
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


def speed_hold(args):
    """The :class:`~lizard_mj.biomech.optimize.SpeedHold` of ``--speed`` and ``--speed-tol``."""
    from lizard_mj.biomech.optimize import SpeedHold

    return SpeedHold(target=args.speed, tol=args.speed_tol).validate()


def check_timestep(spec) -> None:
    """Build one simulator here: a bad time step is one clear error, not one per worker."""
    spec.build()
