"""Our model with the two slips of the authors' inertia terms, as an option of the cross-check.

``docs/crosscheck.md`` traces the difference between their joint-space inertia A and ours
to two terms of their A*Mat files:

* each femur's moment about its own long axis is a cuboid's across its length,
  m (H^2 + L^2) / 12 for m (W^2 + H^2) / 12 (:func:`their_femur_inertia`);
* each foot's rotational inertia turns with the leg: their kinetic energy takes the foot's
  angular velocity as if their ankle angles, which are the foot's orientation in the world,
  were angles relative to the tibia.

:func:`their_slips_model` builds both into a MuJoCo model. The second is a *spin carrier*
on each tibia: a body at the ankle with the foot's inertia tensor and three hinges (z, x, y,
the ankle's axes) on which :func:`~.compare.their_to_ours` puts their ankle angles as they
are. The real foot keeps its mass and centre of mass (its translation is right) and a token
isotropic inertia (:data:`TOKEN`: MuJoCo needs one), whose share
:func:`~.dynamics.dynamics_in_their_coordinates` takes out exactly. MuJoCo's bias forces of
this model are then those of the slipped kinetic energy, so their flight and stance rules
can be held to it term by term; in stance the foot's turning that their rule holds is the
carrier's (:func:`~.dynamics.contact_jacobian`).
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from lizard_mj.biomech.model import SIDES, Morphology, compile_model, make_spec
from lizard_mj.crosscheck.compare import LEGS, SPIN_BODY, SPIN_JOINT
from lizard_mj.mjutil import compile_spec

#: The real foot's isotropic rotational inertia (kg m^2; the foot's own is 1.6e-10 about its
#: long axis): enough for MuJoCo's factorisation of M to take, and taken out exactly.
TOKEN = 1e-12
#: The carrier's mass (kg): the least MuJoCo takes (mjMINVAL = 1e-15) with a margin.
CARRIER_MASS = 2e-15
_AXES = {"z": (0.0, 0.0, 1.0), "x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0)}


def their_femur_inertia(model: mujoco.MjModel, morph) -> mujoco.MjModel:
    """``model`` (box segments) with the femora's inertia as their A*Mat files have it.

    Their A10Mat..A15Mat give each femur, about the hip y axis (the femur's own long axis:
    the hip y term has no m d^2 part), the moment m (H^2 + L^2) / 12, which is a cuboid's
    about an axis across its length; about its long axis a cuboid has m (W^2 + H^2) / 12.
    That is the cuboid tensor of a link along x, diag(W^2 + H^2, L^2 + H^2, L^2 + W^2) m / 12,
    used in the femur's frame, where the femur lies along y. This sets that tensor (in place;
    the tibiae and feet lie along x, where the two agree) and returns the model.
    """
    for limb in ("fore", "hind"):
        length, width, mass = morph.link(f"{limb}_femur")
        inertia = mass / 12 * np.array([2 * width**2, length**2 + width**2, length**2 + width**2])
        for side in SIDES:
            b = model.body(f"{limb}_{side}_femur").id
            model.body_inertia[b] = inertia
            model.body_iquat[b] = [1.0, 0.0, 0.0, 0.0]
    return model


def their_slips_model(morph: Morphology, *, femur: bool = True) -> mujoco.MjModel:
    """Box segments with their femur term (``femur``) and their feet turning with the legs.

    No armature (their matrices have none).
    """
    morph = dataclasses.replace(morph, segment_shape="box")
    ref = compile_model(morph)
    spec = make_spec(morph)
    for limb, side in LEGS:
        foot = spec.body(f"{limb}_{side}_foot")
        b = ref.body(f"{limb}_{side}_foot").id
        carrier = spec.body(f"{limb}_{side}_tibia").add_body(
            name=SPIN_BODY.format(limb=limb, side=side), pos=foot.pos, quat=foot.quat
        )
        for axis in "zxy":  # nested in this order: Rz Rx Ry, as their ankle angles
            carrier.add_joint(
                name=SPIN_JOINT.format(limb=limb, side=side, axis=axis),
                type=mujoco.mjtJoint.mjJNT_HINGE,
                axis=_AXES[axis],
            )
        carrier.explicitinertial = True
        carrier.mass = CARRIER_MASS
        carrier.ipos = ref.body_ipos[b]
        carrier.iquat = ref.body_iquat[b]
        carrier.inertia = ref.body_inertia[b]
        foot.explicitinertial = True
        foot.mass = float(ref.body_mass[b])
        foot.ipos = ref.body_ipos[b]
        foot.iquat = [1.0, 0.0, 0.0, 0.0]
        foot.inertia = [TOKEN] * 3
        for geom in foot.geoms:
            geom.mass = 0.0  # the body's inertial is explicit
    model = compile_spec(spec)
    if femur:
        their_femur_inertia(model, morph)
    model.dof_armature[:] = 0.0
    return model
