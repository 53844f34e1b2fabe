"""Still pictures of the biomechanical lizard running the authors' gait (offscreen, EGL).

Three moments of the measured stride (left stance, flight, right stance) seen from the
scene's ``tracking``, ``top`` and ``side`` cameras, one row each; a stance toe's anchor is the
red dot. Writes docs/figures/gait_views.png by default.

Usage: python experiments/gait_snapshots.py [--out FILE.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import mediapy
import mujoco
import numpy as np

import lizard_mj  # noqa: F401  (headless MUJOCO_GL=egl before MuJoCo loads)
from lizard_mj.biomech import gait, sim, study

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "figures" / "gait_views.png")
    args = p.parse_args()
    s = sim.GaitSim()
    run = s.run(gait.preset("authors"), inverse=False)
    m, d = s.model, mujoco.MjData(s.model)
    anchor_sites = [
        [m.site(f"hind_{side}_anchor{x}").id for x in ("", "_lateral")] for side in sim.SIDES
    ]
    w = run.window
    st = run.stance[w]

    # Middle of the longest run of each phase in the measured period.
    def middle(mask: np.ndarray) -> int:
        a, b = max(study._segments(mask), key=lambda ab: ab[1] - ab[0])
        return (a + b) // 2

    picks = [middle(st[:, 0]), middle(~st.any(axis=1)), middle(st[:, 1])]
    opt = mujoco.MjvOption()
    opt.sitegroup[2] = 1
    rows = []
    with mujoco.Renderer(m, 300, 400) as ren:
        for k in picks:
            k += w.start
            d.qpos[:] = run.qpos[k]
            d.mocap_pos[:] = run.anchors[k]
            d.mocap_quat[:] = run.anchor_quat[k]
            for i, sids in enumerate(anchor_sites):
                m.site_rgba[sids, 3] = 1.0 if run.stance[k, i] else 0.0
            mujoco.mj_forward(m, d)
            views = []
            for cam in ("tracking", "top", "side"):
                ren.update_scene(d, camera=cam, scene_option=opt)
                views.append(ren.render())
            rows.append(np.concatenate(views, axis=1))
    mediapy.write_image(args.out, np.concatenate(rows, axis=0))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
