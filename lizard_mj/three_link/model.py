"""The three-link model (paper section 2A, appendix A1) and its Fig 5 variants.

The base model is ``mjcf/three_link.xml`` (Fig 5a), loaded through its scene
``mjcf/three_link_scene.xml``. Every variant is made from it by one pure
function, :func:`make_spec`, that edits a :class:`mujoco.MjSpec` by name: link lengths move the
geoms and the joint bodies, masses are set on the geoms, and MuJoCo computes each link's
inertia as that of a homogeneous cylinder (the paper's assumption).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import mujoco
import numpy as np

from lizard_mj import defaults, paper
from lizard_mj.errors import LizardInputError, lookup
from lizard_mj.mjutil import compile_spec, element, set_integration, set_servo_gains
from lizard_mj.paths import load_spec

LINKS = ("anterior", "posterior", "tail")
JOINTS = ("root_x", "root_y", "root_yaw", "waist", "tail")
ACTUATORS = ("waist", "tail", "root_yaw")


@dataclass(frozen=True)
class Morphology:
    """Link sizes and masses of the three-link lizard (SI units).

    Attributes:
        lengths: Anterior, posterior, tail length l1, l2, l3 (m).
        masses: Anterior, posterior, tail mass m1, m2, m3 (kg).
        widths: Anterior, posterior, tail width (cylinder diameter) w1, w2, w3 (m).
    """

    lengths: tuple[float, float, float] = (0.066, 0.042, 0.084)
    masses: tuple[float, float, float] = (0.004, 0.004, 0.002)
    widths: tuple[float, float, float] = paper.THREE_LINK_WIDTHS

    def validate(self) -> Morphology:
        """Check every value is finite and positive; raise :class:`LizardInputError` if not."""
        for label, values, unit, scale in (
            ("length", self.lengths, "mm", 1e3),
            ("mass", self.masses, "g", 1e3),
            ("width", self.widths, "mm", 1e3),
        ):
            if len(values) != 3:
                raise LizardInputError(f"{label}s: need 3 values (anterior posterior tail)")
            for link, v in zip(LINKS, values, strict=True):
                if not (math.isfinite(v) and v > 0):
                    raise LizardInputError(
                        f"{link} {label} must be a finite positive number, got {v * scale:g} {unit}"
                    )
        return self

    def cylinder_yaw_inertia(self) -> tuple[float, float, float]:
        """Yaw moment of inertia of each link about its centre of mass (kg m^2).

        A homogeneous solid cylinder of length l, radius r = w/2 and mass m lying in the
        horizontal plane has I = m (3 r^2 + l^2) / 12 about a vertical axis through its centre.
        """
        return tuple(
            m * (3 * (w / 2) ** 2 + length**2) / 12
            for length, m, w in zip(self.lengths, self.masses, self.widths, strict=True)
        )

    def as_dict(self) -> dict:
        """Lengths and widths in mm, masses in g (the paper's units), for reports."""
        d = asdict(self)
        return {
            "lengths_mm": [round(v * 1e3, 6) for v in d["lengths"]],
            "masses_g": [round(v * 1e3, 6) for v in d["masses"]],
            "widths_mm": [round(v * 1e3, 6) for v in d["widths"]],
        }


def _mm_g(l1: float, l2: float, l3: float, m1: float, m2: float, m3: float) -> Morphology:
    return Morphology(
        lengths=(l1 * 1e-3, l2 * 1e-3, l3 * 1e-3), masses=(m1 * 1e-3, m2 * 1e-3, m3 * 1e-3)
    )


#: The five morphologies of Fig 5 (a)-(e), lengths in mm and masses in g in the caption.
VARIANTS: dict[str, Morphology] = {k: _mm_g(*v) for k, v in paper.FIG5_VARIANTS_MM_G.items()}


def variant(name: str) -> Morphology:
    """Morphology of a Fig 5 variant by its letter (``"a"`` .. ``"e"``)."""
    return lookup(VARIANTS, name, "variant", " (Fig 5 a-e) or 'all'")


#: Servo bandwidth (rad/s) and damping ratio of the PD servos: see mjcf/README.md.
SERVO_BANDWIDTH = 300.0
SERVO_DAMPING = 1.0


def servo_inertia_matrix(model: mujoco.MjModel) -> np.ndarray:
    """Mass matrix (kg m^2) of (root_yaw, waist, tail) with the free root slides eliminated.

    The Schur complement of MuJoCo's mass matrix at the straight pose: the inertia the three
    servos see while the body translates freely.
    """
    d = mujoco.MjData(model)
    mujoco.mj_forward(model, d)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, d, M)
    A, B, C = M[:2, :2], M[:2, 2:], M[2:, 2:]
    return C - B.T @ np.linalg.solve(A, B)


