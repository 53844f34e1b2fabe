"""A trained policy's folder: load it, run its episodes, measure them as the reference policies.

A policy folder (written by :func:`lizard_mj.learn.trainer.train`) holds ``policy.zip`` (the
Stable-Baselines3 model), ``obs_normalizer.npz`` (the running mean and variance its inputs
were scaled by) and ``train.json`` (settings and versions; written last, so a folder without
it is no policy). :func:`episode` measures as :func:`lizard_mj.envs.policies.episode` does.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lizard_mj import paper
from lizard_mj.errors import LizardInputError
from lizard_mj.jsonfile import read_json
from lizard_mj.outputs import check_settled

POLICY_FILE = "policy.zip"
NORMALIZER_FILE = "obs_normalizer.npz"
RECORD_FILE = "train.json"
KIND = "lizard-mj policy"


@dataclass(frozen=True)
class Normalizer:
    """Observation scaling: clip((obs - mean) / sqrt(var + eps), -clip, clip)."""

    mean: np.ndarray
    var: np.ndarray
    clip: float
    eps: float

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """The scaled float32 observation."""
        z = (np.asarray(obs, np.float64) - self.mean) / np.sqrt(self.var + self.eps)
        return np.clip(z, -self.clip, self.clip).astype(np.float32)

    def save(self, path: Path) -> None:
        """Write the four arrays to ``path`` (``.npz``)."""
        np.savez(path, mean=self.mean, var=self.var, clip=self.clip, eps=self.eps)

    @classmethod
    def load(cls, path: Path) -> Normalizer:
        """Read :meth:`save`'s file."""
        with np.load(path) as z:
            return cls(z["mean"], z["var"], float(z["clip"]), float(z["eps"]))


def deterministic_act(model, normalizer: Normalizer, obs: np.ndarray) -> np.ndarray:
    """``model``'s mean action (rad) for a flat observation scaled by ``normalizer``."""
    a, _ = model.predict(normalizer(obs), deterministic=True)
    return np.asarray(a, dtype=np.float64)


@dataclass
class Policy:
    """A loaded policy folder: ``act(obs)`` gives the deterministic action (rad)."""

    folder: Path
    record: dict
    model: object
    normalizer: Normalizer

    @property
    def task(self) -> str:
        """The task it was trained on."""
        return self.record["settings"]["task"]

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The policy's mean action for a flat observation."""
        return deterministic_act(self.model, self.normalizer, obs)


def load(folder: Path) -> Policy:
    """Load a policy folder.

    Raises:
        LizardInputError: the folder is missing, mid-commit, or not a policy folder.
    """
    from lizard_mj.learn import algorithms

    folder = Path(folder)
    if not folder.is_dir():
        raise LizardInputError(f"--policy {folder}: no such folder")
    check_settled(folder, f"--policy {folder}")
    rec_path = folder / RECORD_FILE
    missing = [n for n in (RECORD_FILE, POLICY_FILE, NORMALIZER_FILE) if not (folder / n).is_file()]
    if missing:
        raise LizardInputError(
            f"--policy {folder} is not a policy folder (no {', '.join(missing)}): give the "
            "--out folder of `lizard-mj train`"
        )
    rec = read_json(rec_path, f"--policy {folder}/{RECORD_FILE}")
    if not (isinstance(rec, dict) and rec.get("kind") == KIND and "settings" in rec):
        raise LizardInputError(f"--policy {folder}: {RECORD_FILE} is not a policy record")
    model = algorithms.load(rec["settings"]["algo"], folder / POLICY_FILE)
    try:
        norm = Normalizer.load(folder / NORMALIZER_FILE)
    except (OSError, KeyError, ValueError) as exc:
        raise LizardInputError(f"--policy {folder}: unreadable {NORMALIZER_FILE}: {exc}") from exc
    return Policy(folder, rec, model, norm)


#: The reference policies of ``undulate`` (JSON key -> what a table calls it).
REFERENCES = {
    "optimum_sines": "the optimum's own sines",
    "straight_body": "straight body (0, 0)",
    "authors_sines": "the authors' body sines",
}


def reference_acts() -> dict[str, Callable[[np.ndarray, float], np.ndarray]]:
    """:data:`REFERENCES` as ``act(obs, t)`` (:mod:`lizard_mj.envs.policies`' sines).

    The ``optimum`` legs' own waist and tail sines, a straight body, the authors' body sines.
    """
    from lizard_mj.biomech.gait import GaitParams, preset
    from lizard_mj.envs.policies import sine_policy

    opt, authors = preset("optimum"), preset("authors")
    straight = GaitParams.from_mapping(
        {**opt.as_dict(), "waist_amplitude": 0.0, "tail_amplitude": 0.0}
    )
    acts = {}
    for key, p in zip(REFERENCES, (opt, straight, authors), strict=True):
        sines = sine_policy(p)
        acts[key] = lambda obs, t, sines=sines: sines(t)
    return acts


def episode(
    act: Callable[[np.ndarray, float], np.ndarray],
    task: str = "undulate",
    seed: int = 0,
    record: bool = False,
) -> dict:
    """One episode of the Gymnasium ``task`` under ``act(obs, t)`` (targets, rad).

    Returns:
        ``return``, ``steps``, ``terminated``, and after the first stride: ``speed_m_s`` (mean
        forward centre-of-mass speed) and ``mean_sq_torque`` (mean Σ τ² over q4..q33, N² m²);
        ``median_sq_torque`` (the typical step's Σ τ²); ``first_stride_sq_torque``: the mean
        Σ τ² of the first stride (the start transient).
        With ``record``: ``series`` with ``t`` (s), ``waist``, ``tail`` (rad), ``qpos`` and
        ``stance`` at each control step's end.
    """
    from lizard_mj.envs.gym_face import make_env

    env = make_env(task)
    try:
        obs, _ = env.reset(seed=seed)
        physics = env.unwrapped._env.physics
        dt = env.unwrapped.dt
        ret, speeds, sq, done, terminated = 0.0, [], [], False, False
        series: dict[str, list] = {k: [] for k in ("t", "waist", "tail", "qpos", "stance")}
        while not done:
            obs, r, terminated, truncated, _ = env.step(act(obs, physics.data.time + dt))
            done = terminated or truncated
            ret += float(r)
            speeds.append(physics.forward_speed())
            sq.append(physics.squared_torque())
            if record:
                series["t"].append(float(physics.data.time))
                series["waist"].append(float(physics.named.data.qpos["waist"][0]))
                series["tail"].append(float(physics.named.data.qpos["tail"][0]))
                series["qpos"].append(physics.data.qpos.copy())
                series["stance"].append(physics.stance())
    finally:
        env.close()
    skip = min(int(paper.GAIT_PERIOD / dt), len(sq) - 1)
    out = {
        "return": ret,
        "steps": len(sq),
        "terminated": bool(terminated),
        "speed_m_s": float(np.mean(speeds[skip:])),
        "mean_sq_torque": float(np.mean(sq[skip:])),
        "median_sq_torque": float(np.median(sq[skip:])),
        "first_stride_sq_torque": float(np.mean(sq[:skip])),
    }
    if record:
        out["series"] = {k: np.asarray(v) for k, v in series.items()}
        out["skip"] = skip
    return out
