"""Gait measurements of the biomechanical model (Table 5, Fig 12, Eq 21) and ``gait.json``.

All measurements are taken over the last simulated period (periodic steady state).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import mujoco
import numpy as np

from lizard_mj.biomech.fk import batch_kinematics
from lizard_mj.biomech.gait import FREE_PERIOD_NAMES, PARAM_NAMES, GaitConfig, GaitParams
from lizard_mj.biomech.kinematic_stance import kinematic_stride
from lizard_mj.biomech.loads import ground, rail_wrench, residuals, touchdown_impulses
from lizard_mj.biomech.model import COST_JOINTS, INTEGRATORS, PAPER_JOINTS, SIDES, Morphology
from lizard_mj.biomech.momentum import yaw_budget
from lizard_mj.biomech.sim import GaitRun, GaitSim
from lizard_mj.outputs import OutputSet
from lizard_mj.paper import FIG12_MODEL_MM, FIG12_REAL_MM, TABLE5
from lizard_mj.records import versions


def _segments(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) index pairs of the runs of True in ``mask``."""
    m = np.concatenate([[False], mask, [False]]).astype(int)
    edges = np.flatnonzero(np.diff(m))
    return list(zip(edges[::2], edges[1::2], strict=True))


def measure(sim: GaitSim, run: GaitRun, budget: dict | None = None) -> dict:
    """Every gait metric of ``gait.json`` from one run (see the module doc for the window).

    ``budget``: the run's :func:`~lizard_mj.biomech.momentum.yaw_budget`, computed here when
    not given (its closure is ``yaw_balance_max_rel_err``).
    """
    w = run.window
    st = run.stance[w]
    names = sim.layout.act_names
    dof = {n: sim.layout.hinge_dof[j] for j, n in enumerate(sim.layout.hinge_names)}
    cost_cols = np.array([dof[n] for n in COST_JOINTS])
    sq = run.tau[:, cost_cols] ** 2
    per_joint = {n: float(v) for n, v in zip(COST_JOINTS, sq.mean(axis=0), strict=True)}
    cost = float(sq.sum(axis=1).mean())

    # Strides from the touch-downs of each foot.
    tds = {s: [td for td in run.touchdowns if td["foot"] == s] for s in SIDES}
    left = tds["left"]
    if len(left) >= 2:
        a, b = np.array(left[-2]["anchor"]), np.array(left[-1]["anchor"])
        stride_len = float(np.linalg.norm((b - a)[:2]))
        stride_dur = float(left[-1]["t"] - left[-2]["t"])
    else:
        stride_len, stride_dur = float("nan"), float("nan")
    width = float("nan")
    if left and tds["right"]:
        width = abs(left[-1]["anchor"][1] - tds["right"][-1]["anchor"][1])

    com_v = run.com_vel[w]
    speed = float(np.linalg.norm(com_v[:, :2].mean(axis=0)))
    duty = float(st[:, 0].mean())

    # Fig 12: the left hind toe relative to the pelvis, world axes, "in place".
    rel = run.toe[w, 0] - run.pelvis[w]
    extent = {ax: float(np.ptp(rel[:, i]) * 1e3) for i, ax in enumerate("xyz")}

    # Toe slip in stance: horizontal distance from the anchor.
    slip = np.linalg.norm((run.toe[w] - run.anchors[w])[..., :2], axis=-1)
    slip3 = np.linalg.norm(run.toe[w] - run.anchors[w], axis=-1)
    slip_max = float((slip * st).max() * 1e3)
    slip3_max = float((slip3 * st).max() * 1e3)

    # Tracking: every hinge joint but a stance foot's passive ankles (y; z too when welded)
    # and, when the yaw is not held in flight, root_yaw (its flight is an outcome).
    err = run.qpos[w][:, sim.layout.hinge_qpos] - np.tile(run.plan.q, (sim.cfg.periods, 1))[w]
    mask = np.ones_like(err, dtype=bool)
    for i, side in enumerate(SIDES):
        for a in "yz" if sim.weld else "y":
            mask[st[:, i], sim.layout.hinge_names.index(f"hind_{side}_ankle_{a}")] = False
    yaw_col = sim.layout.hinge_names.index("root_yaw")
    yaw_err = float(np.degrees(np.abs(err[:, yaw_col]).max()))
    if sim.cfg.yaw_hold == "stance":
        mask[:, yaw_col] = False
    track_rms = float(np.degrees(np.sqrt(np.mean(err[mask] ** 2))))
    track_max = float(np.degrees(np.abs(err[mask]).max()))

    # Forward actuator forces vs inverse dynamics, as generalized forces on every hinge (both
    # as they act over the step: the joint torques plus the GRM servo's share).
    inv = run.tau[:, sim.layout.hinge_dof] + np.outer(run.grm, sim.layout.grm_map)
    fwd = run.actuator_force[w] @ sim.layout.act_map
    rel_err = float(np.abs(inv - fwd).max() / max(np.abs(fwd).max(), 1e-300))
    slides = float(np.abs(run.qfrc_inverse[:, sim.layout.slide_dof]).max())

    # The GRM: the external yaw moment, the ground's through the stance feet (their couples
    # about the vertical) plus the GRM servo's at the head (the paper's prescription in
    # flight; in a connect stance also in stance, where the point contact has none).
    head = run.grm
    foot = run.foot_moment[:, :, 2].sum(axis=1)
    yaw = head + foot
    flight = ~st.any(axis=1)

    def peak(x: np.ndarray, where: np.ndarray) -> float:
        return float(np.abs(x[where]).max()) if where.any() else 0.0

    grm_flight, grm_stance = peak(yaw, flight), peak(yaw, ~flight)
    head_abs = float(np.abs(head[~flight]).sum())
    share = head_abs / (head_abs + float(np.abs(foot[~flight]).sum()) + 1e-300)
    turn = foot_turn(sim, run)

    # Flight: the centre of mass coasts (relative change of its horizontal velocity).
    flight_dev = 0.0
    for a, b in _segments(flight):
        v = com_v[a:b, :2]
        if len(v) > 1:
            flight_dev = max(flight_dev, float(np.abs(v - v[0]).max() / np.linalg.norm(v[0])))

    grf = run.grf
    last_td = run.touchdowns[-1] if run.touchdowns else {}

    # Periodic steady state: the same cost from the forward servo forces, this period and the
    # one before (forward and inverse agree, see fwd_inv_max_rel_err).
    n = sim.n_period
    cost_act = [a for a, nm in enumerate(names) if nm in COST_JOINTS]
    fwd_sq = (run.actuator_force[:, cost_act] ** 2).sum(axis=1)
    prev = float(fwd_sq[w.start - n : w.start].mean()) if w.start >= n else float("nan")
    last = float(fwd_sq[w].mean())

    # Share of the cost spent in the first millisecond after each touch-down.
    t_w = run.t[w]
    after_td = np.zeros(len(t_w), dtype=bool)
    for td in run.touchdowns:
        after_td |= (t_w >= td["t"]) & (t_w < td["t"] + 1e-3)
    total_sq = sq.sum(axis=1)
    td_share = float(total_sq[after_td].sum() / total_sq.sum())
    joint_impulse = max(
        (
            max(abs(v) for k, v in td["joint_impulse_Nms"].items() if k in COST_JOINTS)
            for td in run.touchdowns[-2:]
        ),
        default=0.0,
    )
    kin = kinematic_stride(sim, run.plan)
    if budget is None:
        budget = yaw_budget(sim, run)
    return {
        "speed_m_s": speed,
        "stride_length_mm": stride_len * 1e3,
        "stride_width_mm": width * 1e3,
        "stride_duration_ms": stride_dur * 1e3,
        "stride_frequency_hz": 1.0 / stride_dur if stride_dur > 0 else float("nan"),
        "duty_factor": duty,
        "flight_share": float((~st.any(axis=1)).mean()),
        "hip_height_mm": run.plan.hip_height * 1e3,
        "kinematic_stride_length_mm": kin["stride_length_mm"],
        "kinematic_speed_m_s": kin["speed_m_s"],
        "tiptoe_extent_mm": extent,
        "cost_eq21": cost,
        "cost_eq21_integral_N2m2s": cost * sim.cfg.period,
        "cost_per_joint": per_joint,
        "cost_previous_period": prev,
        "periodicity_rel": abs(last - prev) / last if last > 0 else float("nan"),
        "cost_share_1ms_after_touchdown": td_share,
        "grm_peak_Nm": float(np.abs(yaw).max()),
        "grm_peak_stance_Nm": grm_stance,
        "grm_peak_flight_Nm": grm_flight,
        "grm_foot_peak_Nm": float(np.abs(foot).max()),
        "grm_head_peak_stance_Nm": peak(head, ~flight),
        "grm_head_peak_flight_Nm": peak(head, flight),
        "grm_head_share_stance": share,
        "foot_turn_rad_max": turn,
        "pelvis_yaw_error_max_deg": yaw_err,
        "yaw_balance_max_rel_err": budget["summary"]["closure_max_rel_err"],
        "yaw_budget": budget["summary"],
        "grf_peak_N": float(np.linalg.norm(grf, axis=-1).max()),
        "toe_slip_mm_max": slip_max,
        "toe_slip_3d_mm_max": slip3_max,
        "tracking_rms_deg": track_rms,
        "tracking_max_deg": track_max,
        "fwd_inv_max_rel_err": rel_err,
        "root_slide_force_max_N": slides,
        "flight_com_velocity_max_rel_change": flight_dev,
        "touchdown_toe_speed_m_s": last_td.get("toe_speed_m_s"),
        "touchdown_toe_impulse_Ns": last_td.get("toe_impulse_Ns"),
        "touchdown_joint_impulse_max_Nms": joint_impulse,
        "mujoco_warnings": run.warnings,
        "timestep_s": sim.dt,
        "steps": sim.nstep,
        "wall_s": run.wall_s,
    }


