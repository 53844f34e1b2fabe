"""dm_control's suite contract (``dm_control/suite/suite_test.py``) run over every lizard task,
and the task models' compiled limits held to their derivation."""

from __future__ import annotations

import numpy as np
import pytest
from dm_control.rl import control
from dm_control.rl.control import PhysicsError

from lizard_mj import envs
from lizard_mj.envs import strength
from lizard_mj.envs.physics import action_bounds, compile_task_model, rate_caps
from lizard_mj.errors import LizardInputError

TASKS = envs.TASKS
#: Seeds of the bang-bang episodes (each action component at its bound, switched at random).
BANG_BANG_SEEDS = tuple(range(12))


def _random_episode(env, seed, steps=None, spread=1.0):
    """Uniform random targets over ``spread`` of each action's range, around its middle."""
    spec = env.action_spec()
    mid, half = (spec.minimum + spec.maximum) / 2, spread * (spec.maximum - spec.minimum) / 2
    rng = np.random.default_rng(seed)
    ts = env.reset()
    out = [ts]
    while not ts.last() and (steps is None or len(out) <= steps):
        ts = env.step(rng.uniform(mid - half, mid + half))
        out.append(ts)
    return out


@pytest.mark.parametrize("task", TASKS)
def test_task_conforms_to_spec(task):
    env = envs.load(task, task_kwargs={"random": 0})
    ospec, aspec = env.observation_spec(), env.action_spec()
    assert aspec.dtype == np.float64 and np.all(aspec.minimum < aspec.maximum)
    for ts in _random_episode(env, 0, steps=40):
        assert set(ts.observation) == set(ospec)
        for name, arr in ts.observation.items():
            assert arr.shape == ospec[name].shape and arr.dtype == ospec[name].dtype, name
            assert np.all(np.isfinite(arr)), name
        if ts.first():
            assert ts.reward is None and ts.discount is None
        else:
            assert isinstance(ts.reward, float) and 0.0 <= ts.reward <= 1.0
            assert isinstance(ts.discount, float) and 0.0 <= ts.discount <= 1.0


@pytest.mark.parametrize("task", TASKS)
def test_environment_is_deterministic(task):
    a = _random_episode(envs.load(task, task_kwargs={"random": 0}), 1, steps=30)
    b = _random_episode(envs.load(task, task_kwargs={"random": 0}), 1, steps=30)
    for x, y in zip(a, b, strict=True):
        assert x.step_type == y.step_type and x.reward == y.reward and x.discount == y.discount
        for k in x.observation:
            np.testing.assert_array_equal(x.observation[k], y.observation[k], err_msg=k)


@pytest.mark.parametrize("task", TASKS)
def test_task_supports_environment_kwargs(task):
    env = envs.load(task, environment_kwargs={"flat_observation": True})
    assert set(env.observation_spec()) == {control.FLAT_OBSERVATION_KEY}


@pytest.mark.parametrize("task", TASKS)
def test_observation_arrays_dont_share_memory(task):
    env = envs.load(task)
    first = env.reset()
    spec = env.action_spec()
    second = env.step(np.clip(np.zeros(spec.shape), spec.minimum, spec.maximum))
    for name, arr in first.observation.items():
        assert not np.may_share_memory(arr, second.observation[name]), name


@pytest.mark.parametrize("task", TASKS)
def test_observations_dont_contain_constant_elements(task):
    env = envs.load(task, task_kwargs={"random": 0})
    # Targets over half their range: whole episodes in which both feet land (the full range
    # fails `run` within a few steps, before the right foot lands).
    steps = _random_episode(env, 0, spread=0.5) + _random_episode(env, 1, spread=0.5)
    for name in env.observation_spec():
        arr = np.array([ts.observation[name] for ts in steps])
        constant = np.all(arr == arr[0], axis=0)
        assert not np.any(constant), (name, np.flatnonzero(constant))


