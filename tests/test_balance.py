"""The free trunk balanced through its hind legs (FreeSim.balance): joint torques, no residual."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import free_helpers
import numpy as np
import pytest

from lizard_mj.biomech import gait
from lizard_mj.biomech.balance import GAIN_SCALES, GAINS, STANCE_GAINS, Balance, Feedback
from lizard_mj.biomech.compliant import Stance
from lizard_mj.biomech.free import FreeSim
from lizard_mj.errors import LizardInputError

STEP = 3e-5  # T / 1000, the authors' step: a quick free run
ROOT = Path(__file__).resolve().parent.parent
#: A feedback of every kind, each gain at a fifth of its scale; the stance leg's part alone.
SOME = Balance.from_vector(0.2 * np.array(GAIN_SCALES), tick_s=3e-4)
STANCE_ONLY = Balance.from_vector(
    0.2 * np.array(GAIN_SCALES[: len(STANCE_GAINS)]), tick_s=3e-4, names=STANCE_GAINS
)


@pytest.fixture(scope="module")
def sim():
    return FreeSim(timestep=STEP)


def _run(sim, balance, stance=None, periods=2):
    sim.balance, sim.stance = balance, stance or Stance()
    try:
        return sim.run(gait.preset("authors"), residual_scale=0.0, periods=periods)
    finally:
        sim.balance, sim.stance = None, Stance()


def _same(a, b) -> bool:
    fields = ("qpos", "qvel", "act_force", "grf", "foot_moment")
    return len(a.t) == len(b.t) and all(
        np.array_equal(getattr(a, f), getattr(b, f)) for f in fields
    )


@pytest.mark.parametrize("stance", [Stance(), Stance(stiffness=0.1, depth_m=1e-4)])
def test_a_feedback_of_zero_gains_is_no_feedback_bit_for_bit(sim, stance):
    """Cut at every tick, the run is the uncut run: the solver goes on warm across the cuts."""
    assert _same(_run(sim, Balance(tick_s=2e-4), stance), _run(sim, None, stance))


def test_the_feedback_acts_through_the_hind_legs_servos_alone(sim):
    plain, fed = _run(sim, None), _run(sim, SOME)
    assert not _same(plain, fed)
    # no residual servo and no GRM servo acts: the ground is the only external force
    held = [*sim.residual_act, *np.atleast_1d(sim.rail.layout.yaw_act)]
    assert np.all(fed.act_force[:, held] == 0.0)
    assert fed.warnings == {}
    assert fed.grf[..., 2].min() >= 0.0  # the ground only pushes
    free_helpers.assert_inverse_reproduces_servo_forces(sim, fed)


def _state(sim) -> np.ndarray:
    """A state with the trunk 2 mm up, tilted, turning and 1 m/s under the gait's speed."""
    m = sim.model
    state = np.zeros(1 + m.nq + m.nv)
    z, roll, pitch = sim.held_q
    vz, vroll, vpitch = sim.held_dof
    state[1 + z], state[1 + roll], state[1 + pitch] = 0.002, 0.05, -0.04
    vel = state[1 + m.nq :]
    vel[[vz, vroll, vpitch]] = 0.1, 0.5, -0.3
    vel[m.jnt_dofadr[m.joint("root_x").id]] = -3.0  # 3 m/s: 1 m/s under the gait's
    return state


def test_a_tick_shifts_the_stance_legs_targets_by_the_mirrored_law(sim):
    m = sim.model
    n = 10
    stance = np.zeros((n, 2), dtype=bool)
    stance[:, 0] = True  # the left foot in stance, the right in swing
    qpos0 = np.zeros(m.nq)
    fb = Feedback(sim, STANCE_ONLY, stance, qpos0)
    state = _state(sim)
    ctrl = np.zeros((n, m.nu))
    fb.shift(2, 5, state, ctrl)
    g = STANCE_ONLY
    want = {
        "hind_left_hip_y": g.pitch_kp * -0.04 + g.pitch_kd * -0.3,
        "hind_left_hip_x": g.roll_kp * 0.05 + g.roll_kd * 0.5,
        "hind_left_knee": g.height_kp * 0.002 + g.height_kd * 0.1,
        "hind_left_hip_z": g.speed_kp * (3.0 - sim.cfg.speed),
    }
    for name, v in want.items():
        col = ctrl[:, m.actuator(name).id]
        assert np.allclose(col[2:5], v, rtol=1e-12) and v != 0.0, name
        assert not col[:2].any() and not col[5:].any()
    others = [a for a in range(m.nu) if m.actuator(a).name not in want]
    assert not ctrl[:, others].any()  # the swing leg and every other servo: untouched
    stance[:, 1] = True  # both in stance: the right leg's is the mirror image
    ctrl[:] = 0.0
    Feedback(sim, STANCE_ONLY, stance, qpos0).shift(0, 1, state, ctrl)
    for joint, sign in (("hip_y", 1.0), ("hip_x", 1.0), ("knee", -1.0), ("hip_z", -1.0)):
        left = ctrl[0, m.actuator(f"hind_left_{joint}").id]
        right = ctrl[0, m.actuator(f"hind_right_{joint}").id]
        assert right == sign * left, joint