def foot_turn(sim: GaitSim, run: GaitRun) -> float:
    """Largest turn of a stance foot off its anchor but for its pitch about the toe (rad).

    The angle between the foot's transverse axis (its ankle y axis, which the weld stance
    holds) and the anchor's, over the measured window: zero for a perfect weld; in a
    ``connect`` stance the foot turns freely.
    """
    w = run.window
    st = run.stance[w]
    if not st.any():
        return 0.0
    qpos = run.qpos[w]
    _, xmat = batch_kinematics(sim.model, qpos, sim.layout.foot_body)
    worst = 0.0
    for i in range(2):
        k = np.flatnonzero(st[:, i])
        if not k.size:
            continue
        y = xmat[k, i, :, 1]
        ya = np.zeros((len(k), 9))
        for n, q in enumerate(run.anchor_quat[w][k, i]):
            mujoco.mju_quat2Mat(ya[n], q)
        ya = ya.reshape(-1, 3, 3)[:, :, 1]
        cross = np.linalg.norm(np.cross(y, ya), axis=1)
        worst = max(worst, float(np.arcsin(np.clip(cross, 0.0, 1.0)).max()))
    return worst


def within_2sd(value: float, mean: float, sd: float) -> bool:
    """Whether ``value`` lies within two standard deviations of ``mean`` (Table 5's test)."""
    return bool(math.isfinite(value) and abs(value - mean) <= 2 * sd)


