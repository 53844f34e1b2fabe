"""dm_control environments of the running lizard: ``envs.load("run")`` / ``envs.load("undulate")``.

Example::

    from lizard_mj import envs
    env = envs.load("undulate", task_kwargs={"random": 0})
    ts = env.reset()
    while not ts.last():
        ts = env.step(env.action_spec().generate_value())

Modules: :mod:`.physics` (the physics and its stance contacts), :mod:`.features` (what the
tasks observe), :mod:`.tasks` (the task), :mod:`.suite` (factories and tags),
:mod:`.strength` (the servos' force limits), :mod:`.policies` (reference policies).
"""

from __future__ import annotations

import inspect

from lizard_mj.envs.physics import Physics, Setup
from lizard_mj.envs.suite import SUITE
from lizard_mj.envs.tasks import Lizard
from lizard_mj.errors import LizardInputError, lookup

TASKS = tuple(SUITE)


def load(task_name: str, task_kwargs: dict | None = None, environment_kwargs: dict | None = None):
    """A :class:`dm_control.rl.control.Environment` for ``task_name`` (``run``, ``undulate``).

    Args:
        task_name: Task name.
        task_kwargs: Keyword arguments of the task factory: ``random`` (seed or
            ``numpy.random.RandomState``), ``time_limit`` (s), ``gait``
            (:class:`~lizard_mj.biomech.gait.GaitParams` the legs follow).
        environment_kwargs: Keyword arguments of ``control.Environment``.

    Raises:
        LizardInputError: an unknown task name, or a ``task_kwargs`` key the task does not
            take.
    """
    factory = lookup(SUITE, task_name, "task")
    if task_kwargs is not None and not isinstance(task_kwargs, dict):
        raise LizardInputError(f"task_kwargs must be a dict, got {type(task_kwargs).__name__}")
    kw = dict(task_kwargs or {})
    allowed = [p for p in inspect.signature(factory).parameters if p != "environment_kwargs"]
    unknown = sorted(set(kw) - set(allowed))
    if unknown:
        raise LizardInputError(
            f"task_kwargs has unknown key(s) {', '.join(map(repr, unknown))}: the "
            f"{task_name!r} task takes {', '.join(allowed)}"
        )
    if environment_kwargs is not None:
        kw["environment_kwargs"] = environment_kwargs
    return factory(**kw)


__all__ = ["SUITE", "TASKS", "Lizard", "Physics", "Setup", "load"]
