"""Figures of the biomechanical model: Fig 12 tiptoe trajectory, joint torques, stance GRF."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from lizard_mj.biomech.loads import body_weight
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
        "body and GRM": ("GRM, ground", "GRM servo, head", "waist", "tail"),
        "left hind leg": tuple(n for n in sim.layout.hinge_names if n.startswith("hind_left")),
    }
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    st = run.stance[w]
    for ax, (title, names) in zip(axes, groups.items(), strict=True):
        for n in names:
            if n == "GRM, ground":  # the ground's couple about the vertical through the feet
                y = run.foot_moment[:, :, 2].sum(axis=1)
            elif n == "GRM servo, head":
                y = run.grm
            else:
                y = run.tau[:, sim.layout.hinge_dof[sim.layout.hinge_names.index(n)]]
            label = f"GRM servo (on the {sim.grm_at})" if n == "GRM servo, head" else n
            ax.plot(t, y, lw=1, label=label)
        for col, side in ((0, "left"), (1, "right")):
            ax.fill_between(
                t,
                0,
                1,
                where=st[:, col],
                transform=ax.get_xaxis_transform(),
                alpha=0.08 if side == "left" else 0.04,
                color="k",
                lw=0,
            )
        ax.set_ylabel("torque (N m)")
        ax.set_title(title + " (shaded: left stance darker, right lighter)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=4)
    axes[-1].set_xlabel("time in the measured period (ms)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def stance_grf(sim: GaitSim, run: GaitRun, path: Path, title: str = "") -> None:
    """Each hind foot's ground force over its stance: vertical, fore-aft, lateral (BW).

    Fore-aft is along the run's mean horizontal centre-of-mass velocity, lateral to its left;
    body weight BW = m g. A stance that wraps the measured period's end is joined across it.
    """
    w = run.window
    st = run.stance[w]
    bw = body_weight(sim)
    v = run.com_vel[w, :2].mean(axis=0)
    fwd = np.array([*v / np.linalg.norm(v), 0.0])
    axes_xyz = {"vertical": np.array([0.0, 0.0, 1.0]), "fore-aft": fwd}
    axes_xyz["lateral (+ = left)"] = np.cross(axes_xyz["vertical"], fwd)
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6), sharex=True)
    for i, side in enumerate(("left", "right")):
        s = st[:, i]
        if not s.any():
            continue
        shift = -int(np.flatnonzero(~s)[0]) if (~s).any() else 0  # begin in swing
        idx = np.flatnonzero(np.roll(s, shift))
        f = np.roll(run.grf[:, i], shift, axis=0)[idx] / bw
        pct = np.linspace(0.0, 100.0, len(idx))
        for ax, axis in zip(axes, axes_xyz.values(), strict=True):
            ax.plot(pct, f @ axis, lw=1.2, ls="-" if side == "left" else "--", label=side)
    for ax, name in zip(axes, axes_xyz, strict=True):
        ax.axhline(0.0, color="0.3", lw=0.6)
        ax.set_title(f"{name} GRF")
        ax.set_xlabel("% of stance")
        ax.set_ylabel("force (body weights)")
        ax.grid(alpha=0.3)
    axes[0].axhline(1.0, color="tab:green", lw=0.8, ls=":", label="1 BW")
    axes[0].legend(loc="best", fontsize=8)
    if title:
        fig.suptitle(f"stance ground reaction force: {title}")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def yaw_budget(budget: dict, stance, path: Path, title: str = "") -> None:
    """Where the yaw goes: segment angular momenta about the COM, their sum, the moment.

    Each segment's angular momentum about the vertical through the centre of mass over the
    measured period, their sum (kg m^2/s shown as g m^2/s), and the external moment (N m).
    """
    t = (budget["t_s"] - budget["t_s"][0]) * 1e3
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for name, lz in budget["L_z"].items():
        style = {"lw": 2.2, "color": "k"} if name == "total" else {"lw": 1}
        axes[0].plot(t, lz * 1e3, label=name.replace("_", " "), **style)
    axes[0].set_ylabel("L_z about the COM (g m^2/s)")
    ratio = budget["summary"]["total_over_sum"]
    axes[0].set_title(
        f"{title} angular momentum about the vertical through the centre of "
        f"mass (total / sum of amplitudes {ratio:.2f})".strip(),
        fontsize=9,
    )
    axes[0].legend(fontsize=7, ncol=4)
    axes[1].plot(
        t,
        budget["external_Nm"],
        color="tab:red",
        label="external moment about the COM (ground + head servo)",
    )
    for ax in axes:
        for col, alpha in ((0, 0.08), (1, 0.04)):
            ax.fill_between(
                t,
                0,
                1,
                where=stance[:, col],
                transform=ax.get_xaxis_transform(),
                alpha=alpha,
                color="k",
                lw=0,
            )
        ax.grid(alpha=0.3)
    axes[1].set_ylabel("N m")
    axes[1].legend(fontsize=7)
    axes[1].set_xlabel("time in the measured period (ms; shaded: left stance darker)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def fig10_heatmaps(rows: list[dict], path: Path) -> None:
    """Fig 10: Eq 21's cost over waist x tail phase, one panel per amplitude pair.

    Waist amplitude changes down the grid and tail amplitude across, as in the paper; a shared
    logarithmic colour scale; grey where the gait cannot be run; x marks each panel's minimum.
    """
    import numpy as np
    from matplotlib.colors import LogNorm

    wa = sorted({r["waist_amplitude_deg"] for r in rows})
    ta = sorted({r["tail_amplitude_deg"] for r in rows})
    ph = sorted({r["waist_phase_rad"] for r in rows})
    n = len(ph)
    idx = {p: k for k, p in enumerate(ph)}
    ok = [r["cost_eq21"] for r in rows if r["ok"]]
    if not ok:
        return
    norm = LogNorm(vmin=min(ok), vmax=max(ok))
    fig, axes = plt.subplots(
        len(wa),
        len(ta),
        figsize=(2.6 * len(ta) + 1, 2.4 * len(wa)),
        squeeze=False,
        sharex=True,
        sharey=True,
    )
    cmap = plt.get_cmap("viridis").with_extremes(bad="0.75")
    im = None
    for i, a_w in enumerate(reversed(wa)):  # largest waist amplitude on top
        for j, a_t in enumerate(ta):
            grid = np.full((n, n), np.nan)
            for r in rows:
                if r["waist_amplitude_deg"] == a_w and r["tail_amplitude_deg"] == a_t and r["ok"]:
                    grid[idx[r["waist_phase_rad"]], idx[r["tail_phase_rad"]]] = r["cost_eq21"]
            ax = axes[i, j]
            ext = [0, 360, 0, 360]
            im = ax.imshow(
                np.ma.masked_invalid(grid),
                origin="lower",
                extent=ext,
                norm=norm,
                cmap=cmap,
                aspect="auto",
                interpolation="nearest",
            )
            if np.isfinite(grid).any():
                k = np.nanargmin(grid)
                ax.plot(
                    np.degrees(ph[k % n]) + 180 / n,
                    np.degrees(ph[k // n]) + 180 / n,
                    "wx",
                    ms=7,
                    mew=2,
                )
            ax.set_title(f"waist {a_w:g}°, tail {a_t:g}°", fontsize=9)
            ax.set_xticks([0, 180, 360])
            ax.set_yticks([0, 180, 360])
            if i == len(wa) - 1:
                ax.set_xlabel("tail phase (deg)")
            if j == 0:
                ax.set_ylabel("waist phase (deg)")
    fig.colorbar(im, ax=axes, label="Eq 21 cost: mean Σ τ² (N² m²)", shrink=0.8)
    fig.suptitle("Fig 10: squared joint torque vs body motion (legs: authors' gait)")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig13_curves(rows: list[dict], path: Path, free_period: bool = True) -> None:
    """Fig 13 b-d: stride length, duration, frequency, duty factor and cost vs amplitude.

    The paper's end points (2 and 40 deg) beside ours; ``free_period`` says in the title
    whether the period was searched with the legs or held.
    """
    from lizard_mj.paper import FIG13_PAPER, TABLE5

    REAL = {k: (real, sd) for k, _, _, _, real, sd in TABLE5}  # in the plotted units (%)

    rows = [r for r in rows if r.get("ok", True)]
    a = [r["amplitude_deg"] for r in rows]
    panels = [
        ("stride_length_mm", "stride length (mm)", 1.0),
        ("stride_duration_ms", "stride duration (ms)", 1.0),
        ("stride_frequency_hz", "stride frequency (Hz)", 1.0),
        ("duty_factor", "duty factor (%)", 100.0),
        ("speed_m_s", "speed (m/s)", 1.0),
        ("cost_eq21", "Eq 21 cost (N² m²)", 1.0),
    ]
    fig, axes = plt.subplots(2, 3, figsize=(13, 7))
    for ax, (key, label, scale) in zip(axes.flat, panels, strict=True):
        ax.plot(a, [r[key] * scale for r in rows], "o-", label="ours")
        if key in FIG13_PAPER:
            lo, hi = FIG13_PAPER[key]
            ax.plot(
                [2, 40],
                [lo * scale, hi * scale],
                "s--",
                color="tab:red",
                label="paper (end points)",
            )
        if key in REAL:  # Table 5: the real lizard at 4.0 +- 0.1 m/s, mean +- 2 SD
            mean, sd = REAL[key]
            ax.axhspan(
                mean - 2 * sd,
                mean + 2 * sd,
                color="0.85",
                zorder=0,
                label="real lizard, mean ± 2 SD (Table 5)",
            )
        ax.set_xlabel("waist = tail amplitude (deg)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes.flat[0].legend(fontsize=8)
    how = (
        "legs and stride period re-optimised"
        if free_period
        else f"legs re-optimised, T held at {1e3 * rows[0]['period_s']:.0f} ms"
        if rows
        else "legs re-optimised, T held"
    )
    fig.suptitle(f"Fig 13: locomotion vs undulation amplitude ({how}, speed held)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def convergence(
    history: list[dict],
    authors_f: float,
    path: Path,
    polish: list[dict] | None = None,
    authors_cost: float | None = None,
) -> None:
    """CMA-ES convergence: best and median objective vs evaluations, authors' level."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ev = [h["evaluations"] for h in history]
    ax.semilogy(ev, [h["best_f"] for h in history], "-", label="CMA-ES best f")
    med = [min(h["median_f"], 1e3) for h in history]
    ax.semilogy(ev, med, ".", ms=3, color="0.6", label="generation median f")
    if polish:
        off = ev[-1] if ev else 0
        ax.semilogy(
            [off + h["evaluations"] for h in polish],
            [h["best_f"] for h in polish],
            "-",
            color="tab:green",
            label="SLSQP polish",
        )
    ax.axhline(authors_f, color="tab:red", ls="--", label="authors' preset (same objective)")
    if authors_cost is not None and authors_cost != authors_f:
        ax.axhline(
            authors_cost,
            color="tab:red",
            ls=":",
            label="authors' preset, Eq 21 cost alone (it runs off the speed band)",
        )
    ax.set_xlabel("gait evaluations")
    ax.set_ylabel("objective f = Eq 21 cost + speed penalty (N² m²)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
