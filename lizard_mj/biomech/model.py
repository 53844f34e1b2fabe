"""The 15-body, 33-DOF biomechanical lizard (paper section 3A, Fig 7, Table 2, appendix A2).

The base model is ``mjcf/lizard.xml`` (Table 2), loaded through ``mjcf/scene.xml``. The
morphology variants are made from it by one pure function, :func:`make_spec`, that edits a
:class:`mujoco.MjSpec` by name; MuJoCo computes each link's inertia as that of a homogeneous
cylinder with its centre of mass at its middle (section 3A).

Naming scheme (pinned by the tests): bodies ``anterior``, ``posterior``, ``tail`` and
``{fore|hind}_{left|right}_{femur|tibia|foot}``; joints ``root_x``, ``root_y``, ``root_yaw``,
``waist``, ``tail``, ``fore_{side}_shoulder_{z|x|y}``, ``hind_{side}_hip_{z|x|y}``,
``{limb}_{side}_knee``, ``{limb}_{side}_ankle_{z|x|y}``; every actuator is named like its joint;
toe sites ``{limb}_{side}_toe``; stance equalities ``hind_{side}_stance`` (the toe) and
``hind_{side}_stance_twist`` (the point ``hind_{side}_toe_lateral`` beside it, which with the
first holds the foot's heading and roll: the weld stance of
:class:`lizard_mj.biomech.gait.GaitConfig`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import mujoco

from lizard_mj import defaults, paper
from lizard_mj.biomech.inertias import servo_inertia, stance_inertia
from lizard_mj.errors import LizardInputError, lookup
from lizard_mj.mjutil import compile_spec, element, set_integration, set_servo_gains
from lizard_mj.paths import load_spec

SIDES = ("left", "right")
LIMBS = ("fore", "hind")
TRUNK = ("anterior", "posterior", "tail")
SEGMENTS = ("femur", "tibia", "foot")


def leg_joints(limb: str, side: str) -> tuple[str, ...]:
    """The seven joint names of one leg in the paper's order (shoulder/hip z, x, y, knee, ankle)."""
    prox = "shoulder" if limb == "fore" else "hip"
    n = f"{limb}_{side}"
    return (
        f"{n}_{prox}_z",
        f"{n}_{prox}_x",
        f"{n}_{prox}_y",
        f"{n}_knee",
        f"{n}_ankle_z",
        f"{n}_ankle_x",
        f"{n}_ankle_y",
    )


#: The 33 joints in the paper's order q1 .. q33 (section 3A, Fig 7b, appendix A2). MuJoCo's own
#: DOF order differs (its tree puts the hind legs under the posterior body, before the fore
#: legs); use :func:`paper_order` to map.
PAPER_JOINTS: tuple[str, ...] = (
    "root_x",
    "root_y",
    "root_yaw",
    "waist",
    "tail",
    *leg_joints("fore", "left"),
    *leg_joints("fore", "right"),
    *leg_joints("hind", "left"),
    *leg_joints("hind", "right"),
)
#: The trunk's DOFs that the paper's virtual slides hold (section 3: height, roll, pitch), in
#: the order :func:`make_spec` adds them to the root for ``trunk="free"``: a vertical slide,
#: then hinges about the heading's forward axis (roll, positive right side down) and its
#: left axis (pitch, positive nose down), all through the head (the root body's origin).
TRUNK_HELD: tuple[str, ...] = ("root_z", "root_roll", "root_pitch")
#: The trunk models: ``rail``, the paper's (x, y and yaw free; height, roll and pitch held),
#: and ``free``, every one of the six DOFs free (:data:`TRUNK_HELD` added).
TRUNKS = ("rail", "free")
#: Joints whose torques enter Eq (21): q4 .. q33.
COST_JOINTS: tuple[str, ...] = PAPER_JOINTS[3:]
#: Actuated joints: every joint but the root slides (root_yaw's servo is the GRM).
ACTUATED: tuple[str, ...] = PAPER_JOINTS[2:]