def table5_rows(metrics: dict) -> list[dict]:
    """Table 5 as records: ours beside the paper's model and the real lizard [13].

    Each row: ``key``, ``quantity``, ``unit``, ``ours``, ``paper_model``, ``real_mean``,
    ``real_sd`` and ``within_2sd`` (``|ours - real_mean| <= 2 real_sd``). The duty factor is
    in percent: one hind foot's stance share of its stride.
    """
    rows = []
    for key, label, unit, model, real, sd in TABLE5:
        v = float(metrics[key]) * (100.0 if key == "duty_factor" else 1.0)
        rows.append(
            {
                "key": key,
                "quantity": label,
                "unit": unit,
                "ours": v,
                "paper_model": model,
                "real_mean": real,
                "real_sd": sd,
                "within_2sd": within_2sd(v, real, sd),
            }
        )
    return rows


def table5(metrics: dict) -> str:
    """Table 5 side by side: ours, the paper's model, the real lizard (markdown)."""
    rows = ["| quantity | ours | paper's model | real lizard [13] |", "|---|---|---|---|"]
    for key, label, unit, model, real, sd in TABLE5:
        v = metrics[key] * (100.0 if key == "duty_factor" else 1.0)
        rows.append(f"| {label} ({unit}) | {v:.1f} | {model:g} | {real:g} ± {sd:g} |")
    e = metrics["tiptoe_extent_mm"]
    rows.append(
        "| Fig 12 tiptoe extent x / y / z (mm) | "
        f"{e['x']:.1f} / {e['y']:.1f} / {e['z']:.1f} | "
        f"{FIG12_MODEL_MM['x']:g} / {FIG12_MODEL_MM['y']:g} / {FIG12_MODEL_MM['z']:g} | "
        f"{FIG12_REAL_MM['x']:g} / {FIG12_REAL_MM['y']:g} / {FIG12_REAL_MM['z']:g} |"
    )
    return "\n".join(rows)


