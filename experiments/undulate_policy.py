"""Run the dm_control ``undulate`` task with the optimised sine gait as the policy.

The legs follow the ``optimum`` preset (CMA-ES optimum of Eq 21 at 4 m/s); the policy sets the
waist and tail to that gait's own sines, a_i sin(2 pi t / T + b_i). For comparison it runs the
same legs with a straight body (waist = tail = 0) and with the authors' body motion. Prints
the episode return, the mean speed and the mean squared torque Σ τ² (the integrand of Eq 21,
N² m²) after the first stride, beside the gait model's Eq 21 cost of the same gait
(``lizard-mj reproduce`` puts the same table in its report).

Usage: python experiments/undulate_policy.py [--seed N]
"""

from __future__ import annotations

import argparse

from lizard_mj.biomech import gait
from lizard_mj.biomech.parallel import EvalSpec, evaluate_point
from lizard_mj.envs.policies import undulation_table


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--seed", type=int, default=0, help="task seed (initial joint jitter)")
    args = ap.parse_args()
    model_cost = evaluate_point(EvalSpec().build(), gait.preset("optimum").vector())["cost_eq21"]
    print(
        f"undulate task, legs of the 'optimum' preset, seed {args.seed} "
        f"(gait model's Eq 21 cost of that gait: {model_cost:.4g} N^2 m^2)"
    )
    print(f"{'policy (waist, tail)':32s} {'return':>8s} {'speed m/s':>10s} {'mean Σ τ² N²m²':>15s}")
    for name, r in undulation_table(args.seed)["rows"].items():
        print(f"{name:32s} {r['return']:8.1f} {r['speed_m_s']:10.3f} {r['mean_sq_torque']:15.4g}")


if __name__ == "__main__":
    main()