@dataclass(frozen=True)
class Morphology:
    """Link sizes and masses of the biomechanical lizard (SI units).

    Attributes:
        name: Label written to reports.
        lengths: Length of body1..3 and of the fore and hind femur, tibia, foot (m), Table 2.
        widths: Width (cylinder diameter) of the same links (m).
        masses: Mass of the same links (kg).
        shoulder: Shoulder offset (shoulderX, shoulderY) from body1's centre (m), appendix A2.
        pelvis: Hip offset (pelvicX, pelvicY) from body2's centre (m), appendix A2.
        segment_shape: ``cylinder`` (the paper: each segment a homogeneous cylinder of the
            link's length and width) or ``box`` (the authors' code, whose inertia matrices
            take each segment as a cuboid, length x width x height, height = width:
            m (L^2 + W^2) / 12 about a transverse axis where a cylinder has
            m (L^2 + 3 W^2 / 4) / 12).
    """

    name: str = "paper"
    lengths: tuple[float, ...] = paper.TABLE2_LENGTHS
    widths: tuple[float, ...] = paper.TABLE2_WIDTHS
    masses: tuple[float, ...] = paper.TABLE2_MASSES
    shoulder: tuple[float, float] = paper.SHOULDER_OFFSET
    pelvis: tuple[float, float] = paper.PELVIS_OFFSET
    segment_shape: str = "cylinder"

    LINKS = (
        "body1",
        "body2",
        "body3",
        "fore_femur",
        "fore_tibia",
        "fore_foot",
        "hind_femur",
        "hind_tibia",
        "hind_foot",
    )

    def validate(self) -> Morphology:
        """Raise :class:`LizardInputError` unless every size and mass is finite and positive."""
        for label, values in (
            ("length", self.lengths),
            ("width", self.widths),
            ("mass", self.masses),
        ):
            if len(values) != len(self.LINKS):
                raise LizardInputError(f"{label}s: need {len(self.LINKS)} values {self.LINKS}")
            for link, v in zip(self.LINKS, values, strict=True):
                if not (math.isfinite(v) and v > 0):
                    raise LizardInputError(f"{link} {label} must be finite and > 0, got {v:g}")
        for label, v in (("shoulder", self.shoulder), ("pelvis", self.pelvis)):
            if len(v) != 2 or not all(math.isfinite(c) for c in v):
                raise LizardInputError(f"{label} offset: need 2 finite values (m)")
        if self.segment_shape not in SEGMENT_SHAPES:
            raise LizardInputError(
                f"segment shape must be one of {', '.join(SEGMENT_SHAPES)}, "
                f"got {self.segment_shape!r}"
            )
        return self

    def link(self, name: str) -> tuple[float, float, float]:
        """(length, width, mass) of a link named as in :attr:`LINKS` (m, m, kg)."""
        i = self.LINKS.index(name)
        return self.lengths[i], self.widths[i], self.masses[i]

    @property
    def total_mass(self) -> float:
        """Mass of the whole animal, two of each leg link (kg)."""
        return sum(self.masses[:3]) + 2 * sum(self.masses[3:])

    def as_dict(self) -> dict:
        """Sizes in mm and masses in g (the paper's units), for reports."""
        d = asdict(self)
        return {
            "name": d["name"],
            "links": list(self.LINKS),
            "lengths_mm": [round(v * 1e3, 6) for v in d["lengths"]],
            "widths_mm": [round(v * 1e3, 6) for v in d["widths"]],
            "masses_g": [round(v * 1e3, 6) for v in d["masses"]],
            "shoulder_offset_mm": [round(v * 1e3, 6) for v in d["shoulder"]],
            "pelvis_offset_mm": [round(v * 1e3, 6) for v in d["pelvis"]],
            "total_mass_g": round(self.total_mass * 1e3, 6),
            "segment_shape": self.segment_shape,
        }


#: Segment shapes whose inertia a morphology may take (:class:`Morphology`).
SEGMENT_SHAPES = ("cylinder", "box")

#: Table 2 (default) and the morphology of the authors' public code (RunLizard.m: bodyL, bodyM,
#: shopelP = [shoulderX, shoulderY, pelvicX, pelvicY] = [0, 7, -6, 6] mm).
MORPHOLOGIES: dict[str, Morphology] = {
    "paper": Morphology(),
    "authors-code": Morphology(
        name="authors-code",
        lengths=(0.055, 0.044, 0.080, *Morphology().lengths[3:]),
        masses=(0.0044, 0.00276, 0.0020, *Morphology().masses[3:]),
        shoulder=(0.0, 0.007),
        pelvis=(-0.006, 0.006),
    ),
}


assert tuple(MORPHOLOGIES) == defaults.MORPHOLOGY_NAMES


def morphology(name: str) -> Morphology:
    """A named morphology (``paper`` or ``authors-code``)."""
    return lookup(MORPHOLOGIES, name, "morphology")


#: PD servo bandwidth (rad/s) and damping ratio: mjcf/README.md.
SERVO_BANDWIDTH = 1500.0
SERVO_DAMPING = 1.0


