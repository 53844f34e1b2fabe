"""The servos' strength in the dm_control tasks: force limits compiled into the task models.

Each servo's force range is ``STRENGTH`` times the largest |force| it needs on the ``optimum``
and ``authors`` gaits (the forward servo forces of a 2-period run of the gait model with the
task's stance), and at least its force at a 0.1 rad error. The gaits run as before (never
clipped); a policy cannot ask a 10 g lizard for arbitrary torques. :func:`derive` computes the
table from the gait model; :data:`FORCE_LIMITS` is its output, written by
``python experiments/env_strength.py --write`` and held to :func:`derive` by a test, so that
building an environment runs no simulation.
"""

from __future__ import annotations

import numpy as np

#: Servo strength: this many times the largest torque the presets' gaits need.
STRENGTH = 3.0
#: The gaits whose peak servo forces size the strength (:func:`~lizard_mj.biomech.gait.preset`).
GAITS = ("optimum", "authors")
#: The smallest strength: a servo's force at this position error (rad).
MIN_ERROR = 0.1


def derive(stance: str) -> dict[str, float]:
    """Force limit of each actuator (N m) for the tasks of a stance (``weld`` or ``connect``)."""
    from lizard_mj.biomech.gait import GaitConfig, preset
    from lizard_mj.biomech.model import MORPHOLOGIES
    from lizard_mj.biomech.sim import GaitSim

    sim = GaitSim(MORPHOLOGIES["paper"], GaitConfig(periods=2, stance=stance), nthread=1)
    peak = np.max(
        [np.abs(sim.run(preset(g), inverse=False).actuator_force).max(axis=0) for g in GAITS],
        axis=0,
    )
    limit = np.maximum(STRENGTH * peak, MIN_ERROR * sim.model.actuator_gainprm[:, 0])
    return dict(zip(sim.layout.act_names, limit.tolist(), strict=True))


# Written by `python experiments/env_strength.py --write`: do not edit by hand.
FORCE_LIMITS: dict[str, dict[str, float]] = {
    "weld": {
        "root_yaw": 18.943510072691783,
        "waist": 4.071275523721609,
        "tail": 1.249485390703006,
        "fore_left_shoulder_z": 0.017585075134867345,
        "fore_left_shoulder_x": 0.00734353125,
        "fore_left_shoulder_y": 0.003402140625000003,
        "fore_left_knee": 0.006505734743764758,
        "fore_left_ankle_z": 0.0016212218798209543,
        "fore_left_ankle_x": 0.0002325937499999997,
        "fore_left_ankle_y": 0.0007350468750000056,
        "fore_right_shoulder_z": 0.021705814021973874,
        "fore_right_shoulder_x": 0.00734353125,
        "fore_right_shoulder_y": 0.003402140625000003,
        "fore_right_knee": 0.006864077764548444,
        "fore_right_ankle_z": 0.002020407319658416,
        "fore_right_ankle_x": 0.0002325937499999997,
        "fore_right_ankle_y": 0.0007350468750000056,
        "hind_left_hip_z": 2.2690132181507603,
        "hind_left_hip_x": 2.952480375856359,
        "hind_left_hip_y": 2.2915703791123248,
        "hind_left_knee": 2.097713278505046,
        "hind_left_ankle_z": 0.19353871189272165,
        "hind_left_ankle_x": 3.19901755248023,
        "hind_left_ankle_y": 0.010377712605849626,
        "hind_right_hip_z": 2.270126707918692,
        "hind_right_hip_x": 2.952480375856359,
        "hind_right_hip_y": 2.2915703791123248,
        "hind_right_knee": 2.097713278505046,
        "hind_right_ankle_z": 0.19353871189272165,
        "hind_right_ankle_x": 3.2002812217252057,
        "hind_right_ankle_y": 0.00951301088189388,
    },
    "connect": {
        "root_yaw": 18.943510072691783,
        "waist": 4.071275523721609,
        "tail": 1.0589695312500005,
        "fore_left_shoulder_z": 0.013756048341794292,
        "fore_left_shoulder_x": 0.00734353125,
        "fore_left_shoulder_y": 0.003402140625000003,
        "fore_left_knee": 0.0044529191887652305,
        "fore_left_ankle_z": 0.0011293173057326136,
        "fore_left_ankle_x": 0.0002325937499999997,
        "fore_left_ankle_y": 0.0007350468750000056,
        "fore_right_shoulder_z": 0.013756048341790159,
        "fore_right_shoulder_x": 0.00734353125,
        "fore_right_shoulder_y": 0.003402140625000003,
        "fore_right_knee": 0.004452833909324466,
        "fore_right_ankle_z": 0.0011292686866168373,
        "fore_right_ankle_x": 0.0002325937499999997,
        "fore_right_ankle_y": 0.0007350468750000056,
        "hind_left_hip_z": 1.0481940813809647,
        "hind_left_hip_x": 2.952480375856359,
        "hind_left_hip_y": 2.2915703791123248,
        "hind_left_knee": 2.097713278505046,
        "hind_left_ankle_z": 0.19353871189272165,
        "hind_left_ankle_x": 0.5485895123015414,
        "hind_left_ankle_y": 0.010429911591049449,
        "hind_right_hip_z": 1.0481940813809647,
        "hind_right_hip_x": 2.952480375856359,
        "hind_right_hip_y": 2.2915703791123248,
        "hind_right_knee": 2.097713278505046,
        "hind_right_ankle_z": 0.19353871189272165,
        "hind_right_ankle_x": 0.5485929987733797,
        "hind_right_ankle_y": 0.009558763643970628,
    },
}
