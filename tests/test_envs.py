"""The dm_control tasks on the 33-DOF lizard: specs, seeds, stance, rewards, contracts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lizard_mj import envs
from lizard_mj.biomech import gait
from lizard_mj.errors import LizardInputError


# ----------------------------------------------------------------------- environment
@pytest.fixture(scope="module", params=envs.TASKS)
def env(request):
    return envs.load(request.param, task_kwargs={"random": 0})


def _check_obs(spec, obs):
    assert set(spec) == set(obs)
    for k, v in obs.items():
        assert np.shape(v) == spec[k].shape, k
        assert np.all(np.isfinite(v)), k


def test_specs_match_and_rewards_in_range(env):
    ts = env.reset()
    spec = env.observation_spec()
    _check_obs(spec, ts.observation)
    aspec = env.action_spec()
    rng = np.random.default_rng(0)
    for _ in range(30):
        a = rng.uniform(aspec.minimum, aspec.maximum)
        ts = env.step(a)
        _check_obs(spec, ts.observation)
        assert 0.0 <= ts.reward <= 1.0
        if ts.last():  # random targets fail the run task within a few steps
            assert ts.discount == 0.0
            break


def test_seeds(env):
    task = env.task.name

    def trajectory(seed):
        e = envs.load(task, task_kwargs={"random": seed})
        ts = e.reset()
        first = ts.observation["joint_angles"].copy()
        a = e.action_spec()
        rng = np.random.default_rng(7)
        obs = []
        for _ in range(20):
            ts = e.step(rng.uniform(a.minimum, a.maximum))
            obs.append(np.concatenate([v.ravel() for v in ts.observation.values()]))
        return first, np.array(obs)

    f1, o1 = trajectory(3)
    f2, o2 = trajectory(3)
    f3, _ = trajectory(4)
    assert np.array_equal(o1, o2) and np.array_equal(f1, f2)
    assert not np.array_equal(f1, f3)


def test_every_element_named_and_cameras():
    e = envs.load("run")
    m = e.physics.model.ptr
    import mujoco

    for objtype, n in (
        (mujoco.mjtObj.mjOBJ_BODY, m.nbody),
        (mujoco.mjtObj.mjOBJ_JOINT, m.njnt),
        (mujoco.mjtObj.mjOBJ_GEOM, m.ngeom),
        (mujoco.mjtObj.mjOBJ_SITE, m.nsite),
        (mujoco.mjtObj.mjOBJ_ACTUATOR, m.nu),
        (mujoco.mjtObj.mjOBJ_SENSOR, m.nsensor),
        (mujoco.mjtObj.mjOBJ_CAMERA, m.ncam),
    ):
        for i in range(1 if objtype == mujoco.mjtObj.mjOBJ_BODY else 0, n):
            assert mujoco.mj_id2name(m, objtype, i), (objtype, i)
    assert m.ncam >= 2
    assert e.physics.render(height=48, width=64, camera_id="side").std() > 1.0


def test_random_policy_1000_steps_without_warnings():
    e = envs.load("run", task_kwargs={"random": 1})
    a = e.action_spec()
    rng = np.random.default_rng(1)
    ts = e.reset()
    steps = 0
    while steps < 1000:
        if ts.last():
            ts = e.reset()
        ts = e.step(rng.uniform(a.minimum, a.maximum))
        steps += 1
        assert not np.any(e.physics.data.warning.number), e.physics.data.warning.number
        assert np.all(np.isfinite(e.physics.data.qpos))


def _sine_policy(env, params):
    """The optimised sine gait's waist and tail angles as actions (rad)."""

    def act(t):
        w = 2 * math.pi / 0.03
        return np.array(
            [
                params.waist_amplitude * math.sin(w * t + params.waist_phase),
                params.tail_amplitude * math.sin(w * t + params.tail_phase),
            ]
        )

    return act


