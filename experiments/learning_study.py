"""Does learning find the undulation? Seeds of `lizard-mj train` on `undulate` (`make learn`).

Trains one policy a seed into OUT/seed-K (a finished one with the same settings is kept),
measures each and the three reference policies on the same episodes, fits the learned waist
and tail motion as sines beside the CMA-ES optimum's and the three-link model's, and writes
OUT/learning.json, OUT/learning_curves.png and, with --docs, the learning section of
DOCS/results.md.

Usage: python experiments/learning_study.py --out results/learn [--docs docs] [--steps N]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lizard_mj.errors import LizardInputError
from lizard_mj.learn.study import run_study
from lizard_mj.learn.trainer import TrainSettings


def main() -> int:
    d = TrainSettings()
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--docs", type=Path, help="docs folder whose results.md gets the section")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="training seeds")
    p.add_argument("--steps", type=int, default=d.steps, help="environment steps a seed")
    p.add_argument("--algo", choices=("ppo", "sac"), default=d.algo, help="algorithm")
    p.add_argument("--episodes", type=int, default=3, help="evaluation episodes a policy")
    p.add_argument("--theory", type=Path, help="a theory.json of variant a (else run here)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    args = p.parse_args()
    try:
        res = run_study(
            args.out,
            args.docs,
            tuple(args.seeds),
            TrainSettings(steps=args.steps, algo=args.algo),
            args.episodes,
            args.theory,
            progress=not args.quiet,
        )
    except LizardInputError as exc:
        print(f"learning_study: error: {exc}", file=sys.stderr)
        return 2
    v = res["verdict"]
    print(
        "torque saving share a seed: "
        + ", ".join(f"{100 * s:.0f} %" for s in v["torque_share"])
        + f"; S-shaped: {v['s_shaped']}"
    )
    also = f" and {args.docs / 'results.md'}" if args.docs else ""
    print(f"wrote {args.out / 'learning.json'}{also}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