#: Where the external yaw moment that holds the pelvis yaw (the GRM) acts: ``root``, on the
#: paper's virtual yaw joint q3 at the head; ``pelvis``, on the pelvis (body2), through a
#: fixed tendon root_yaw + waist (= the pelvis yaw), whose servo replaces root_yaw's.
GRM_PLACES = defaults.GRM_PLACES


def make_spec(
    morph: Morphology = MORPHOLOGIES["paper"],
    *,
    servo_bandwidth: float = SERVO_BANDWIDTH,
    servo_damping: float = SERVO_DAMPING,
    grm_at: str = "root",
    activation_filter: tuple[tuple[str, float], ...] = (),
    trunk: str = "rail",
    mu: float = defaults.FREE_GROUND["mu"],
) -> mujoco.MjSpec:
    """Build the model spec of a morphology by editing ``mjcf/scene.xml`` (pure).

    Link lengths move the geoms and the child bodies, widths set the cylinder radii, masses are
    set on the geoms, the shoulder and hip offsets move the leg roots (appendix A2, Eqs 40, 46).
    The servo gains are re-derived for the morphology, kp = w^2 I and kv = 2 zeta w I with I
    from :func:`servo_inertia` (the file holds these values for Table 2, rounded).

    Args:
        morph: Sizes and masses.
        servo_bandwidth: Servo bandwidth w (rad/s).
        servo_damping: Servo damping ratio zeta.
        grm_at: Where the GRM servo acts (:data:`GRM_PLACES`). ``pelvis`` replaces the
            ``root_yaw`` actuator by ``pelvis_yaw`` on the tendon of the same name, with the
            same gains; root_yaw is then unactuated.
        activation_filter: ``(actuator, tau)`` pairs: these servos act on a first-order
            filtered target (``dyntype="filterexact"``, time constant tau in s; the filter
            state is the actuator's activation in ``MjData.act``), a muscle's activation time.
        trunk: One of :data:`TRUNKS`; ``free`` adds the :data:`TRUNK_HELD` joints to the
            root after ``root_yaw`` (nq = nv = 36), so that every DOF of the trunk is free,
            turns MuJoCo's contacts on between the floor and a massless sole box on each hind
            foot (elliptic cone, torsional friction; :data:`~lizard_mj.defaults.FREE_GROUND`)
            and adds the residual servos ``root_z``, ``root_roll``, ``root_pitch`` (nu = 34;
            :func:`set_residuals` scales them, to none).
        mu: Friction coefficient of the free trunk's ground (> 0).

    Returns:
        An uncompiled :class:`mujoco.MjSpec` (angles in radians).
    """
    morph.validate()
    if trunk not in TRUNKS:
        raise LizardInputError(f"trunk must be one of {', '.join(TRUNKS)}, got {trunk!r}")
    if grm_at not in GRM_PLACES:
        raise LizardInputError(f"grm_at must be one of {', '.join(GRM_PLACES)}, got {grm_at!r}")
    if not (math.isfinite(servo_bandwidth) and servo_bandwidth > 0):
        raise LizardInputError(f"servo bandwidth must be > 0 rad/s, got {servo_bandwidth}")
    if not (math.isfinite(servo_damping) and servo_damping > 0):
        raise LizardInputError(f"servo damping ratio must be > 0, got {servo_damping}")
    spec = load_spec("scene.xml")
    spec.compiler.degree = False

    box = morph.segment_shape == "box"

    def segment(geom: str, end: tuple[float, float, float], width: float, mass: float) -> None:
        g = element(spec, "geom", geom)
        g.fromto = [0, 0, 0, *end]
        if box:  # a cuboid width x width across, as the authors' inertia matrices have it
            g.type = mujoco.mjtGeom.mjGEOM_BOX
            g.size = [width / 2, width / 2, 0]
        else:
            g.size = [width / 2, 0, 0]
        g.mass = mass

    l1, w1, m1 = morph.link("body1")
    l2, w2, m2 = morph.link("body2")
    l3, w3, m3 = morph.link("body3")
    segment("anterior", (l1, 0, 0), w1, m1)
    segment("posterior", (l2, 0, 0), w2, m2)
    segment("tail", (l3, 0, 0), w3, m3)
    element(spec, "body", "posterior").pos = [l1, 0, 0]
    element(spec, "body", "tail").pos = [l2, 0, 0]
    element(spec, "site", "pelvis").pos = [l2 / 2, 0, 0]
    for limb in LIMBS:
        lf, wf, mf = morph.link(f"{limb}_femur")
        lt, wt, mt = morph.link(f"{limb}_tibia")
        lp, wp, mp = morph.link(f"{limb}_foot")
        d = -1.0 if limb == "fore" else 1.0  # tibia and foot headward (fore) / tailward (hind)
        half, (ox, oy) = (l1 / 2, morph.shoulder) if limb == "fore" else (l2 / 2, morph.pelvis)
        for side in SIDES:
            s = -1.0 if side == "left" else 1.0  # left limbs on the local -y side
            n = f"{limb}_{side}"
            element(spec, "body", f"{n}_femur").pos = [half + ox, s * oy, 0]
            segment(f"{n}_femur", (0, s * lf, 0), wf, mf)
            element(spec, "body", f"{n}_tibia").pos = [0, s * lf, 0]
            segment(f"{n}_tibia", (d * lt, 0, 0), wt, mt)
            element(spec, "body", f"{n}_foot").pos = [d * lt, 0, 0]
            segment(f"{n}_foot", (d * lp, 0, 0), wp, mp)
            element(spec, "site", f"{n}_toe").pos = [d * lp, 0, 0]
            if limb == "hind":  # the weld stance's second point, one foot length beside the toe
                element(spec, "site", f"{n}_toe_lateral").pos = [d * lp, lp, 0]
                element(spec, "site", f"{n}_anchor_lateral").pos = [0, lp, 0]

    if trunk == "free":
        root = element(spec, "body", "anterior")
        for name, axis in zip(TRUNK_HELD, ((0, 0, 1), (-1, 0, 0), (0, -1, 0)), strict=True):
            kind = mujoco.mjtJoint.mjJNT_SLIDE if name == "root_z" else mujoco.mjtJoint.mjJNT_HINGE
            root.add_joint(name=name, type=kind, axis=list(axis))
        _ground(spec, morph, mu)
        for key in spec.keys:  # the held DOFs at their rail values, after root_yaw's qpos
            q = list(key.qpos)
            key.qpos = [*q[:3], 0.0, 0.0, 0.0, *q[3:]]
            if len(key.qvel):
                v = list(key.qvel)
                key.qvel = [*v[:3], 0.0, 0.0, 0.0, *v[3:]]
        for name in TRUNK_HELD:  # the residual servos; their gains are set with the others'
            spec.add_actuator(
                name=name,
                target=name,
                trntype=mujoco.mjtTrn.mjTRN_JOINT,
                gaintype=mujoco.mjtGain.mjGAIN_FIXED,
                biastype=mujoco.mjtBias.mjBIAS_AFFINE,
            )
            spec.add_sensor(
                name=f"{name}_force",
                type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
                objtype=mujoco.mjtObj.mjOBJ_ACTUATOR,
                objname=name,
            )
    compiled = compile_spec(spec)
    inertia = servo_inertia(compiled) + stance_inertia(compiled)
    model_names = [a.name for a in spec.actuators]
    for name, i_eff in zip(model_names, inertia, strict=True):
        set_servo_gains(spec, name, i_eff, servo_bandwidth, servo_damping)
    if grm_at == "pelvis":
        tendon = spec.add_tendon(name="pelvis_yaw")
        tendon.wrap_joint("root_yaw", 1.0)
        tendon.wrap_joint("waist", 1.0)
        old = element(spec, "actuator", "root_yaw")
        gain, bias = list(old.gainprm), list(old.biasprm)
        spec.delete(old)
        spec.delete(element(spec, "sensor", "root_yaw_torque"))
        act = spec.add_actuator(
            name="pelvis_yaw",
            target="pelvis_yaw",
            trntype=mujoco.mjtTrn.mjTRN_TENDON,
            gaintype=mujoco.mjtGain.mjGAIN_FIXED,
            biastype=mujoco.mjtBias.mjBIAS_AFFINE,
        )
        act.gainprm[:] = gain
        act.biasprm[:] = bias
        spec.add_sensor(
            name="pelvis_yaw_torque",
            type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
            objtype=mujoco.mjtObj.mjOBJ_ACTUATOR,
            objname="pelvis_yaw",
        )
    for name, tau in activation_filter:
        if not (math.isfinite(tau) and tau > 0):
            raise LizardInputError(f"activation filter of {name}: tau must be > 0 s, got {tau}")
        a = element(spec, "actuator", name)
        if a is None:
            raise LizardInputError(f"activation filter: no actuator named {name!r}")
        a.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT
        a.dynprm[0] = tau
    return spec


