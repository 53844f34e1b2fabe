"""The task factories of the lizard suite (``run``, ``undulate``) and their tags.

* ``run``: the actions are position targets (rad) for the 30 servoed joints q4..q33 (waist,
  tail, fore and hind legs); the pelvis yaw follows 20 deg sin(2 pi t / T), as in the paper:
  through the stance foot on the ground, through the GRM servo on q3 in flight. The targets
  reach the servos through a first-order activation filter (3 ms, a muscle's activation
  time) that is MuJoCo actuator dynamics (``dyntype="filterexact"``), as flybody does; the
  stance is the gait model's rule on the live state, with the toe alone pinned (random
  whole-body targets would drive a welded leg's light segments against the weld).
* ``undulate``: the actions are the waist and tail targets only; the legs follow a sine gait
  (default: the ``optimum`` preset, the CMA-ES optimum of ``lizard-mj optimize``) and its
  stance plan on the paper's weld. Over a control step the targets follow the parabola
  through the last three actions, and the servos get that path's rate as their rate
  reference, as the gait model's servos get the sine's: a sine policy reproduces the gait
  model's torques.

Both reward forward speed near 4 m/s times a squared-torque term, in [0, 1]. Their tag is
``position_targets``: the actions are joint angles in rad within the action spec's bounds (not
the [-1, 1] of dm_control's ``benchmarking`` tasks).
"""

from __future__ import annotations

import inspect
import math

import numpy as np
from dm_control.rl import control
from dm_control.utils import containers

from lizard_mj.biomech.gait import GaitParams, preset
from lizard_mj.biomech.model import COST_JOINTS
from lizard_mj.envs.physics import CONTROL_TIMESTEP, Physics, Setup
from lizard_mj.envs.tasks import Lizard
from lizard_mj.errors import LizardInputError, lookup

DEFAULT_TIME_LIMIT = 0.3  # s: 10 strides
#: The legs' gait when none is given.
DEFAULT_GAIT = "optimum"
SUITE = containers.TaggedTasks()


def run_setup(gait: GaitParams) -> Setup:
    """The ``run`` task's physics: every servo driven, stance by events, pinned toe, filter."""
    return Setup(
        gait=gait,
        controlled=COST_JOINTS,
        schedule="events",
        stance="connect",
        rate_reference=False,
        activation_s=3e-3,
    )


def undulate_setup(gait: GaitParams) -> Setup:
    """The ``undulate`` task's physics: waist and tail driven, the plan's stance, the weld."""
    return Setup(gait=gait, controlled=("waist", "tail"), schedule="plan", stance="weld")


def _make(
    name: str,
    setup_of,
    random,
    gait: GaitParams | None,
    time_limit: float,
    environment_kwargs: dict | None,
) -> control.Environment:
    if not (isinstance(time_limit, int | float) and math.isfinite(time_limit) and time_limit > 0):
        raise ValueError(f"time_limit must be a finite number of seconds > 0, got {time_limit!r}")
    if gait is not None and not isinstance(gait, GaitParams):
        raise ValueError(f"gait must be a GaitParams, got {type(gait).__name__}")
    if not (
        random is None
        or isinstance(random, np.random.RandomState)
        or (isinstance(random, int | np.integer) and not isinstance(random, bool) and random >= 0)
    ):
        raise ValueError(
            f"random must be None, a seed (int >= 0) or a numpy RandomState, got {random!r}"
        )
    env_kw = dict(environment_kwargs or {})
    taken = sorted({"time_limit", "control_timestep", "physics", "task"} & set(env_kw))
    if taken:
        raise ValueError(
            f"environment_kwargs may not set {', '.join(taken)}: the task sets them "
            "(time_limit is a task keyword)"
        )
    setup = setup_of((gait or preset(DEFAULT_GAIT)).validate())
    physics = Physics.make(setup)
    return control.Environment(
        physics,
        Lizard(setup, random=random, name=name),
        time_limit=time_limit,
        control_timestep=CONTROL_TIMESTEP,
        **env_kw,
    )


@SUITE.add("position_targets")
def run(
    time_limit: float = DEFAULT_TIME_LIMIT,
    random=None,
    gait: GaitParams | None = None,
    environment_kwargs: dict | None = None,
) -> control.Environment:
    """All joint targets are actions; reward: 4 m/s with little squared torque."""
    return _make("run", run_setup, random, gait, time_limit, environment_kwargs)


@SUITE.add("position_targets")
def undulate(
    time_limit: float = DEFAULT_TIME_LIMIT,
    random=None,
    gait: GaitParams | None = None,
    environment_kwargs: dict | None = None,
) -> control.Environment:
    """Waist and tail targets are actions, the legs follow ``gait``; same reward as ``run``."""
    return _make("undulate", undulate_setup, random, gait, time_limit, environment_kwargs)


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