def series(sim: GaitSim, run: GaitRun) -> dict[str, np.ndarray]:
    """Time series of the measured period, joints in the paper's order q1..q33."""
    m = sim.model
    w = run.window
    qadr = [m.jnt_qposadr[m.joint(j).id] for j in PAPER_JOINTS]
    dadr = [m.jnt_dofadr[m.joint(j).id] for j in PAPER_JOINTS]
    q_des = np.full((w.stop - w.start, len(PAPER_JOINTS)), np.nan)
    plan = np.tile(run.plan.q, (sim.cfg.periods, 1))[w]
    for j, n in enumerate(sim.layout.hinge_names):
        q_des[:, PAPER_JOINTS.index(n)] = plan[:, j]
    return {
        "t_s": run.t[w],
        "joint_names": np.array(PAPER_JOINTS),
        "q_rad": run.qpos[w][:, qadr],
        "q_planned_rad": q_des,
        # Joint torques (the GRM's share taken out: 0 on q1..q3), and the generalized forces.
        "tau_Nm": run.tau[:, dadr],
        "qfrc_inverse": run.qfrc_inverse[:, dadr],
        "toe_m": run.toe[w],
        "pelvis_m": run.pelvis[w],
        "stance": run.stance[w],
        "grf_N": run.grf,
        # The GRM: the ground's couple about the vertical through each stance foot
        # (grm_foot_Nm, weld stance) plus the GRM servo's at the head (grm_head_Nm: the
        # paper's prescription in flight, and a connect stance's whole GRM).
        "grm_Nm": run.grm + run.foot_moment[:, :, 2].sum(axis=1),
        "grm_head_Nm": run.grm,
        "grm_foot_Nm": run.foot_moment[:, :, 2],
        "foot_moment_Nm": run.foot_moment,
        "com_m": run.com[w],
        "com_vel_m_s": run.com_vel[w],
    }


def run_gait(
    params: GaitParams,
    *,
    preset: str | None,
    morph: Morphology,
    cfg: GaitConfig,
    integrator: str = INTEGRATORS[0],
    timestep: float | None = None,
    grm_at: str = "root",
    out_dir: Path | OutputSet | None = None,
    figures: bool = True,
    command: list[str] | None = None,
) -> dict:
    """Evaluate one gait; write ``gait.json``, ``series.npz`` and figures into ``out_dir``.

    A folder gets them as one committed set (``gait.json`` last); an
    :class:`~lizard_mj.outputs.OutputSet` gets them staged, for its owner to commit.
    """
    sim = GaitSim(morph, cfg, integrator=integrator, timestep=timestep, grm_at=grm_at)
    run = sim.run(params)
    budget = yaw_budget(sim, run)
    metrics = measure(sim, run, budget)
    wrench, impacts = rail_wrench(sim, run), touchdown_impulses(sim, run)
    rec = {
        **metrics,
        "trunk": "rail",
        "residuals": residuals(sim, run, wrench, impacts),
        "ground": ground(sim, run, impacts),
        "preset": preset,
        "params": params.as_dict(),
        "params_order": list(PARAM_NAMES if params.period_s is None else FREE_PERIOD_NAMES),
        "morphology": morph.as_dict(),
        "config": {
            "period_s": sim.cfg.period,  # the gait's own period_s, if it has one
            "pelvis_amplitude_deg": math.degrees(cfg.pelvis_amplitude),
            "hind_ankle_angle_deg": math.degrees(cfg.hind_ankle_angle),
            "start_speed_m_s": cfg.speed,
            "periods": cfg.periods,
            "yaw_hold": cfg.yaw_hold,
            "stance": cfg.stance,
            "grm_at": grm_at,
            "integrator": integrator,
        },
        "touchdowns": run.touchdowns[-2:],
        "table5": [{"label": r["quantity"], **r} for r in table5_rows(metrics)],
        "versions": versions(),
        "command": command if command is not None else sys.argv,
    }
    if isinstance(out_dir, OutputSet):  # part of the caller's set: it commits
        _stage_gait(out_dir, sim, run, rec, figures, budget, wrench)
    elif out_dir is not None:
        Path(out_dir).mkdir(parents=True, exist_ok=True)
        with OutputSet(out_dir) as out:
            _stage_gait(out, sim, run, rec, figures, budget, wrench)
            out.commit(last=["gait.json"])
    return rec


def _stage_gait(
    out: OutputSet,
    sim: GaitSim,
    run: GaitRun,
    rec: dict,
    figures: bool,
    budget: dict,
    wrench: dict,
) -> None:
    """``series.npz``, the figures and ``gait.json`` (which describes them) into ``out``."""
    arrays = series(sim, run)
    # What the virtual slides apply to the trunk (loads.rail_wrench): force, world frame;
    # moment about the centre of mass, heading frame (roll, pitch, yaw).
    arrays["residual_force_N"] = wrench["force_N"]
    arrays["residual_moment_com_Nm"] = wrench["moment_com_Nm"]
    np.savez_compressed(out.path("series.npz"), **arrays)
    if figures:
        from lizard_mj.biomech import figures as fig

        fig.tiptoe(sim, run, out.path("fig12_tiptoe.png"))
        fig.torques(sim, run, out.path("torques.png"))
        fig.stance_grf(sim, run, out.path("stance_grf.png"), title=rec.get("preset") or "")
        fig.yaw_budget(
            budget,
            run.stance[run.window][budget["steps"]],
            out.path("yaw_budget.png"),
            title=rec.get("preset") or "",
        )
    out.write_json("gait.json", rec)