def test_undulate_with_the_optimised_gait_runs_at_speed_cheaply():
    """The gait model's optimum as the policy: ~4 m/s, low torque, stance as the plan says."""
    e = envs.load("undulate", task_kwargs={"random": 0})
    p = gait.preset("optimum")
    policy = _sine_policy(e, p)
    ts = e.reset()
    speeds, sq = [], []
    stance = []
    while not ts.last():
        ts = e.step(policy(e.physics.data.time + 5e-4))
        speeds.append(e.physics.forward_speed())
        sq.append(e.physics.squared_torque())
        stance.append(e.physics.stance().copy())
    speeds, sq, stance = np.array(speeds), np.array(sq), np.array(stance)
    late = slice(len(speeds) // 3, None)
    assert abs(speeds[late].mean() - 4.0) < 0.25
    plan_duty = e.physics.plan.stance[:, 0].mean()
    assert abs(stance[late, 0].mean() - plan_duty) < 0.05
    assert sq[late].mean() < 0.4  # cheaper than the authors' gait's Eq 21 cost
    # A zero-amplitude body (straight, no undulation) costs more torque at the held legs.
    e2 = envs.load("undulate", task_kwargs={"random": 0})
    ts = e2.reset()
    sq2 = []
    while not ts.last():
        ts = e2.step(np.zeros(2))
        sq2.append(e2.physics.squared_torque())
    assert np.mean(sq2[len(sq2) // 3 :]) > sq[late].mean()


def test_run_task_stance_events_pin_the_toe():
    """In `run` a landed toe stays where it landed until the ground would have to pull."""
    e = envs.load("run", task_kwargs={"random": 0})
    ts = e.reset()
    ph = e.physics
    anchors, toes, landings, before = [], [], 0, ph.stance()[0]
    while not ts.last():
        k = ph.plan_step()
        ts = e.step(ph.planned_targets(k + 49))  # the gait's own targets
        st = ph.stance()
        if st[0]:
            anchors.append(ph.data.mocap_pos[ph.layout.mocap[0]].copy())
            toes.append(ph.data.site_xpos[ph.layout.toe_site[0]].copy())
        landings += int(st[0] and not before)
        before = st[0]
    assert len(toes) > 20
    slip = np.linalg.norm(np.array(toes) - np.array(anchors), axis=1)
    assert slip.max() < 2e-4  # m
    assert landings > 0


# ------------------------------------------------------- dm_control's state contracts
def _drive(physics, task, actions):
    """Control steps on the physics alone (no episode bookkeeping): the states after each."""
    out = []
    for a in actions:
        task.before_step(a, physics)
        physics.step(50)
        out.append(physics.get_state())
    return np.array(out)


def _actions(env, n, seed):
    spec = env.action_spec()
    return np.random.default_rng(seed).uniform(spec.minimum, spec.maximum, (n, *spec.shape))


@pytest.mark.parametrize("task", envs.TASKS)
def test_copy_steps_like_the_original(task):
    e = envs.load(task, task_kwargs={"random": 2})
    e.reset()
    acts = _actions(e, 60, 5)
    _drive(e.physics, e.task, acts[:25])
    twin = e.physics.copy()
    a = _drive(e.physics, e.task, acts[25:])
    b = _drive(twin, e.task, acts[25:])
    assert np.array_equal(a, b)
    assert twin.stance().tolist() == e.physics.stance().tolist()


@pytest.mark.parametrize("task", envs.TASKS)
def test_set_state_round_trip_continues_bit_for_bit(task):
    e = envs.load(task, task_kwargs={"random": 3})
    e.reset()
    acts = _actions(e, 80, 6)
    _drive(e.physics, e.task, acts[:30])
    saved = e.physics.get_state()
    first = _drive(e.physics, e.task, acts[30:])
    _drive(e.physics, e.task, acts[:7])  # wander off: other stance, other action history
    e.physics.set_state(saved)
    again = _drive(e.physics, e.task, acts[30:])
    assert np.array_equal(first, again)
    # the state holds what decides the next step: time, stance, anchors, actions, filter
    m = e.physics.model.ptr
    assert saved.size == mujoco_state_size(m)


def mujoco_state_size(m):
    import mujoco

    return mujoco.mj_stateSize(m, int(mujoco.mjtState.mjSTATE_INTEGRATION))


@pytest.mark.parametrize("task", envs.TASKS)
def test_a_control_step_in_rollouts_is_a_step_by_step_loop(task):
    """Physics steps in rollouts split at contact switches give what one step at a time does:
    the switches fall on the same physics step, bit for bit."""
    e = envs.load(task, task_kwargs={"random": 4})
    e.reset()
    one = e.physics.copy()
    acts = _actions(e, 40, 8)
    chunked = _drive(e.physics, e.task, acts)
    single, stances = [], set()
    for a in acts:
        e.task.before_step(a, one)
        for _ in range(50):
            one.step(1)
            stances.add(tuple(one.stance()))
        single.append(one.get_state())
    assert len(stances) >= 2  # the window crosses contact switches
    assert np.array_equal(chunked, np.array(single))


def test_filter_state_is_actuator_activation():
    e = envs.load("run", task_kwargs={"random": 0})
    m = e.physics.model.ptr
    import mujoco

    filtered = m.actuator_dyntype == mujoco.mjtDyn.mjDYN_FILTEREXACT
    assert m.na == int(filtered.sum()) == 30 and not filtered[e.physics.layout.yaw_act]
    assert np.allclose(m.actuator_dynprm[filtered, 0], 3e-3)
    assert envs.load("undulate").physics.model.ptr.na == 0


def test_suite_is_tagged_and_bad_arguments_are_refused():
    assert set(envs.SUITE.tagged("position_targets")) == {"run", "undulate"}
    e = envs.load("undulate")
    e.reset()
    with pytest.raises(ValueError, match="shape"):
        e.step(np.zeros(3))
    with pytest.raises(ValueError, match="shape"):
        e.step(0.1)
    with pytest.raises(ValueError, match="finite"):
        e.step(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="time_limit"):
        envs.load("run", task_kwargs={"time_limit": float("nan")})


def test_unknown_task_is_a_clear_error():
    with pytest.raises(LizardInputError, match="unknown task 'swim'"):
        envs.load("swim")
