"""dm_control environments of the running lizard: ``envs.load("run")`` / ``envs.load("undulate")``.

Example::

    from lizard_mj import envs
    env = envs.load("undulate", task_kwargs={"random": 0})
    ts = env.reset()
    while not ts.last():
        ts = env.step(env.action_spec().generate_value())
"""

from __future__ import annotations

from lizard_mj.envs.lizard import SUITE, Physics, Run, Undulate

TASKS = tuple(SUITE)


def load(task_name: str, task_kwargs: dict | None = None,
         environment_kwargs: dict | None = None):  # fmt: skip
    """A :class:`dm_control.rl.control.Environment` for ``task_name`` (``run``, ``undulate``).

    Args:
        task_name: Task name.
        task_kwargs: Keyword arguments of the task factory: ``random`` (seed or
            ``numpy.random.RandomState``), ``time_limit`` (s), ``gait``
            (:class:`~lizard_mj.biomech.gait.GaitParams` the legs follow).
        environment_kwargs: Keyword arguments of ``control.Environment``.

    Raises:
        LizardInputError: an unknown task name.
    """
    from lizard_mj.errors import lookup

    factory = lookup(SUITE, task_name, "task")
    kw = dict(task_kwargs or {})
    if environment_kwargs is not None:
        kw["environment_kwargs"] = environment_kwargs
    return factory(**kw)


__all__ = ["SUITE", "TASKS", "Physics", "Run", "Undulate", "load"]
