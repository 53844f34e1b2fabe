"""How much the biomechanical model's results depend on our modelling choices.

Runs the authors' preset (``lizard-mj gait --preset authors``) once per setting and prints a
markdown table: the baseline, then one change each in the servo bandwidth, the stance
constraint's time constant, the integrator, the time step, the yaw hold, the stance contact
and the morphology.
The kinematic quantities (stride, speed) should not move; the cost tells how much of Eq 21
is set by our choices rather than by the gait.

Usage: python experiments/gait_sensitivity.py [--out FILE.json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from lizard_mj.biomech import gait, model, sim, study

SETTINGS = [
    ("baseline (weld stance, 1500 rad/s, tc 2e-5 s, discrete, dt 1e-5 s)", {}, {}),
    ("servo bandwidth 1000 rad/s", {"servo_bandwidth": 1000.0}, {}),
    ("servo bandwidth 2250 rad/s", {"servo_bandwidth": 2250.0}, {}),
    ("stance time constant 4e-5 s", {"stance_timeconst": 4e-5}, {}),
    ("stance time constant 1e-5 s (dt 5e-6 s)", {"stance_timeconst": 1e-5, "timestep": 5e-6}, {}),
    ("integrator implicit", {"integrator": "implicit"}, {}),
    ("time step 5e-6 s", {"timestep": 5e-6}, {}),
    ("yaw free in flight (no external moment)", {}, {"yaw_hold": "stance"}),
    ("connect stance (the toe alone pinned)", {}, {"stance": "connect"}),
    ("connect stance, GRM on the pelvis", {"grm_at": "pelvis"}, {"stance": "connect"}),
    ("morphology authors-code", {"morph": model.morphology("authors-code")}, {}),
]
KEYS = (
    ("cost_eq21", "cost Eq 21 (N² m²)", "{:.4f}"),
    ("stride_length_mm", "stride (mm)", "{:.1f}"),
    ("speed_m_s", "speed (m/s)", "{:.2f}"),
    ("grf_peak_N", "peak toe force (N)", "{:.0f}"),
    ("grm_peak_Nm", "GRM peak (N m)", "{:.2f}"),
    ("grm_head_peak_flight_Nm", "head servo peak in flight (N m)", "{:.2f}"),
    ("toe_slip_mm_max", "slip (mm)", "{:.4f}"),
    ("tracking_rms_deg", "tracking rms (°)", "{:.2f}"),
    ("flight_com_velocity_max_rel_change", "flight Δv/v", "{:.1e}"),
)


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--out", type=Path, default=None, help="also write the rows as JSON")
    p.add_argument(
        "--doc",
        type=Path,
        default=None,
        help="also write the table as markdown (docs/sensitivity/gait.md)",
    )
    args = p.parse_args()
    params = gait.preset("authors")
    rows = []
    lines = [
        "| setting | " + " | ".join(label for _, label, _ in KEYS) + " |",
        "|---|" + "---|" * len(KEYS),
    ]
    print("\n".join(lines))
    for label, sim_kw, cfg_kw in SETTINGS:
        s = sim.GaitSim(cfg=gait.GaitConfig(**cfg_kw), **sim_kw)
        met = study.measure(s, s.run(params))
        rows.append({"setting": label, **{k: met[k] for k, _, _ in KEYS}})
        cells = [fmt.format(met[k]) for k, _, fmt in KEYS]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
        print(lines[-1], flush=True)
    if args.out:
        args.out.write_text(json.dumps(rows, indent=2))
    if args.doc:
        from lizard_mj.records import versions

        args.doc.parent.mkdir(parents=True, exist_ok=True)
        head = [
            "# Sensitivity of the 33-DOF model (the authors' preset)",
            "",
            "Written by `python experiments/gait_sensitivity.py --doc "
            f"{args.doc}`; " + ", ".join(f"{k} {v}" for k, v in versions().items()) + ".",
            "",
        ]
        args.doc.write_text("\n".join([*head, *lines, ""]))


if __name__ == "__main__":
    main()