def test_a_tick_places_the_swing_foot_by_the_mirrored_law(sim):
    """The swing leg's hips shift with pitch, roll and speed (foot placement); the knee not."""
    m = sim.model
    n = 6
    qpos0, state = np.zeros(m.nq), _state(sim)
    g = SOME
    want = {
        "hip_y": g.swing_pitch_kp * -0.04 + g.swing_pitch_kd * -0.3,
        "hip_x": g.swing_roll_kp * 0.05 + g.swing_roll_kd * 0.5,
        "hip_z": g.swing_speed_kp * (3.0 - sim.cfg.speed),
    }
    stance = np.zeros((n, 2), dtype=bool)
    stance[:, 0] = True  # the left foot in stance, the right in swing
    ctrl = np.zeros((n, m.nu))
    Feedback(sim, SOME, stance, qpos0).shift(1, 4, state, ctrl)
    stance_only = np.zeros((n, m.nu))
    Feedback(sim, STANCE_ONLY, stance, qpos0).shift(1, 4, state, stance_only)
    for joint, sign in (("hip_y", 1.0), ("hip_x", 1.0), ("hip_z", -1.0)):
        col = ctrl[:, m.actuator(f"hind_right_{joint}").id]
        v = sign * want[joint]
        assert np.allclose(col[1:4], v, rtol=1e-12) and v != 0.0, joint
        assert not col[:1].any() and not col[4:].any()
    assert not ctrl[:, m.actuator("hind_right_knee").id].any()
    left = [m.actuator(f"hind_left_{j}").id for j in ("hip_y", "hip_x", "knee", "hip_z")]
    assert np.array_equal(ctrl[:, left], stance_only[:, left])  # the stance leg as before
    ctrl[:] = 0.0
    stance[:] = ~stance  # the left leg swings: the right's law mirrored
    Feedback(sim, SOME, stance, qpos0).shift(1, 4, state, ctrl)
    for joint, sign in (("hip_y", 1.0), ("hip_x", 1.0), ("hip_z", 1.0)):
        assert np.allclose(ctrl[1:4, m.actuator(f"hind_left_{joint}").id], sign * want[joint])


@pytest.mark.parametrize(
    "bad",
    [
        {"pitch_kp": 6.0},
        {"height_kp": float("nan")},
        {"speed_kp": -0.6},
        {"swing_speed_kp": 0.6},
        {"tick_s": 1e-6},
        {"tick_s": 0.01},
    ],
)
def test_a_feedback_out_of_bounds_is_refused_in_one_line(bad):
    with pytest.raises(LizardInputError) as err:
        Balance(**bad).validate()
    assert "\n" not in str(err.value) and next(iter(bad)).split("_")[0] in str(err.value)


def test_the_gains_vector_round_trips():
    b = Balance.from_vector(np.arange(1, 13) * 0.01, tick_s=1e-3)
    assert np.array_equal(b.vector(), np.arange(1, 13) * 0.01) and len(GAINS) == 12
    assert b.ticks(1e-5) == 100 and b.as_dict()["tick_s"] == 1e-3
    stance = Balance.from_vector(np.arange(1, 8) * 0.01, names=STANCE_GAINS)
    assert np.array_equal(stance.vector()[:7], np.arange(1, 8) * 0.01)
    assert not stance.vector()[7:].any()  # a gain not named is zero
    with pytest.raises(LizardInputError):
        Balance.from_vector(np.zeros(7))


@pytest.mark.parametrize(("extra", "word"), [([], "optimum.json"), (["--tick", "0.01"], "tick")])
def test_the_experiment_refuses_bad_input_in_one_line(tmp_path, extra, word):
    script = str(ROOT / "experiments" / "balance_feedback.py")
    r = subprocess.run(
        [sys.executable, script, "--optimum", str(tmp_path), *extra],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert r.stderr.startswith("balance_feedback: ") and word in r.stderr
