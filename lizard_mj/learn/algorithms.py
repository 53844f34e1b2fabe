"""The trainers ``lizard-mj train`` offers (Stable-Baselines3) and their settings.

PPO is the default: SAC's gradient step per environment step makes it several times slower
on 2 cores (docs/learning.md). The Gaussian exploration starts small (``log_std_init``, about
0.4 deg): the servos follow the rate of the target path, so target noise from one 0.5 ms
control step to the next costs torque (docs/results.md, the learning section, measures it).
"""

from __future__ import annotations

from pathlib import Path

from lizard_mj.errors import LizardInputError
from lizard_mj.learn import RL_EXTRA_HINT

#: Algorithm -> its keyword arguments in Stable-Baselines3 (networks: two layers of 64).
HYPERPARAMETERS = {
    "ppo": {
        "n_steps": 2048,
        "batch_size": 64,
        "n_epochs": 10,
        "learning_rate": 3e-4,
        "gamma": 0.98,
        "gae_lambda": 0.95,
        "clip_range": 0.1,
        "policy_kwargs": {"log_std_init": -5.0, "net_arch": {"pi": [64, 64], "vf": [64, 64]}},
    },
    "sac": {
        "learning_starts": 1200,
        "batch_size": 256,
        "learning_rate": 3e-4,
        "gamma": 0.98,
        "train_freq": 1,
        "gradient_steps": 1,
        "policy_kwargs": {"log_std_init": -5.0, "net_arch": [64, 64]},
    },
}
ALGOS = tuple(HYPERPARAMETERS)


def sb3():
    """The ``stable_baselines3`` module.

    Raises:
        LizardInputError: it is not installed.
    """
    try:
        import stable_baselines3
    except ImportError as exc:
        raise LizardInputError(f"Stable-Baselines3 is not installed: {RL_EXTRA_HINT}") from exc
    return stable_baselines3


def algo_class(algo: str):
    """The Stable-Baselines3 class of ``algo`` (``ppo``, ``sac``)."""
    if algo not in HYPERPARAMETERS:
        raise LizardInputError(f"unknown algorithm {algo!r}: choose from {', '.join(ALGOS)}")
    return getattr(sb3(), algo.upper())


def make(algo: str, env, seed: int):
    """A new model of ``algo`` on ``env`` (CPU, seeded), logging nowhere.

    Stable-Baselines3's own logger would make a folder ``SB3-<date>`` in the system's temporary
    directory on every ``learn``; the trainer keeps its own curve instead.
    """
    from stable_baselines3.common.logger import Logger

    model = algo_class(algo)(
        "MlpPolicy", env, seed=seed, device="cpu", verbose=0, **HYPERPARAMETERS[algo]
    )
    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def load(algo: str, path: Path):
    """A saved model of ``algo``.

    Raises:
        LizardInputError: the file is not one.
    """
    cls = algo_class(algo)
    try:
        return cls.load(path, device="cpu")
    except Exception as exc:  # a zip of something else, a truncated file
        raise LizardInputError(f"{path}: not a saved {algo.upper()} model ({exc})") from exc
