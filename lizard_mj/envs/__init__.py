"""dm_control environments of the running lizard: ``envs.load("run")`` / ``envs.load("undulate")``.

Example::

    from lizard_mj import envs
    env = envs.load("undulate", task_kwargs={"random": 0})
    ts = env.reset()
    while not ts.last():
        ts = env.step(env.action_spec().generate_value())

Modules: :mod:`.physics` (the physics and its stance contacts), :mod:`.features` (what the
tasks observe), :mod:`.tasks` (the task), :mod:`.suite` (factories and tags),
:mod:`.strength` (the servos' force limits), :mod:`.policies` (reference policies),
:mod:`.gym_face` (the Gymnasium ids ``lizard_mj/Undulate-v0``, ``lizard_mj/Run-v0``; the
``rl`` extra).
"""

from __future__ import annotations

import lizard_mj

lizard_mj.triton_before_egl()  # before dm_control opens its EGL display

from lizard_mj.envs.physics import Physics, Setup  # noqa: E402
from lizard_mj.envs.suite import SUITE, load  # noqa: E402
from lizard_mj.envs.tasks import Lizard  # noqa: E402

TASKS = tuple(SUITE)

try:  # the Gymnasium ids, where the rl extra is installed
    from lizard_mj.envs import gym_face
except ImportError:  # no Gymnasium: the dm_control tasks alone
    gym_face = None
else:
    gym_face.register()


__all__ = ["SUITE", "TASKS", "Lizard", "Physics", "Setup", "load"]
