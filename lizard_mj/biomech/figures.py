"""Figures of the biomechanical model: Fig 12 tiptoe trajectory and joint torques."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from lizard_mj.biomech.sim import GaitRun, GaitSim


def tiptoe(sim: GaitSim, run: GaitRun, path: Path) -> None:
    """Fig 12 (a, c): the left hind tiptoe relative to the pelvis, top and side view (mm)."""
    w = run.window
    rel = (run.toe[w, 0] - run.pelvis[w]) * 1e3
    st = run.stance[w, 0]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, (i, j, title, ylab) in zip(
        axes,
        ((0, 1, "top view", "lateral y (mm)"), (0, 2, "side view", "height z (mm)")),
        strict=True,
    ):
        ax.plot(rel[~st, i], rel[~st, j], ".", ms=2, color="0.5", label="swing")
        ax.plot(rel[st, i], rel[st, j], ".", ms=2, color="tab:red", label="stance")
        ax.set_xlabel("fore-aft x (mm, + = running direction)")
        ax.set_ylabel(ylab)
        ax.set_title(f"left hind tiptoe, {title}")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def torques(sim: GaitSim, run: GaitRun, path: Path) -> None:
    """Inverse-dynamics torques of the body joints, the left hind leg and the GRM (N m)."""
    w = run.window
    t = (run.t[w] - run.t[w][0]) * 1e3
    groups = {
        "body and GRM": ("GRM", "waist", "tail"),
        "left hind leg": tuple(n for n in sim.hinge_names if n.startswith("hind_left")),
    }
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    st = run.stance[w]
    for ax, (title, names) in zip(axes, groups.items(), strict=True):
        for n in names:
            y = run.grm if n == "GRM" else run.tau[:, sim.hinge_dof[sim.hinge_names.index(n)]]
            ax.plot(t, y, lw=1, label=f"GRM (on the {sim.grm_at})" if n == "GRM" else n)
        for col, side in ((0, "left"), (1, "right")):
            ax.fill_between(t, 0, 1, where=st[:, col], transform=ax.get_xaxis_transform(),
                            alpha=0.08 if side == "left" else 0.04, color="k", lw=0)  # fmt: skip
        ax.set_ylabel("torque (N m)")
        ax.set_title(title + " (shaded: left stance darker, right lighter)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=4)
    axes[-1].set_xlabel("time in the measured period (ms)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)

