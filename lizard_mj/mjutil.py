"""Small MuJoCo helpers shared by the three-link and the biomechanical model."""

from __future__ import annotations

import collections
import functools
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
    act = element(spec, "actuator", name)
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


def _mem_available() -> int | None:
    """Bytes of memory free for a new allocation (Linux ``MemAvailable``; None elsewhere)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def check_fits(nstep: int, bytes_per_step: int, what: str, hint: str, unit: str = "steps") -> None:
    """Refuse a run whose recorded arrays cannot fit in the memory that is free.

    ``bytes_per_step`` is what one step (or frame) keeps at its peak; ``hint`` says which
    parameters make it smaller.

    Raises:
        LizardInputError: ``nstep`` steps need more memory than the machine has free.
    """
    need = nstep * bytes_per_step
    avail = _mem_available()
    if avail is not None and need > avail:
        raise LizardInputError(
            f"{what} of {nstep:,} {unit} needs about {need / 2**30:.3g} GiB, more than the "
            f"{avail / 2**30:.3g} GiB free: use {hint}"
        )


def folder_note() -> str:
    """Where the model files came from, when the user chose them (``LIZARD_MJ_MJCF``)."""
    import os

    folder = os.environ.get("LIZARD_MJ_MJCF")
    if not folder:
        return ""
    return (
        f"; LIZARD_MJ_MJCF names {folder}, whose files lack what the package needs: unset "
        "it to use the models installed with the package"
    )


def element(spec: mujoco.MjSpec, kind: str, name: str):
    """``spec.<kind>(name)`` (a body, site, geom, actuator, sensor), or one clear error.

    Raises:
        LizardInputError: the model has no such element (a user's model folder lacks it).
    """
    found = getattr(spec, kind)(name)
    if found is None:
        raise LizardInputError(f"the model has no {kind} named {name!r}{folder_note()}")
    return found


def compile_spec(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """``spec.compile()``, with MuJoCo's compile error as one clear line.

    Raises:
        LizardInputError: the edited model does not compile (a user's model folder whose
            files name elements the package's edits do not find).
    """
    try:
        return spec.compile()
    except ValueError as exc:
        first = " ".join(str(exc).split())[:160]
        raise LizardInputError(f"the model does not compile ({first}){folder_note()}") from None


#: MuJoCo's own warning messages, once :func:`quiet_mujoco` routes them here (the last 1000).
MUJOCO_MESSAGES: collections.deque[str] = collections.deque(maxlen=1000)


def quiet_mujoco() -> None:
    """Route MuJoCo's warning prints (and MUJOCO_LOG.TXT) to :data:`MUJOCO_MESSAGES`.

    The simulators count warnings per run from ``MjData.warning`` and stop with one clear
    line, so the prints only clutter a terminal (and a sweep's workers print thousands).
    """
    mujoco.set_mju_user_warning(MUJOCO_MESSAGES.append)


@functools.cache
def _blas_controller():
    """The process's threadpoolctl controller (it finds the loaded BLAS libraries once)."""
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def one_blas_thread():
    """A context in which BLAS runs on one thread (about 20 us to enter and leave).

    A gait's numpy work is many small matrix products between rollouts; BLAS threads on top
    of MuJoCo's (and of a sweep's workers) only wait for cores. One thread gives the same
    numbers: a product's entries are each summed by one thread either way.
    """
    return _blas_controller().limit(limits=1, user_api="blas")


def on_one_blas_thread(fn):
    """Decorate a method so that it runs inside :func:`one_blas_thread`."""

    @functools.wraps(fn)
    def wrapped(*args, **kwargs):
        with one_blas_thread():
            return fn(*args, **kwargs)

    return wrapped