#: A contact sensor's reduction to one net contact (MuJoCo's ``reduce="netforce"``).
CONTACT_NETFORCE = 3


def _ground(spec: mujoco.MjSpec, morph: Morphology, mu: float) -> None:
    """The free trunk's ground: contacts on, the floor and a sole box on each hind foot.

    The trunk's three segments touch the floor too (frictionless), so that a fall is seen.
    The sole spans the foot from ankle to toe, as wide and as thick as the foot, with its
    ground face through the foot's axis, so that the toe is on it.
    """
    if not (math.isfinite(mu) and mu > 0):
        raise LizardInputError(f"friction coefficient mu must be > 0, got {mu}")
    ground = defaults.FREE_GROUND
    spec.option.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    lp, wp, _ = morph.link("hind_foot")
    torsion = mu * wp / 2  # the toe's contact radius (m)
    solref = [ground["timeconst_s"], ground["dampratio"]]
    floor = element(spec, "geom", "floor")
    floor.contype, floor.conaffinity, floor.condim = 1, 1, 4
    floor.friction = [mu, torsion, 0.0]
    floor.solref = solref
    for name in TRUNK:  # the trunk on the floor is a fall (lizard_mj.biomech.free)
        geom = element(spec, "geom", name)
        geom.contype, geom.conaffinity, geom.condim = 1, 1, 1
    for side in SIDES:
        foot = element(spec, "body", f"hind_{side}_foot")
        # the sole's face through the foot's axis (the toe on it): the plan's toe on the
        # ground is the sole on the ground; the box lies above it (local -z is up when flat)
        sole = foot.add_geom(
            name=f"hind_{side}_sole",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=[lp / 2, 0, -wp / 2],
            size=[lp / 2, wp / 2, wp / 2],
        )
        sole.mass, sole.density = 0.0, 0.0
        sole.contype, sole.conaffinity, sole.condim = 1, 1, 4
        sole.friction = [mu, torsion, 0.0]
        sole.solref = solref
        sole.group = 3
    # What the floor does to each sole, as one net contact (world frame), and whether a trunk
    # segment touches it: sensors, so that a run is one rollout.
    field = mujoco.mjtConDataField
    net = sum(1 << int(f) for f in (field.mjCONDATA_FOUND, field.mjCONDATA_FORCE,
                                    field.mjCONDATA_TORQUE, field.mjCONDATA_POS))  # fmt: skip
    pairs = [(f"hind_{side}_ground", f"hind_{side}_sole", net) for side in SIDES]
    pairs += [(f"{name}_ground", name, 1 << int(field.mjCONDATA_FOUND)) for name in TRUNK]
    for sensor, geom, bits in pairs:
        spec.add_sensor(
            name=sensor,
            type=mujoco.mjtSensor.mjSENS_CONTACT,
            objtype=mujoco.mjtObj.mjOBJ_GEOM,
            objname=geom,
            reftype=mujoco.mjtObj.mjOBJ_GEOM,
            refname="floor",
            intprm=[bits, CONTACT_NETFORCE, 1],
        )