def servo_inertia(model: mujoco.MjModel) -> dict[str, float]:
    """Inertia (kg m^2) each servo drives: the diagonal of :func:`servo_inertia_matrix`."""
    diag = np.diag(servo_inertia_matrix(model))
    return dict(zip(("root_yaw", "waist", "tail"), (float(v) for v in diag), strict=True))


def make_spec(
    morph: Morphology = VARIANTS["a"],
    *,
    servo_bandwidth: float = SERVO_BANDWIDTH,
    servo_damping: float = SERVO_DAMPING,
) -> mujoco.MjSpec:
    """Build the model spec for a morphology by editing ``mjcf/three_link.xml``.

    Pure: reads the base file, returns a new spec, changes nothing else. The servo gains are
    re-derived for the morphology, kp = w^2 M_ii and kv = 2 zeta w M_ii (the file's values
    are these for Fig 5a, rounded), so every morphology tracks with the same bandwidth.

    Args:
        morph: Link lengths, masses and widths.
        servo_bandwidth: Servo bandwidth w (rad/s).
        servo_damping: Servo damping ratio zeta.

    Returns:
        An uncompiled :class:`mujoco.MjSpec` (angles in radians).
    """
    morph.validate()
    spec = load_spec("three_link_scene.xml")
    spec.compiler.degree = False
    (l1, l2, l3), (m1, m2, m3), (w1, w2, w3) = morph.lengths, morph.masses, morph.widths

    geoms = {g: element(spec, "geom", g) for g in LINKS}
    geoms["posterior"].fromto = [-l2 / 2, 0, 0, l2 / 2, 0, 0]
    geoms["anterior"].fromto = [0, 0, 0, l1, 0, 0]
    geoms["tail"].fromto = [0, 0, 0, -l3, 0, 0]
    for g, m, w in zip(LINKS, (m1, m2, m3), (w1, w2, w3), strict=True):
        geoms[g].mass = m
        geoms[g].size = [w / 2, 0, 0]
    element(spec, "body", "anterior").pos = [l2 / 2, 0, 0]
    element(spec, "body", "tail").pos = [-l2 / 2, 0, 0]
    element(spec, "site", "waist_site").pos = [l2 / 2, 0, 0]
    element(spec, "site", "tail_site").pos = [-l2 / 2, 0, 0]
    if not (math.isfinite(servo_bandwidth) and servo_bandwidth > 0):
        raise LizardInputError(f"servo bandwidth must be > 0 rad/s, got {servo_bandwidth}")
    for name, inertia in servo_inertia(compile_spec(spec)).items():
        set_servo_gains(spec, name, inertia, servo_bandwidth, servo_damping)
    return spec


def compile_model(
    morph: Morphology = VARIANTS["a"],
    *,
    integrator: str = defaults.THREE_LINK_INTEGRATORS[0],
    timestep: float | None = None,
    servo_bandwidth: float = SERVO_BANDWIDTH,
) -> mujoco.MjModel:
    """Compile a morphology into an :class:`mujoco.MjModel`.

    Args:
        morph: Link lengths, masses and widths.
        integrator: MuJoCo integrator name: ``RK4`` (the paper's), ``Euler``, ``implicit``
            or ``implicitfast``.
        timestep: Step size (s); the file's 2.5e-5 s when None.
        servo_bandwidth: Bandwidth of the PD servos (rad/s), see :func:`make_spec`.

    Returns:
        The compiled model.
    """
    spec = make_spec(morph, servo_bandwidth=servo_bandwidth)
    set_integration(spec, integrator, timestep, defaults.THREE_LINK_INTEGRATORS)
    return compile_spec(spec)
