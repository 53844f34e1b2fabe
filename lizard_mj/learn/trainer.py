"""``lizard-mj train``: a Stable-Baselines3 policy on a lizard task, with its learning curve.

The trainer steps one Gymnasium environment (:mod:`lizard_mj.envs.gym_face`) whose
observations are scaled by a running mean and variance (Stable-Baselines3's
``VecNormalize``, rewards unscaled). Every ``eval_every`` environment steps, and before the
first and after the last, the deterministic policy runs one evaluation episode (seed
``eval_seed``), measured as the reference policies are: return, speed and mean Σ τ² after the
first stride. The folder gets ``policy.zip``, ``obs_normalizer.npz``,
``learning_curve.csv``, ``learning_curve.png`` and, last, ``train.json`` (settings,
hyperparameters, versions, the final evaluation and, on ``undulate``, the reference policies
of the same seed).
"""

from __future__ import annotations

import csv
import io
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

from lizard_mj.errors import LizardInputError
from lizard_mj.learn import algorithms
from lizard_mj.learn.policy import (
    KIND,
    NORMALIZER_FILE,
    POLICY_FILE,
    RECORD_FILE,
    Normalizer,
    deterministic_act,
    reference_acts,
)
from lizard_mj.learn.policy import episode as run_episode
from lizard_mj.outputs import OutputSet
from lizard_mj.records import command_line, versions

CURVE_FILE = "learning_curve.csv"
CURVE_PLOT = "learning_curve.png"
CURVE_COLUMNS = ("steps", "wall_s", "return", "speed_m_s", "mean_sq_torque", "episode_steps")
TASKS = ("undulate", "run")


@dataclass(frozen=True)
class TrainSettings:
    """What a training run is made with.

    Attributes:
        task: ``undulate`` or ``run``.
        algo: ``ppo`` or ``sac`` (:data:`~lizard_mj.learn.algorithms.HYPERPARAMETERS`).
        steps: Environment steps of 0.5 ms (600 an episode).
        seed: Seed of the trainer, the networks and the training episodes.
        eval_every: Environment steps between evaluation episodes.
        eval_seed: Seed of every evaluation episode (its initial joint jitter).
        threads: PyTorch threads.
    """

    task: str = "undulate"
    algo: str = "ppo"
    steps: int = 250_000
    seed: int = 0
    eval_every: int = 12_500
    eval_seed: int = 1000
    threads: int = 1

    def validate(self) -> TrainSettings:
        """Check the settings (one clear line each)."""
        if self.task not in TASKS:
            raise LizardInputError(f"unknown task {self.task!r}: choose from {', '.join(TASKS)}")
        if self.algo not in algorithms.ALGOS:
            raise LizardInputError(
                f"unknown algorithm {self.algo!r}: choose from {', '.join(algorithms.ALGOS)}"
            )
        for name in ("steps", "eval_every", "threads"):
            v = getattr(self, name)
            if not (isinstance(v, int) and not isinstance(v, bool) and v >= 1):
                raise LizardInputError(f"{name} must be an integer >= 1, got {v!r}")
        for name in ("seed", "eval_seed"):
            v = getattr(self, name)
            if not (isinstance(v, int) and not isinstance(v, bool) and 0 <= v < 2**31):
                raise LizardInputError(f"{name} must be an integer in [0, 2^31), got {v!r}")
        return self


def reference_rows(seed: int) -> dict[str, dict]:
    """The ``undulate`` reference policies (:data:`~lizard_mj.learn.policy.REFERENCES`)."""
    return {k: run_episode(act, "undulate", seed) for k, act in reference_acts().items()}


def _normalizer(venv) -> Normalizer:
    rms = venv.obs_rms
    return Normalizer(rms.mean.copy(), rms.var.copy(), float(venv.clip_obs), float(venv.epsilon))


def _evaluate(model, venv, settings: TrainSettings) -> dict:
    norm = _normalizer(venv)
    act = lambda obs, t: deterministic_act(model, norm, obs)  # noqa: E731
    return run_episode(act, settings.task, settings.eval_seed)


def make_venv(task: str):
    """The trainer's environment: one Gymnasium ``task`` in a Monitor, observations scaled."""
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from lizard_mj.envs.gym_face import make_env

    return VecNormalize(
        DummyVecEnv([lambda: Monitor(make_env(task))]), norm_obs=True, norm_reward=False
    )


def _curve_csv(rows: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CURVE_COLUMNS)
    for r in rows:
        w.writerow(
            [r["steps"], f"{r['wall_s']:.3f}"]
            + [f"{r[k]:.6g}" for k in CURVE_COLUMNS[2:5]]
            + [r["episode_steps"]]
        )
    return buf.getvalue()