@pytest.mark.parametrize("task", TASKS)
def test_initial_state_is_randomized(task):
    env = envs.load(task, task_kwargs={"random": 42})
    o1, o2 = env.reset().observation, env.reset().observation
    assert not all(np.array_equal(o1[k], o2[k]) for k in o1)


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.slow
def test_bang_bang_actions_at_the_bounds_never_raise(task):
    """Each action component at its lower or upper bound, switched at random every control
    step: a full episode for each of 12 seeds without a PhysicsError or a MuJoCo warning."""
    errors = []
    for seed in BANG_BANG_SEEDS:
        env = envs.load(task, task_kwargs={"random": seed})
        spec = env.action_spec()
        rng = np.random.RandomState(seed)
        ts = env.reset()
        try:
            while not ts.last():
                hi = rng.rand(*spec.shape) < 0.5
                ts = env.step(np.where(hi, spec.maximum, spec.minimum))
                assert not np.any(env.physics.data.warning.number)
        except PhysicsError as e:
            errors.append((seed, str(e)))
    assert errors == []


@pytest.mark.parametrize("task", TASKS)
def test_copy_with_a_shared_model_does_not_share_the_mutated_model(task):
    env = envs.load(task, task_kwargs={"random": 0})
    env.reset()
    twin = env.physics.copy(share_model=True)
    assert twin.model.ptr is not env.physics.model.ptr
    before = twin.model.ptr.actuator_gainprm.copy()
    spec = env.action_spec()
    for _ in range(60):  # through touch-downs: the original's servo set-up changes
        env.step(spec.maximum)
    assert np.array_equal(twin.model.ptr.actuator_gainprm, before)


def test_force_limits_are_their_derivation():
    """The table compiled into the task models is what the gait model gives (strength.derive).

    To 1e-9 of each limit: MuJoCo's arithmetic differs in the last bits between processors
    (3e-13 of a limit between two of these machines), a changed derivation by far more.
    """
    for stance, table in strength.FORCE_LIMITS.items():
        derived = strength.derive(stance)
        assert table.keys() == derived.keys(), stance
        for name, limit in table.items():
            assert derived[name] == pytest.approx(limit, rel=1e-9, abs=0.0), (stance, name)
    for task, stance in (("run", "connect"), ("undulate", "weld")):
        m = envs.load(task).physics.model.ptr
        names = [m.actuator(i).name for i in range(m.nu)]
        lim = np.array([strength.FORCE_LIMITS[stance][n] for n in names])
        assert np.all(m.actuator_forcelimited == 1)
        assert np.array_equal(m.actuator_forcerange, np.stack([-lim, lim], axis=1))


@pytest.mark.parametrize("task", TASKS)
def test_action_ranges_compiled_into_the_model(task):
    env = envs.load(task)
    ph = env.physics
    m, setup = ph.model.ptr, ph.setup
    _, lay, _, plan = compile_task_model(setup)
    lo, hi = action_bounds(lay, plan, m, setup.controlled)
    spec = env.action_spec()
    assert np.array_equal(spec.minimum, lo) and np.array_equal(spec.maximum, hi)
    idx = ph.controlled_actuators()
    assert np.all(m.actuator_ctrllimited[idx] == 1)
    cr = m.actuator_ctrlrange[idx]
    # the range is the gait's own widened by 15 deg, inside the joint's range
    assert np.all(lo >= m.jnt_range[m.actuator_trnid[idx, 0], 0])
    assert np.all(hi <= m.jnt_range[m.actuator_trnid[idx, 0], 1])
    if setup.rate_reference:  # the path's reach and the rate lead past the action range
        reach = (hi - lo) / 8 + lay.servo_lead[idx] * rate_caps(lay, plan)[idx]
        assert np.allclose(cr[:, 0], lo - reach) and np.allclose(cr[:, 1], hi + reach)
    else:
        assert np.array_equal(cr[:, 0], lo) and np.array_equal(cr[:, 1], hi)


def test_load_refuses_unknown_task_kwargs_and_bad_state():
    with pytest.raises(LizardInputError, match=r"unknown key.*'speed'"):
        envs.load("run", task_kwargs={"speed": 3.0})
    with pytest.raises(ValueError, match="gait must be a GaitParams"):
        envs.load("undulate", task_kwargs={"gait": "optimum"})
    env = envs.load("undulate")
    env.reset()
    state = env.physics.get_state()
    bad = state.copy()
    bad[3] = np.nan
    with pytest.raises(ValueError, match="finite"):
        env.physics.set_state(bad)
    with pytest.raises(ValueError, match="shape"):
        env.physics.set_state(state[:-1])
