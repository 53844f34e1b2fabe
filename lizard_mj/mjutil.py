"""Small MuJoCo helpers shared by the three-link and the biomechanical model."""

from __future__ import annotations

import collections
import math

import mujoco

from lizard_mj.errors import LizardInputError

_WARNINGS = {
    name.removeprefix("mjWARN_"): int(getattr(mujoco.mjtWarning, name))
    for name in dir(mujoco.mjtWarning)
    if name.startswith("mjWARN_")
}

#: MuJoCo integrators by the names the command line takes.
INTEGRATORS = {
    "rk4": ("RK4", mujoco.mjtIntegrator.mjINT_RK4),
    "euler": ("Euler", mujoco.mjtIntegrator.mjINT_EULER),
    "implicit": ("implicit", mujoco.mjtIntegrator.mjINT_IMPLICIT),
    "implicitfast": ("implicitfast", mujoco.mjtIntegrator.mjINT_IMPLICITFAST),
    "discrete": ("discrete", mujoco.mjtIntegrator.mjINT_DISCRETE),
}


def warning_counts(datas: list[mujoco.MjData]) -> dict[str, int]:
    """MuJoCo warnings raised in these data since their last reset, by name (e.g. BADQACC)."""
    counts: dict[str, int] = {}
    for d in datas:
        for name, i in _WARNINGS.items():
            n = int(d.warning[i].number)
            if n:
                counts[name] = counts.get(name, 0) + n
    return counts


def set_servo_gains(
    spec: mujoco.MjSpec, name: str, inertia: float, bandwidth: float, damping: float
) -> None:
    """Give a position actuator the PD gains of a bandwidth on an inertia.

    kp = w^2 I and kv = 2 zeta w I: a critically damped (zeta = 1) servo of bandwidth w
    (rad/s) on inertia I (kg m^2).
    """
    kp = bandwidth**2 * inertia
    kv = 2 * damping * bandwidth * inertia
    act = spec.actuator(name)
    act.gainprm[0] = kp
    act.biasprm[1] = -kp
    act.biasprm[2] = -kv


def set_integration(
    spec: mujoco.MjSpec, integrator: str, timestep: float | None, allowed: tuple[str, ...]
) -> None:
    """Set a spec's integrator (one of ``allowed``, any case) and, if given, its time step (s).

    Raises:
        LizardInputError: an integrator not in ``allowed``, or a step outside (0, 1e-3] s.
    """
    key = integrator.lower()
    names = [INTEGRATORS[a.lower()][0] for a in allowed]
    if key not in [a.lower() for a in allowed]:
        choices = ", ".join(names[:-1]) + " or " + names[-1]
        raise LizardInputError(f"unknown integrator {integrator!r}: choose {choices}")
    spec.option.integrator = INTEGRATORS[key][1]
    if timestep is not None:
        if not (math.isfinite(timestep) and 0 < timestep <= 1e-3):
            raise LizardInputError(f"timestep must be in (0, 1e-3] s, got {timestep:g}")
        spec.option.timestep = timestep


#: MuJoCo's own warning messages, once :func:`quiet_mujoco` routes them here (the last 1000).
MUJOCO_MESSAGES: collections.deque[str] = collections.deque(maxlen=1000)


def quiet_mujoco() -> None:
    """Route MuJoCo's warning prints (and MUJOCO_LOG.TXT) to :data:`MUJOCO_MESSAGES`.

    The simulators count warnings per run from ``MjData.warning`` and stop with one clear
    line, so the prints only clutter a terminal (and a sweep's workers print thousands).
    """
    mujoco.set_mju_user_warning(MUJOCO_MESSAGES.append)
