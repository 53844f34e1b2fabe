"""Ids and index tables of the biomechanical lizard's model, read once from an ``MjModel``.

A :class:`Layout` is what the plan, the contact and servo mechanics, the inverse pass and the
dm_control physics look up by name: joint and DOF addresses, the actuator-to-joint map, the
stance sites, equalities and anchors, the sensors. It is frozen and holds copies, so it can be
shared by every simulator and environment built on models of the same structure.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from lizard_mj.biomech.model import ACTUATED, COST_JOINTS, SIDES
from lizard_mj.errors import LizardInputError
from lizard_mj.mjutil import folder_note

#: State of a rollout's start and end: everything the physics holds.
STATE_SPEC = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
_S = mujoco.mjtState
#: The inputs a rollout sets per step: servo inputs, stance equalities and their anchors.
CONTROL_SPEC = int(
    _S.mjSTATE_CTRL | _S.mjSTATE_MOCAP_POS | _S.mjSTATE_MOCAP_QUAT | _S.mjSTATE_EQ_ACTIVE
)
#: The legs in plan order: (limb, side).
LEGS: tuple[tuple[str, str], ...] = tuple(
    (limb, side) for limb in ("fore", "hind") for side in SIDES
)
#: Joints of a welded hind leg whose servos brace with the whole animal's inertia.
WELD_BRACED = ("hip_z", "hip_x", "hip_y", "knee", "ankle_x")


def _arr(values) -> np.ndarray:
    a = np.array(values)
    a.setflags(write=False)
    return a


def _id(m: mujoco.MjModel, kind: str, name: str) -> int:
    """Id of a named element, or a one-line error naming what the model lacks."""
    try:
        return int(getattr(m, kind)(name).id)
    except KeyError:
        raise LizardInputError(f"the model has no {kind} named {name!r}{folder_note()}") from None


@dataclass(frozen=True, eq=False)
class Layout:
    """Where each named part of the lizard sits in an ``MjModel`` and its state vectors.

    Attributes:
        grm_name: The GRM servo's actuator, ``root_yaw`` or ``pelvis_yaw``.
        root: Body id of the trunk's root (``anterior``).
        root_z0: The root body's height in the model file (m).
        act_names: Actuator names in model order.
        hinge_names: The 31 hinge joints q3..q33 (:data:`~lizard_mj.biomech.model.ACTUATED`).
        hinge_qpos, hinge_dof: Their qpos and DOF addresses.
        act_map: Actuator lengths as combinations of the hinge angles, (nu, 31), gear included.
        grm_map: The GRM actuator's row of ``act_map``.
        act_identity: Whether ``act_map`` is the identity (each servo on its own hinge).
        limited: Plan columns of the hinges with a range, and ``limit_range`` their ranges
            (k, 2; rad).
        slide_dof: DOFs of the root slides ``root_x``, ``root_y``.
        yaw_dof: DOF of ``root_yaw`` (q3).
        servo_lead: kv / kp of each servo (s): ctrl = q_d + lead * qdot_d.
        toe_site, lateral_site: Hind toe sites and the points beside them (left, right); these
            and the other per-side ids are read-only int arrays, to index MjData with.
        foot_body: Hind foot bodies.
        eq, eq_twist: The stance equalities (toe) and the twist ones (lateral point).
        ankle_y_dof, ankle_z_dof: DOFs of the hind ankles' y and z hinges.
        mocap: Mocap ids of the stance anchors.
        tibia: Tibia body of each leg of :data:`LEGS`.
        tibia_cols: Plan columns of the hinges from the root to each leg's tibia: what its
            frame depends on.
        foot_off: Each leg's foot offset in its tibia frame (m), (4, 3).
        ankle_cols: Plan columns of each leg's ankle z, x, y.
        yaw_act: Actuator index of the GRM servo.
        ankle_y_act, ankle_z_act: Actuator indices of the hind ankles' y and z servos.
        weld_brace: Actuators of each hind leg that brace in a weld stance.
        sensors: Each sensor's (address, dimension) in ``sensordata``, by name.
        act_sensor: Sensor addresses of each actuator's ``{name}_torque``.
        cost_cols: Actuator indices of the cost joints q4..q33 (Eq 21).
        pelvis_qpos: qpos addresses of root_yaw and the waist (their sum is the pelvis yaw).
        ncontrol: Size of a :data:`CONTROL_SPEC` row.
    """

    grm_name: str
    root: int
    root_z0: float
    act_names: tuple[str, ...]
    hinge_names: tuple[str, ...]
    hinge_qpos: np.ndarray
    hinge_dof: np.ndarray
    act_map: np.ndarray
    grm_map: np.ndarray
    act_identity: bool
    limited: np.ndarray
    limit_range: np.ndarray
    slide_dof: np.ndarray
    yaw_dof: int
    servo_lead: np.ndarray
    toe_site: np.ndarray
    lateral_site: np.ndarray
    foot_body: np.ndarray
    eq: np.ndarray
    eq_twist: np.ndarray
    ankle_y_dof: tuple[int, int]
    ankle_z_dof: tuple[int, int]
    mocap: np.ndarray
    tibia: np.ndarray
    tibia_cols: dict
    foot_off: np.ndarray
    ankle_cols: dict
    yaw_act: int
    ankle_y_act: tuple[int, int]
    ankle_z_act: tuple[int, int]
    weld_brace: tuple[tuple[int, ...], tuple[int, ...]]
    sensors: dict
    act_sensor: np.ndarray
    cost_cols: np.ndarray
    pelvis_qpos: np.ndarray
    ncontrol: int

    @classmethod
    def from_model(cls, m: mujoco.MjModel) -> Layout:
        """Read the layout of a lizard model (``mjcf/lizard.xml`` or a variant of it).

        Raises:
            LizardInputError: a joint, body, site, equality or actuator of the naming scheme
                is missing.
        """
        act_names = tuple(m.actuator(i).name for i in range(m.nu))
        grm_name = "pelvis_yaw" if "pelvis_yaw" in act_names else "root_yaw"
        expected = sorted([*ACTUATED[1:], grm_name])
        if sorted(act_names) != expected:
            odd = sorted(set(expected) ^ set(act_names))
            raise LizardInputError(
                f"the model's actuators do not match the naming scheme (missing or extra: "
                f"{', '.join(odd[:4])})"
            )
        joint = {n: _id(m, "joint", n) for n in ("root_x", "root_y", *ACTUATED)}
        hinge_dof = [m.jnt_dofadr[joint[j]] for j in ACTUATED]
        hinge_jnt = np.array([joint[j] for j in ACTUATED])
        act_map = np.zeros((m.nu, len(ACTUATED)))
        for a in range(m.nu):
            if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT:
                pairs = [(int(m.actuator_trnid[a, 0]), 1.0)]
            else:  # fixed tendon: its joints and coefficients
                ten = int(m.actuator_trnid[a, 0])
                wraps = range(m.tendon_adr[ten], m.tendon_adr[ten] + m.tendon_num[ten])
                pairs = [(int(m.wrap_objid[w]), float(m.wrap_prm[w])) for w in wraps]
            for jid, coef in pairs:
                act_map[a, ACTUATED.index(m.joint(jid).name)] = coef * m.actuator_gear[a, 0]
        kp = m.actuator_gainprm[:, 0]
        kv = -m.actuator_biasprm[:, 2]
        sens = {
            m.sensor(i).name: (int(m.sensor_adr[i]), int(m.sensor_dim[i])) for i in range(m.nsensor)
        }
        for a in act_names:
            if f"{a}_torque" not in sens:
                raise LizardInputError(f"the model has no sensor named '{a}_torque'{folder_note()}")

        def per_side(kind: str, pattern: str) -> np.ndarray:
            return _arr([_id(m, kind, pattern.format(s=s)) for s in SIDES])

        def act(name: str) -> int:
            return act_names.index(name)

        tibia = _arr([_id(m, "body", f"{limb}_{side}_tibia") for limb, side in LEGS])
        foot = [_id(m, "body", f"{limb}_{side}_foot") for limb, side in LEGS]
        mocap = _arr([m.body_mocapid[b] for b in per_side("body", "hind_{s}_anchor")])

        def path_cols(b: int) -> np.ndarray:  # plan columns of the hinges above body b
            cols = []
            while b > 0:
                for j in range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b]):
                    if m.joint(j).name in ACTUATED:
                        cols.append(ACTUATED.index(m.joint(j).name))
                b = int(m.body_parentid[b])
            return _arr(sorted(cols))

        root = _id(m, "body", "anterior")
        return cls(
            grm_name=grm_name,
            root=root,
            root_z0=float(m.body_pos[root][2]),
            act_names=act_names,
            hinge_names=tuple(ACTUATED),
            hinge_qpos=_arr([m.jnt_qposadr[joint[j]] for j in ACTUATED]),
            hinge_dof=_arr(hinge_dof),
            act_map=_arr(act_map),
            grm_map=_arr(act_map[act(grm_name)]),
            act_identity=bool(np.array_equal(act_map, np.eye(*act_map.shape))),
            limited=_arr(np.flatnonzero(m.jnt_limited[hinge_jnt])),
            limit_range=_arr(m.jnt_range[hinge_jnt[m.jnt_limited[hinge_jnt] > 0]]),
            slide_dof=_arr([m.jnt_dofadr[joint[j]] for j in ("root_x", "root_y")]),
            yaw_dof=int(m.jnt_dofadr[joint["root_yaw"]]),
            servo_lead=_arr(kv / kp),
            toe_site=per_side("site", "hind_{s}_toe"),
            lateral_site=per_side("site", "hind_{s}_toe_lateral"),
            foot_body=per_side("body", "hind_{s}_foot"),
            eq=per_side("equality", "hind_{s}_stance"),
            eq_twist=per_side("equality", "hind_{s}_stance_twist"),
            ankle_y_dof=tuple(int(m.jnt_dofadr[joint[f"hind_{s}_ankle_y"]]) for s in SIDES),
            ankle_z_dof=tuple(int(m.jnt_dofadr[joint[f"hind_{s}_ankle_z"]]) for s in SIDES),
            mocap=mocap,
            tibia=tibia,
            tibia_cols={leg: path_cols(int(b)) for leg, b in zip(LEGS, tibia, strict=True)},
            foot_off=_arr([m.body_pos[b].copy() for b in foot]),
            ankle_cols={
                leg: [ACTUATED.index(f"{leg[0]}_{leg[1]}_ankle_{a}") for a in "zxy"] for leg in LEGS
            },
            yaw_act=act(grm_name),
            ankle_y_act=tuple(act(f"hind_{s}_ankle_y") for s in SIDES),
            ankle_z_act=tuple(act(f"hind_{s}_ankle_z") for s in SIDES),
            weld_brace=tuple(tuple(act(f"hind_{s}_{j}") for j in WELD_BRACED) for s in SIDES),
            sensors=sens,
            act_sensor=_arr([sens[f"{a}_torque"][0] for a in act_names]),
            cost_cols=_arr([act(j) for j in COST_JOINTS]),
            pelvis_qpos=_arr([m.jnt_qposadr[joint[j]] for j in ("root_yaw", "waist")]),
            ncontrol=int(mujoco.mj_stateSize(m, CONTROL_SPEC)),
        )

    def on_actuators(self, x: np.ndarray) -> np.ndarray:
        """Hinge-space rows (n, 31) on the actuators: ``x @ act_map.T`` (n, nu).

        Where ``act_map`` is the identity that product is ``x`` itself (but for the sign of a
        zero), and ``x`` is returned as it is, not a copy.
        """
        return x if self.act_identity else x @ self.act_map.T

    def servo_inputs(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The servos' inputs (n, nu) for planned hinge angles ``q`` and rates ``qd`` (n, 31).

        ctrl = target + (kv / kp) target rate, on the actuators.
        """
        return self.on_actuators(q) + self.servo_lead * self.on_actuators(qd)

    def sensor(self, rows: np.ndarray, name: str) -> np.ndarray:
        """Columns of sensor ``name`` in sensordata rows (n, nsensordata)."""
        adr, dim = self.sensors[name]
        return rows[..., adr : adr + dim]