#: Integrators of the biomechanical model, the default first. ``discrete`` (MuJoCo >= 3.13)
#: solves the constraints and the implicit servo update in one metric, M + hD + h^2 K, so a
#: welded foot and the stiff servos that brace its leg stay stable (implicitfast solves the
#: constraint in M and lets them chatter); for all of them ``mjENBL_INVDISCRETE`` makes
#: ``mj_inverse`` the exact inverse of a step.
INTEGRATORS = defaults.INTEGRATORS


def compile_model(
    morph: Morphology = MORPHOLOGIES["paper"],
    *,
    integrator: str = INTEGRATORS[0],
    timestep: float | None = None,
    servo_bandwidth: float = SERVO_BANDWIDTH,
    grm_at: str = "root",
    activation_filter: tuple[tuple[str, float], ...] = (),
) -> mujoco.MjModel:
    """Compile a morphology into an :class:`mujoco.MjModel`.

    Args:
        morph: Sizes and masses.
        integrator: One of :data:`INTEGRATORS` (``discrete`` by default): the integrators for
            which MuJoCo's discrete-time inverse dynamics (``mjENBL_INVDISCRETE``) is exact.
        timestep: Step size (s); the file's 1e-5 s (T / 3000) when None.
        servo_bandwidth: Servo bandwidth (rad/s), see :func:`make_spec`.
        grm_at: Where the GRM servo acts, see :func:`make_spec`.
        activation_filter: Servos on a filtered target, see :func:`make_spec`.

    Returns:
        The compiled model.
    """
    spec = make_spec(
        morph, servo_bandwidth=servo_bandwidth, grm_at=grm_at, activation_filter=activation_filter
    )
    set_integration(spec, integrator, timestep, INTEGRATORS)
    return compile_spec(spec)
