"""Control steps per second of the dm_control tasks: this checkout against a git revision.

Both versions run in one process, episodes interleaved (these machines are noisy): the other
revision's package is exported with ``git archive`` into a temporary folder and imported under
another name. Each round runs the same 200 random actions from the same seeded start in both;
prints the best rate of each and the ratio per round.

Usage: python experiments/env_speed_vs_revision.py REVISION [--rounds N] [--steps N]
"""

from __future__ import annotations

import argparse
import io
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def _export(rev: str, dest: Path) -> None:
    """The revision's ``lizard_mj`` as package ``lizard_rev`` and its ``mjcf/`` under ``dest``."""
    blob = subprocess.run(
        ["git", "-C", str(ROOT), "archive", rev, "lizard_mj", "mjcf"],
        check=True,
        capture_output=True,
    ).stdout
    with tarfile.open(fileobj=io.BytesIO(blob)) as tar:
        tar.extractall(dest, filter="data")
    (dest / "lizard_mj").rename(dest / "lizard_rev")
    for path in (dest / "lizard_rev").rglob("*.py"):
        path.write_text(path.read_text().replace("lizard_mj", "lizard_rev"))


def _episodes(envs, task: str, steps: int):
    e = envs.load(task, task_kwargs={"random": 0})
    spec = e.action_spec()
    acts = np.random.default_rng(0).uniform(spec.minimum, spec.maximum, (steps, *spec.shape))

    def episode() -> float:
        e.task.random.seed(0)
        e.reset()
        t = time.perf_counter()
        for a in acts:
            e.step(a)
        return steps / (time.perf_counter() - t)

    return episode


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("revision", help="git revision to compare with (e.g. a commit hash)")
    ap.add_argument("--rounds", type=int, default=8, help="interleaved rounds (default 8)")
    ap.add_argument("--steps", type=int, default=200, help="control steps per episode")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        _export(args.revision, Path(tmp))
        # Both versions read the checkout's models (the other revision's paths may differ).
        os.environ["LIZARD_MJ_MJCF"] = str(Path(tmp) / "mjcf")
        sys.path.insert(0, tmp)
        import lizard_rev.envs as rev_envs

        from lizard_mj import envs as our_envs

        for task in our_envs.TASKS:
            theirs, ours = (
                _episodes(rev_envs, task, args.steps),
                _episodes(our_envs, task, args.steps),
            )
            theirs(), ours()  # warm up
            best_t = best_o = 0.0
            ratios = []
            for _ in range(args.rounds):
                t, o = theirs(), ours()
                best_t, best_o = max(best_t, t), max(best_o, o)
                ratios.append(o / t)
            print(
                f"{task}: {args.revision} {best_t:.0f} control steps/s, this checkout "
                f"{best_o:.0f} ({best_o / best_t:.2f}x, best of {args.rounds}); per round "
                + " ".join(f"{r:.2f}" for r in ratios)
            )


if __name__ == "__main__":
    main()