def plot_curves(curves: dict[str, list[dict]], references: dict, path: Path, title: str) -> None:
    """Return and mean Σ τ² against environment steps, one line a run, the references grey."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, key, label in (
        (axes[0], "return", "evaluation return (600 steps, max 600)"),
        (axes[1], "mean_sq_torque", "mean Σ τ² after the first stride (N² m²)"),
    ):
        for name, rows in curves.items():
            ax.plot([r["steps"] for r in rows], [r[key] for r in rows], marker=".", label=name)
        for (name, r), style in zip(references.items(), (":", "--", "-."), strict=False):
            if key in r:
                ax.axhline(r[key], color="grey", linestyle=style, label=name.replace("_", " "))
        ax.set_xlabel("environment steps (0.5 ms each)")
        ax.set_ylabel(label)
    axes[1].set_yscale("log")
    axes[0].legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def train(
    settings: TrainSettings,
    out: Path,
    progress: bool = True,
    on_eval: Callable[[dict], None] | None = None,
) -> dict:
    """Train a policy into the folder ``out`` (made if missing); returns ``train.json``'s record.

    ``on_eval`` gets each learning-curve row as it is measured.

    Raises:
        LizardInputError: bad settings, or the ``rl`` extra missing.
    """
    settings.validate()
    sb3 = algorithms.sb3()
    import torch
    from stable_baselines3.common.callbacks import BaseCallback
    from tqdm import tqdm

    torch.set_num_threads(settings.threads)
    venv = make_venv(settings.task)
    venv.seed(settings.seed)
    model = algorithms.make(settings.algo, venv, settings.seed)
    start = time.perf_counter()
    clock = {"eval_s": 0.0}
    curve: list[dict] = []

    def evaluate_now(steps: int) -> None:
        t0 = time.perf_counter()
        ev = _evaluate(model, venv, settings)
        clock["eval_s"] += time.perf_counter() - t0
        curve.append(
            {
                **ev,
                "steps": steps,
                "wall_s": time.perf_counter() - start,
                "episode_steps": ev["steps"],
            }
        )
        if on_eval is not None:
            on_eval(curve[-1])

    class Progress(BaseCallback):
        def __init__(self, bar) -> None:
            super().__init__()
            self.bar, self.next_eval = bar, settings.eval_every

        def _on_step(self) -> bool:
            self.bar.update(1)
            if self.num_timesteps >= self.next_eval and self.num_timesteps < settings.steps:
                evaluate_now(self.num_timesteps)
                self.bar.set_postfix(ret=f"{curve[-1]['return']:.0f}")
                self.next_eval += settings.eval_every
            return True

    evaluate_now(0)
    with tqdm(
        total=settings.steps, desc=f"train {settings.algo}", unit="step", disable=not progress
    ) as bar:
        model.learn(settings.steps, callback=Progress(bar))
    evaluate_now(settings.steps)
    wall = time.perf_counter() - start
    refs = reference_rows(settings.eval_seed) if settings.task == "undulate" else {}
    final = curve[-1]
    rec = {
        "kind": KIND,
        "settings": asdict(settings),
        "hyperparameters": algorithms.HYPERPARAMETERS[settings.algo],
        "evaluation": {
            k: final[k] for k in ("return", "speed_m_s", "mean_sq_torque", "steps", "terminated")
        },
        "references": refs,
        "wall_s": wall,
        "evaluation_wall_s": clock["eval_s"],
        "train_steps_per_s": settings.steps / max(wall - clock["eval_s"], 1e-9),
        "versions": {**versions(), **_rl_versions(sb3, torch)},
        "command": command_line(),
    }
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with OutputSet(out) as files:
        model.save(files.path(POLICY_FILE))
        _normalizer(venv).save(files.path(NORMALIZER_FILE))
        files.write_text(CURVE_FILE, _curve_csv(curve))
        plot_curves(
            {f"{settings.algo} seed {settings.seed}": curve},
            refs,
            files.path(CURVE_PLOT),
            f"{settings.task}: deterministic evaluation (seed {settings.eval_seed})",
        )
        files.write_json(RECORD_FILE, rec)
        files.commit(last=[RECORD_FILE])
    venv.close()
    return rec


def _rl_versions(sb3, torch) -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {"stable-baselines3": sb3.__version__, "torch": torch.__version__}
    for pkg in ("gymnasium", "shimmy"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            pass
    return out


def read_curve(path: Path) -> list[dict]:
    """A ``learning_curve.csv`` as rows of numbers."""
    with open(path, newline="") as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]
