"""Run the dm_control ``undulate`` task with the optimised sine gait as the policy.

The legs follow the ``optimum`` preset (CMA-ES optimum of Eq 21 at 4 m/s); the policy sets the
waist and tail to that gait's own sines, a_i sin(2 pi t / T + b_i). For comparison it runs the
same legs with a straight body (waist = tail = 0) and with the authors' body motion. Prints
the episode return, the mean speed and the mean squared torque Σ τ² (the integrand of Eq 21,
N² m²) after the first stride, beside the gait model's Eq 21 cost of the same gait.

Usage: python experiments/undulate_policy.py [--seed N]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from lizard_mj import envs
from lizard_mj.biomech import gait
from lizard_mj.biomech.parallel import EvalSpec, evaluate_point


def sine_policy(p: gait.GaitParams, period: float = 0.03):
    w = 2 * math.pi / period

    def act(t: float) -> np.ndarray:
        return np.array([p.waist_amplitude * math.sin(w * t + p.waist_phase),
                         p.tail_amplitude * math.sin(w * t + p.tail_phase)])  # fmt: skip

    return act


def episode(policy, seed: int) -> dict:
    env = envs.load("undulate", task_kwargs={"random": seed})
    ts = env.reset()
    ret, speeds, sq = 0.0, [], []
    dt = env.control_timestep()
    while not ts.last():
        ts = env.step(policy(env.physics.data.time + dt))  # the target at the step's end
        ret += ts.reward
        speeds.append(env.physics.forward_speed())
        sq.append(env.physics.squared_torque())
    skip = int(0.03 / dt)  # the first stride is the start transient
    return {"return": ret, "steps": len(sq), "speed_m_s": float(np.mean(speeds[skip:])),
            "mean_sq_torque": float(np.mean(sq[skip:]))}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=0, help="task seed (initial joint jitter)")
    args = ap.parse_args()
    opt = gait.preset("optimum")
    authors = gait.preset("authors")
    straight = gait.GaitParams.from_mapping({**opt.as_dict(), "waist_amplitude": 0.0,
                                             "tail_amplitude": 0.0})  # fmt: skip
    model_cost = evaluate_point(EvalSpec().build(), opt.vector())["cost_eq21"]
    print(f"undulate task, legs of the 'optimum' preset, seed {args.seed} "
          f"(gait model's Eq 21 cost of that gait: {model_cost:.4g} N^2 m^2)")
    print(f"{'policy (waist, tail)':32s} {'return':>8s} {'speed m/s':>10s} {'mean Σ τ² N²m²':>15s}")
    for name, p in (("optimised sines (the preset's)", opt), ("straight body (0, 0)", straight),
                    ("the authors' body sines", authors)):  # fmt: skip
        r = episode(sine_policy(p), args.seed)
        print(f"{name:32s} {r['return']:8.1f} {r['speed_m_s']:10.3f} {r['mean_sq_torque']:15.4g}")


if __name__ == "__main__":
    main()
