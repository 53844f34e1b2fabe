"""``lizard-mj train`` and ``lizard-mj evaluate``: learned waist and tail (or all servo) control."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lizard_mj.cli.argtypes import integer

HELP_TRAIN = """\
Train a policy on a lizard task with Stable-Baselines3 (the rl extra: pip install
'lizard-mj[rl]'). undulate: the legs follow the optimum preset's sine gait and the policy sets
the waist and tail targets (rad) each 0.5 ms control step; run: the policy sets all 30 servo
targets. Reward: forward speed near 4 m/s times exp(-sum tau^2 / 0.4 N^2 m^2), at most 1 a
step, 600 steps (0.3 s, 10 strides) an episode. Every --eval-every steps the deterministic
policy runs one evaluation episode (seed --eval-seed). Writes OUT/policy.zip,
OUT/obs_normalizer.npz, OUT/learning_curve.csv (steps, wall_s, return, speed_m_s,
mean_sq_torque, episode_steps), OUT/learning_curve.png and, last, OUT/train.json (settings,
hyperparameters, versions, final evaluation, the reference policies on undulate).

examples:
  lizard-mj train --task undulate --out results/ppo-0
  lizard-mj train --task undulate --out results/ppo-1 --seed 1 --steps 100000
  lizard-mj train --task run --algo sac --out results/run-sac --steps 20000"""

HELP_EVALUATE = """\
Run a trained policy (the --out folder of lizard-mj train) for --episodes episodes (seeds
--seed, --seed + 1, ...) and print each episode's return, mean forward speed (m/s) and mean
sum tau^2 (N^2 m^2) after the first stride, their mean and SD, and the learned waist and tail
motion fitted as sines A sin(2 pi t / T + b): amplitude (deg) and phase b (rad) against the
pelvis yaw sine 20 deg sin(2 pi t / T), and the share of the time the body is S-shaped (waist
and tail of one sign). On undulate the optimum preset's own sines are printed beside it.

examples:
  lizard-mj evaluate --policy results/ppo-0 --episodes 5
  lizard-mj evaluate --policy results/ppo-0 --episodes 3 --json results/ppo-0-eval.json"""


def add_parsers(sub) -> None:
    """Add ``train`` and ``evaluate`` to the ``lizard-mj`` subparsers."""
    from lizard_mj.learn.trainer import TASKS, TrainSettings

    d = TrainSettings()
    t = sub.add_parser(
        "train",
        help="train a policy on a lizard task (Stable-Baselines3, the rl extra)",
        description=HELP_TRAIN,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    t.add_argument("--task", choices=TASKS, default=d.task, help="task (default %(default)s)")
    t.add_argument("--out", type=Path, required=True, help="output folder")
    t.add_argument(
        "--algo", choices=("ppo", "sac"), default=d.algo, help="algorithm (default %(default)s)"
    )
    t.add_argument(
        "--steps",
        type=integer("--steps", 1),
        default=d.steps,
        help="environment steps of 0.5 ms, 600 an episode (default %(default)s)",
    )
    t.add_argument(
        "--seed",
        type=integer("--seed", 0, 2**31 - 1),
        default=d.seed,
        help="seed of the trainer and its episodes (default %(default)s)",
    )
    t.add_argument(
        "--eval-every",
        type=integer("--eval-every", 1),
        default=d.eval_every,
        help="environment steps between evaluation episodes (default %(default)s)",
    )
    t.add_argument(
        "--eval-seed",
        type=integer("--eval-seed", 0, 2**31 - 1),
        default=d.eval_seed,
        help="seed of every evaluation episode (default %(default)s)",
    )
    t.add_argument(
        "--threads",
        type=integer("--threads", 1, 64),
        default=d.threads,
        help="PyTorch threads (default %(default)s)",
    )
    t.add_argument("--quiet", action="store_true", help="no progress bar")

    e = sub.add_parser(
        "evaluate",
        help="run a trained policy: return, speed, sum tau^2, the learned motion as sines",
        description=HELP_EVALUATE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    e.add_argument("--policy", type=Path, required=True, help="policy folder (train's --out)")
    e.add_argument(
        "--episodes",
        type=integer("--episodes", 1, 1000),
        default=3,
        help="episodes (default %(default)s)",
    )
    e.add_argument(
        "--seed",
        type=integer("--seed", 0, 2**31 - 1000),
        default=0,
        help="seed of the first episode (default %(default)s)",
    )
    e.add_argument("--json", type=Path, help="also write the numbers to this JSON file")


def cmd_train(args) -> int:
    """Run ``lizard-mj train``."""
    from lizard_mj.learn.trainer import TrainSettings, train

    settings = TrainSettings(
        task=args.task,
        algo=args.algo,
        steps=args.steps,
        seed=args.seed,
        eval_every=args.eval_every,
        eval_seed=args.eval_seed,
        threads=args.threads,
    )
    rec = train(settings, args.out, progress=not args.quiet)
    ev = rec["evaluation"]
    print(
        f"wrote {args.out}: {args.algo} on {args.task}, {args.steps} steps in "
        f"{rec['wall_s']:.0f} s ({rec['train_steps_per_s']:.0f} steps/s); evaluation return "
        f"{ev['return']:.1f}, speed {ev['speed_m_s']:.3f} m/s, mean Σ τ² "
        f"{ev['mean_sq_torque']:.4g} N² m²"
    )
    for name, r in rec["references"].items():
        print(f"  reference {name.replace('_', ' ')}: return {r['return']:.1f}")
    return 0


def cmd_evaluate(args) -> int:
    """Run ``lizard-mj evaluate``."""
    from lizard_mj.learn.study import evaluate_policy
    from lizard_mj.outputs import write_atomic
    from lizard_mj.records import to_json

    res = evaluate_policy(args.policy, args.episodes, args.seed)
    print(f"policy {args.policy} ({res['algo']} on {res['task']}), {args.episodes} episode(s)")
    print(f"{'seed':>6s} {'return':>8s} {'speed m/s':>10s} {'mean Σ τ² N²m²':>15s} {'steps':>6s}")
    for r in res["episodes"]:
        end = " (failed)" if r["terminated"] else ""
        print(
            f"{r['seed']:6d} {r['return']:8.1f} {r['speed_m_s']:10.3f} "
            f"{r['mean_sq_torque']:15.4g} {r['steps']:6d}{end}"
        )
    s = res["summary"]
    print(
        f"{'mean':>6s} {s['return_mean']:8.1f} {s['speed_m_s_mean']:10.3f} "
        f"{s['mean_sq_torque_mean']:15.4g}\n{'SD':>6s} {s['return_sd']:8.1f} "
        f"{s['speed_m_s_sd']:10.3f} {s['mean_sq_torque_sd']:15.4g}"
    )
    for label, m in (("learned", res["motion"]), ("optimum sines", res.get("optimum_motion"))):
        if m is None:
            continue
        print(
            f"{label:>14s}: waist {m['waist_amplitude_deg']:.1f} deg at "
            f"{m['waist_phase_rad']:+.3f} "
            f"rad, tail {m['tail_amplitude_deg']:.1f} deg at {m['tail_phase_rad']:+.3f} rad "
            f"(against the pelvis sine); S-shaped {100 * m['s_shape_fraction']:.0f} % of the time: "
            f"{'an S' if m['s_shape_fraction'] > 0.5 else 'not an S'}"
        )
    if args.json is not None:
        write_atomic(args.json, to_json(res))
        print(f"wrote {args.json}", file=sys.stderr)
    return 0


COMMANDS = {"train": cmd_train, "evaluate": cmd_evaluate}
