"""Figures of the three-link study: Fig 5 snapshots, Fig 6 phases, torques."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Polygon

from lizard_mj import reference
from lizard_mj.three_link.sim import Evaluation, ThreeLinkSim


def link_outlines(sim: ThreeLinkSim, ev: Evaluation, k: int) -> list[np.ndarray]:
    """Rectangles (4 x 2, m) of anterior, posterior and tail at window step ``k``."""
    (l1, l2, l3), (w1, w2, w3) = sim.morph.lengths, sim.morph.widths
    s = ev.series
    p = np.array([s["pelvis_x"][k], s["pelvis_y"][k]])
    psi, qw, qt = s["yaw"][k], s["waist"][k], s["tail"][k]

    def u(a: float) -> np.ndarray:
        return np.array([np.cos(a), np.sin(a)])

    def rect(a: np.ndarray, b: np.ndarray, width: float) -> np.ndarray:
        n = np.array([-(b - a)[1], (b - a)[0]])
        n = n / np.linalg.norm(n) * width / 2
        return np.array([a + n, b + n, b - n, a - n])

    waist = p + u(psi) * l2 / 2
    tailj = p - u(psi) * l2 / 2
    return [
        rect(waist, waist + u(psi + qw) * l1, w1),
        rect(tailj, waist, w2),
        rect(tailj - u(psi + qt) * l3, tailj, w3),
    ]


def fig5_snapshots(sim: ThreeLinkSim, ev: Evaluation, path: Path, label: str = "") -> Path:
    """Body outlines at eight instants of one stride (Fig 5), ``*`` at the stance foot.

    Each panel is centred on the posterior body's centre of mass; the grey line is the
    running direction (+x, head to the right).
    """
    n = len(ev.t)
    ks = np.linspace(0, n, 9, dtype=int)[:-1]
    fig, axes = plt.subplots(2, 4, figsize=(12, 4.4), sharex=True, sharey=True)
    s = ev.series
    for ax, k in zip(axes.flat, ks, strict=True):
        dx, dy = -s["pelvis_x"][k], -s["pelvis_y"][k]
        ax.axhline(0, color="0.8", lw=0.8, zorder=0)
        for poly, c in zip(
            link_outlines(sim, ev, k), ("#7a9a52", "#56703a", "#a3b07a"), strict=True
        ):
            ax.add_patch(Polygon(poly + np.array([dx, dy]), closed=True, fc=c, ec="k", lw=0.7))
        if s["side"][k] != 0:
            fx, fy = s["foot_x"][k] + dx, s["foot_y"][k] + dy
            ax.plot([0, fx], [0, fy], "--", color="crimson", lw=0.9)
            ax.plot(fx, fy, "*", color="crimson", ms=13)
        ax.set_title(f"t = {1e3 * (ev.t[k] - ev.t[0]):.1f} ms  ({k / n:.3f} Tp)", fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlim(-0.125, 0.11)
        ax.set_ylim(-0.05, 0.05)
        ax.tick_params(labelsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("x - x_pelvis (m)", fontsize=8)
    for ax in axes[:, 0]:
        ax.set_ylabel("y - y_pelvis (m)", fontsize=8)
    x = ev.x
    fig.suptitle(
        f"Three-link optimum, variant {label}: waist {np.degrees(x[0]):.1f} deg, phase "
        f"{x[1]:+.2f} rad; tail {np.degrees(x[2]):.1f} deg, phase {x[3]:+.2f} rad"
        "   (* stance foot, fixed on the ground)",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def fig6_comparison(sim: ThreeLinkSim, ev: Evaluation, path: Path) -> Path:
    """Normalised waist and tail angles over two cycles: ours, the paper's model, real (Fig 6)."""
    phase = np.degrees(sim.omega * (ev.t - ev.t[0]))
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), sharey=True)
    try:
        refs = {j: reference.fig6(j) for j in ("waist", "tail")}
    except reference.ReferenceDataMissingError:
        refs = None
    for ax, joint in zip(axes, ("waist", "tail"), strict=True):
        y = ev.series[joint]
        y = y / np.max(np.abs(y)) if np.max(np.abs(y)) > 0 else y
        yaw = ev.series["yaw"] / np.max(np.abs(ev.series["yaw"]))
        ax.plot(
            np.r_[phase, phase + 360],
            np.r_[yaw, yaw],
            color="0.6",
            lw=1,
            label="pelvis yaw q2 (phase origin)",
        )
        ax.plot(np.r_[phase, phase + 360], np.r_[y, y], lw=2.2, label="ours (MuJoCo)")
        if refs:
            r = refs[joint]
            ax.plot(r.phase_deg, r.paper_model, "--", label="paper's model")
            ax.plot(r.phase_deg, r.real_lizard, ":", lw=2, color="k", label="real lizard")
        ax.set_title(f"{joint} joint")
        ax.set_xlabel("gait phase (deg), 0 at t = 0 of the pelvis sine")
        ax.set_xlim(0, 720)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("normalised joint angle")
    axes[0].legend(fontsize=8, loc="lower left")
    if refs is None:
        fig.suptitle("reference data (../shared/reference) not found: ours only", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def torques(sim: ThreeLinkSim, ev: Evaluation, rigid: Evaluation, path: Path) -> Path:
    """Waist and tail torques and the GRM over one period, optimum against unbent body."""
    tt = (ev.t - ev.t[0]) / sim.cfg.period
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
    ax = axes[0]
    ax.plot(tt, 1e3 * ev.series["waist_torque"], label="waist Tbw")
    ax.plot(tt, 1e3 * ev.series["tail_torque"], label="tail Tbt")
    ax.plot(tt, 1e3 * rigid.series["waist_torque"], ":", label="waist, unbent body")
    ax.plot(tt, 1e3 * rigid.series["tail_torque"], ":", label="tail, unbent body")
    ax.set_ylabel("joint torque (mN m)")
    ax = axes[1]
    ax.plot(tt, 1e3 * ev.series["grm"], label="GRM M_z, optimum")
    ax.plot(tt, 1e3 * rigid.series["grm"], ":", label="GRM M_z, unbent body")
    stance = ev.series["side"] != 0
    ax.fill_between(
        tt,
        0,
        1,
        where=stance,
        transform=ax.get_xaxis_transform(),
        alpha=0.1,
        color="crimson",
        label="stance",
    )
    ax.set_ylabel("ground reaction moment (mN m)")
    for ax in axes:
        ax.set_xlabel("t / Tp")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
