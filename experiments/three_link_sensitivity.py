"""How robust is the three-link optimum? Re-optimise variant (a) under changed assumptions.

Cases: the paper's settings (the GRM bound at its minimum reachable value, section 2C); no
GRF; ten times the GRF; the other foot first; the pelvis amplitude at both ends of Kubo et
al.'s range (11.7 and 25.8 deg); the GRM bounded by the unbent body's peak instead; and
MuJoCo's Euler integrator. Writes
OUT/sensitivity.json and OUT/sensitivity.md and prints the table.

Usage: python experiments/three_link_sensitivity.py [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace
from pathlib import Path

from tqdm import tqdm

from lizard_mj.three_link.model import VARIANTS
from lizard_mj.three_link.sim import TheoryConfig
from lizard_mj.three_link.study import run_theory

p = argparse.ArgumentParser(
    description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
)
p.add_argument("--out", type=Path, default=Path("results/sensitivity"), help="output folder")
p.add_argument(
    "--doc",
    type=Path,
    default=None,
    help="also write the table as markdown (docs/sensitivity/three_link.md)",
)
args = p.parse_args()
args.out.mkdir(parents=True, exist_ok=True)

base = TheoryConfig()
cases = {
    "paper settings (GRM at its minimum)": (base, "min", "RK4"),
    "no GRF": (replace(base, fx_peak=0.0, fy_peak=0.0), "min", "RK4"),
    "GRF x10": (replace(base, fx_peak=0.3, fy_peak=0.2), "min", "RK4"),
    "right foot first": (replace(base, first_stance="right"), "min", "RK4"),
    "pelvis 11.7 deg": (replace(base, pelvis_amplitude=math.radians(11.7)), "min", "RK4"),
    "pelvis 25.8 deg": (replace(base, pelvis_amplitude=math.radians(25.8)), "min", "RK4"),
    "GRM bounded by the unbent body's peak": (base, "rigid", "RK4"),
    "Euler integrator": (base, "min", "Euler"),
}
rows = []
for name, (cfg, grm, integ) in tqdm(cases.items(), desc="cases"):
    r = run_theory("a", VARIANTS["a"], cfg, grm_max=grm, integrator=integ, check_integrators=False)
    rows.append(
        {
            "case": name,
            **{
                k: r.get(k)
                for k in (
                    "waist_amplitude_deg",
                    "waist_phase_rad",
                    "tail_amplitude_deg",
                    "tail_phase_rad",
                    "cost",
                    "cost_ratio_vs_rigid",
                    "grm_peak_Nm",
                    "grm_peak_rigid_Nm",
                    "s_shape",
                    "phase_error_waist_T",
                    "phase_error_tail_T",
                    "relative_phase_error_T",
                    "converged",
                )
            },
        }
    )
fmt = (
    "| {case} | {waist_amplitude_deg:.1f} | {waist_phase_rad:+.3f} | {tail_amplitude_deg:.1f} | "
    "{tail_phase_rad:+.3f} | {cost_ratio_vs_rigid:.1e} | {grm_peak_Nm:.4f} | "
    "{grm_peak_rigid_Nm:.4f} | {s_shape} | {phase_error_waist_T:.3f} | "
    "{phase_error_tail_T:.3f} | {relative_phase_error_T:.3f} |"
)
table = "\n".join(
    [
        "| case | waist amp (deg) | waist phase (rad) | tail amp (deg) | tail phase (rad) | "
        "cost / unbent | GRM peak (N m) | unbent GRM peak (N m) | S-shape | waist err (T) | "
        "tail err (T) | tail-waist err (T) |",
        "|" + "---|" * 13,
        *(fmt.format(**r) for r in rows),
    ]
)
(args.out / "sensitivity.json").write_text(json.dumps(rows, indent=2))
(args.out / "sensitivity.md").write_text(table + "\n")
print(table)
if args.doc:
    from lizard_mj.records import versions

    args.doc.parent.mkdir(parents=True, exist_ok=True)
    args.doc.write_text(
        "# Sensitivity of the three-link optimum (variant a)\n\n"
        f"Written by `python experiments/three_link_sensitivity.py --doc {args.doc}`; "
        + ", ".join(f"{k} {v}" for k, v in versions().items())
        + ". T is the period; "
        "amplitudes and phases of the re-optimised waist and tail, cost relative to the unbent "
        "body's, phase errors against the real lizard of Fig 6.\n\n" + table + "\n"
    )
