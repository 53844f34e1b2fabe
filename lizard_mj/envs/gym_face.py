"""The Gymnasium face of the lizard tasks: ``gymnasium.make("lizard_mj/Undulate-v0")``.

The ids (:data:`GYM_IDS`) are registered when :mod:`lizard_mj.envs` is imported with
Gymnasium installed (the ``rl`` extra; this module needs it). Each makes the dm_control task
through Shimmy's ``DmControlCompatibilityV0`` and flattens its observation dict, in the
task's order, into one float32 vector (:class:`FlatObservation`); actions stay the task's
position targets (rad), as a float32 box with the task's bounds. dm_control's time limit
(discount 1) comes out as ``truncated``; an ending because the lizard failed (discount 0, see
:meth:`~lizard_mj.envs.tasks.Lizard.get_termination`) as ``terminated``.
"""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np

from lizard_mj.errors import LizardInputError
from lizard_mj.learn import RL_EXTRA_HINT

#: Gymnasium id -> task name of :data:`lizard_mj.envs.SUITE`.
GYM_IDS = {"lizard_mj/Undulate-v0": "undulate", "lizard_mj/Run-v0": "run"}


def _shimmy_wrapper():
    """Shimmy's dm_control wrapper class (its import registers Shimmy's own ids too)."""
    try:
        with warnings.catch_warnings():
            # Shimmy imports Gymnasium's MuJoCo viewer, whose GLFW import warns on a machine
            # with no display; nothing here opens a window.
            warnings.filterwarnings("ignore", message=r".*DISPLAY.*")
            from shimmy.dm_control_compatibility import DmControlCompatibilityV0
    except ImportError as exc:
        raise LizardInputError(f"Shimmy is not installed: {RL_EXTRA_HINT}") from exc
    return DmControlCompatibilityV0


class FlatObservation(gymnasium.ObservationWrapper):
    """The dm_control observation dict as one float32 vector, in the task's key order.

    ``observation_layout`` gives ``(name, size)`` of each part in order. The action box is
    float32 with the task's bounds (rad); actions reach the task as float64.
    """

    def __init__(self, env) -> None:
        super().__init__(env)
        spaces = env.observation_space.spaces
        keys = list(env.unwrapped._env.observation_spec())  # the task's order
        self.observation_layout = tuple((k, int(np.prod(spaces[k].shape))) for k in keys)
        n = sum(size for _, size in self.observation_layout)
        box = gymnasium.spaces.Box
        self.observation_space = box(-np.inf, np.inf, (n,), np.float32)
        a = env.action_space
        # Offscreen frames only; one frame a control step (Shimmy's fps is 1000 x the step).
        self.metadata = {"render_modes": ["rgb_array"], "render_fps": 1.0 / env.unwrapped.dt}
        self.action_space = box(a.low.astype(np.float32), a.high.astype(np.float32), a.shape)

    def observation(self, observation) -> np.ndarray:
        """The parts of ``observation`` in order, as one float32 vector."""
        return np.concatenate(
            [np.asarray(observation[k], np.float32).ravel() for k, _ in self.observation_layout]
        )

    def step(self, action):
        """One control step with ``action`` (rad) as float64 targets."""
        return super().step(np.asarray(action, dtype=np.float64))


def make_env(task: str = "undulate", render_mode: str | None = None, **task_kwargs):
    """A Gymnasium environment of ``task`` (``undulate``, ``run``): flat float32 observations.

    Args:
        task: Task name of the suite.
        render_mode: ``None`` or ``"rgb_array"`` (dm_control's offscreen renderer).
        **task_kwargs: The task factory's keywords (``time_limit``, ``gait``, ``random``).

    Raises:
        LizardInputError: Gymnasium or Shimmy missing, an unknown task or keyword.
    """
    from lizard_mj.envs.suite import load

    if render_mode not in (None, "rgb_array"):
        raise LizardInputError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
    wrapper = _shimmy_wrapper()
    return FlatObservation(wrapper(load(task, task_kwargs=task_kwargs), render_mode=render_mode))


def register() -> None:
    """Register :data:`GYM_IDS` with Gymnasium (again: nothing new)."""
    for gym_id, task in GYM_IDS.items():
        if gym_id not in gymnasium.registry:
            gymnasium.register(
                id=gym_id,
                entry_point=f"{__name__}:make_env",
                kwargs={"task": task},
                disable_env_checker=True,  # the tests run check_env; no per-make overhead
            )
