"""Cost landscape of the three-link model around its optimum (variant a).

Two maps of Eq (2), each a batch of threaded rollouts: (1) waist phase x tail phase at the
optimal amplitudes, (2) waist amplitude x tail amplitude at the optimal phases. The S-shaped
half of the phase map (waist and tail of the same sign, cos(b1 - b2) > 0) is outlined.
Writes OUT/landscape.png and OUT/landscape.npz (grids, costs, optimum, versions).

Usage: python experiments/three_link_landscape.py [--resolution N] [--variant a..e] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from tqdm import tqdm

from lizard_mj.records import versions
from lizard_mj.three_link import model, optimize
from lizard_mj.three_link.sim import ThreeLinkSim

p = argparse.ArgumentParser(
    description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
)
p.add_argument("--resolution", type=int, default=32, help="grid points per axis (default 32)")
p.add_argument("--variant", default="a", help="Fig 5 variant (default a)")
p.add_argument("--out", type=Path, default=Path("results/landscape"), help="output folder")
args = p.parse_args()
if args.resolution < 4:
    p.error("--resolution must be at least 4")
args.out.mkdir(parents=True, exist_ok=True)

sim = ThreeLinkSim(model.variant(args.variant))
best = optimize.optimize(sim).x
rigid = sim.evaluate(np.zeros((1, 4)))[0].cost
n = args.resolution
offset = np.linspace(-np.pi, np.pi, n)  # phases centred on the optimum's
amp = np.radians(np.linspace(0, 60, n))


def costs(X: np.ndarray, label: str) -> np.ndarray:
    out = []
    for chunk in tqdm(np.array_split(X, max(1, len(X) // 64)), desc=label):
        out += [e.cost for e in sim.evaluate(chunk)]
    return np.array(out) / rigid


B1, B2 = np.meshgrid(best[1] + offset, best[3] + offset, indexing="ij")
Xp = np.column_stack([np.full(B1.size, best[0]), B1.ravel(), np.full(B1.size, best[2]), B2.ravel()])
Cp = costs(Xp, "phase map").reshape(n, n)
A1, A2 = np.meshgrid(amp, amp, indexing="ij")
Xa = np.column_stack([A1.ravel(), np.full(A1.size, best[1]), A2.ravel(), np.full(A1.size, best[3])])
Ca = costs(Xa, "amplitude map").reshape(n, n)

fig, axes = plt.subplots(1, 2, figsize=(11, 4.6))
ax = axes[0]
x1, x2 = best[1] + offset, best[3] + offset
im = ax.pcolormesh(x1, x2, np.log10(Cp).T, shading="auto", cmap="viridis")
ax.contour(x1, x2, np.cos(B1 - B2).T, levels=[0], colors="w", linestyles="--")
ax.plot(best[1], best[3], "r*", ms=14, label="optimum")
ax.set_xlabel("waist phase b1 (rad, not wrapped)")
ax.set_ylabel("tail phase b2 (rad, not wrapped)")
ax.set_title(
    f"amplitudes {np.degrees(best[0]):.0f} / {np.degrees(best[2]):.0f} deg; "
    "S-shaped inside the dashed band"
)
fig.colorbar(im, ax=ax, label="log10 cost / unbent body's")
ax.legend(loc="lower left", fontsize=8)
ax = axes[1]
im = ax.pcolormesh(np.degrees(amp), np.degrees(amp), np.log10(Ca).T, shading="auto", cmap="viridis")
ax.plot(np.degrees(best[0]), np.degrees(best[2]), "r*", ms=14)
ax.set_xlabel("waist amplitude a1 (deg)")
ax.set_ylabel("tail amplitude a2 (deg)")
ax.set_title(f"phases {best[1]:+.2f} / {best[3]:+.2f} rad")
fig.colorbar(im, ax=ax, label="log10 cost / unbent body's")
fig.suptitle(f"Three-link model, variant {args.variant}: Eq (2) around the optimum")
fig.tight_layout()
fig.savefig(args.out / "landscape.png", dpi=130)
np.savez_compressed(
    args.out / "landscape.npz",
    waist_phase=x1,
    tail_phase=x2,
    amplitude=amp,
    cost_phase=Cp,
    cost_amplitude=Ca,
    optimum=best,
    rigid_cost=rigid,
    versions=json.dumps(versions()),
)
s_side = np.cos(B1 - B2) > 0
print(f"optimum {np.degrees(best[[0, 2]]).round(1)} deg, {best[[1, 3]].round(3)} rad")
ratio = Cp[~s_side].min() / Cp[s_side].min()
print(
    f"best cost / unbent body's on the phase map: S-shaped {Cp[s_side].min():.2e}, "
    f"C-shaped {Cp[~s_side].min():.2e} ({ratio:.0f} times more)"
)
print(f"wrote {args.out / 'landscape.png'}")
