"""Measurements of the free-trunk lizard and its ``gait.json`` (``lizard-mj gait --trunk free``).

The same keys as the rail's record where they mean the same (Table 5, Fig 12 extents, Eq 21,
``residuals``, ``ground``) and what only a free trunk has: its height, roll and pitch
excursions, the periodicity error of the last period, and how long the lizard keeps going
once the residual servos are taken away.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from lizard_mj import defaults
from lizard_mj.biomech.free import FreeRun, FreeSim
from lizard_mj.biomech.gait import FREE_PERIOD_NAMES, PARAM_NAMES, GaitParams
from lizard_mj.biomech.loads import body_weight, com_wrench, wrench_record
from lizard_mj.biomech.model import COST_JOINTS, SIDES
from lizard_mj.biomech.study import table5_rows
from lizard_mj.errors import LizardInputError
from lizard_mj.outputs import OutputSet
from lizard_mj.records import versions

#: Periods the lizard is run for with the residual servos taken away.
UNAIDED_PERIODS = 10


def residual_wrench(sim: FreeSim, run: FreeRun) -> tuple[np.ndarray, np.ndarray]:
    """The residual servos' force (world) and moment about the centre of mass (heading frame).

    Over the measured period; the yaw is the GRM servo's couple
    (:func:`~lizard_mj.biomech.loads.com_wrench`).
    """
    w = run.window
    f = run.act_force[w]
    gen = np.zeros((len(f), 6))
    gen[:, 3:] = f[:, sim.residual_act]
    grm = f[:, sim.rail.layout.yaw_act]
    return com_wrench(gen, run.qpos[w][:, sim.yaw_q], run.origin[w], run.com[w], grm, run.axes[w])


def residuals(sim: FreeSim, run: FreeRun, wrench: tuple | None = None) -> dict:
    """The residual servos' wrench about the centre of mass, as the rail's ``residuals``.

    ``wrench``: the run's :func:`residual_wrench`, computed here when not given.
    """
    w = run.window
    force, moment = wrench if wrench is not None else residual_wrench(sim, run)
    bw = body_weight(sim)
    h_com = float(run.com[w][:, 2].mean())
    net = float(np.linalg.norm(run.grf[w].sum(axis=1), axis=1).max())
    duration = (w.stop - w.start) * sim.dt
    out = wrench_record(force, moment, bw, h_com, net)
    out["vertical_impulse_over_mgT"] = float(force[:, 2].sum() * sim.dt / (bw * duration))
    return out


def toe_velocity(sim: FreeSim, run: FreeRun) -> np.ndarray:
    """Each hind toe's horizontal velocity at every step of a run (n, 2, 2; m/s)."""
    toe = run.toe[:, :, :2]
    return np.gradient(toe, sim.model.opt.timestep, axis=0) if len(toe) > 1 else 0.0 * toe


def ground_push(sim: FreeSim, run: FreeRun, w: slice) -> float:
    """The speed the ground gives the lizard over the steps ``w`` (m/s; negative: it brakes).

    The feet's fore-aft impulse along the steps' mean horizontal velocity, over the body's
    mass (tests/test_compliant.py: the centre of mass's speed changes by it within 3 %).
    """
    v = run.com_vel[w][:, :2].mean(axis=0)
    ahead = v / max(float(np.linalg.norm(v)), 1e-12)
    mass = float(sim.model.body_mass.sum())
    return float((run.grf[w][:, :, :2] @ ahead).sum() * sim.model.opt.timestep / mass)


def ground(sim: FreeSim, run: FreeRun) -> dict:
    """Each foot's contact force over the last period: it pushes, within the friction cone.

    Also the touching toe's slip over the floor (``toe_slip_median_m_s``: 0 for a foot that
    stands) and the ground's push over the period (:func:`ground_push`).
    """
    w = run.window
    bw = body_weight(sim)
    slip = np.linalg.norm(toe_velocity(sim, run)[w], axis=2)
    feet = {}
    for i, side in enumerate(SIDES):
        s = run.stance[w][:, i]
        g = run.grf[w][s, i]
        if not len(g):
            feet[side] = {"stance_steps": 0}
            continue
        tang = np.linalg.norm(g[:, :2], axis=1)
        push = g[:, 2] > 0
        feet[side] = {
            "stance_steps": int(s.sum()),
            "stance_share": float(s.mean()),
            "stance_share_pulling": float((g[:, 2] < 0).mean()),
            "fz_min_bw": float(g[:, 2].min() / bw),
            "fz_max_bw": float(g[:, 2].max() / bw),
            "mu_used_median": float(np.median(tang[push] / g[push, 2])) if push.any() else 0.0,
            "mu_used_max": float((tang[push] / g[push, 2]).max()) if push.any() else 0.0,
            "yaw_moment_peak_Nm": float(np.abs(run.foot_moment[w][s, i, 2]).max()),
            "toe_slip_median_m_s": float(np.median(slip[s, i])),
        }
    impulse, share = _feet_impulse(sim, run, w, bw)
    return {
        "body_weight_N": bw,
        "mu": sim.mu,
        "feet": feet,
        "vertical_impulse_N_s": impulse,
        "vertical_impulse_over_mgT": share,
        "ground_push_m_s": ground_push(sim, run, w),
    }


def _feet_impulse(sim: FreeSim, run: FreeRun, w: slice, bw: float) -> tuple[float, float]:
    """Both feet's vertical impulse over the steps ``w`` (N s), and over m g times their span."""
    impulse = float(run.grf[w][:, :, 2].sum() * sim.dt)
    duration = (w.stop - w.start) * sim.dt
    return impulse, impulse / (bw * duration)


#: Contact gaps shorter than this share of the period join their bouts (a sole that chatters
#: on the floor within one stance is one stance).
BOUT_GAP = 0.02


def stance_bouts(stance: np.ndarray, n_period: int) -> np.ndarray:
    """Stance flags (n, 2) with the gaps shorter than ``BOUT_GAP`` of a period filled."""
    gap = max(1, round(BOUT_GAP * n_period))
    out = stance.copy()
    for i in range(stance.shape[1]):
        s = stance[:, i]
        on = np.flatnonzero(s)
        if not on.size:
            continue
        jumps = np.flatnonzero(np.diff(on) > 1)
        for j in jumps:
            a, b = on[j], on[j + 1]
            if b - a - 1 < gap:
                out[a:b, i] = True
    return out


def _touchdowns(run: FreeRun, n_period: int) -> list[dict]:
    """Each stance bout's start: foot, step, toe position."""
    out = []
    st = stance_bouts(run.stance, n_period)
    for i, side in enumerate(SIDES):
        onset = np.flatnonzero(st[1:, i] & ~st[:-1, i]) + 1
        out += [{"foot": side, "step": int(k), "toe": run.toe[k, i].tolist()} for k in onset]
    return sorted(out, key=lambda r: r["step"])


def stride_pair(touchdowns: list[dict], n_period: int) -> tuple[dict, dict] | None:
    """A foot's last touch-down and its touch-down about one period before (a stride).

    A foot that bounces touches down more than once a period; the stride is counted from
    the touch-down nearest one period before the last one, and none is counted where no
    touch-down lies within a quarter period of that.
    """
    if len(touchdowns) < 2:
        return None
    last = touchdowns[-1]
    a = min(touchdowns[:-1], key=lambda t: abs(last["step"] - t["step"] - n_period))
    return (a, last) if abs(last["step"] - a["step"] - n_period) <= n_period / 4 else None


def measure(sim: FreeSim, run: FreeRun) -> dict:
    """Every free-trunk gait metric of ``gait.json`` (the last period run)."""
    w = run.window
    m = sim.model
    q = run.qpos[w]
    z, roll, pitch = (q[:, a] for a in sim.held_q)
    cost_act = [m.actuator(n).id for n in COST_JOINTS]
    sq = (run.act_force[w][:, cost_act] ** 2).sum(axis=1)
    n = sim.rail.n_period
    prev = run.act_force[w.start - n : w.start][:, cost_act] if w.start >= n else None
    tds = _touchdowns(run, n)
    bouts = stance_bouts(run.stance, n)[w]
    left = [t for t in tds if t["foot"] == "left"]
    right = [t for t in tds if t["foot"] == "right"]
    stride_len = stride_dur = width = math.nan
    if (pair := stride_pair(left, n)) is not None:
        a, b = (np.array(t["toe"]) for t in pair)
        stride_len = float(np.linalg.norm((b - a)[:2]) * 1e3)
        stride_dur = (pair[1]["step"] - pair[0]["step"]) * sim.dt * 1e3
    if left and right:
        width = abs(left[-1]["toe"][1] - right[-1]["toe"][1]) * 1e3
    rel = run.toe[w, 0] - run.pelvis[w]
    head_z = run.origin[w][:, 2]
    v = run.com_vel[w]
    end = {"z_mm": 1e3 * (z[-1] - z[0]), "roll_deg": math.degrees(roll[-1] - roll[0])}
    end["pitch_deg"] = math.degrees(pitch[-1] - pitch[0])
    end["speed_m_s"] = float(np.linalg.norm(v[-1, :2]) - np.linalg.norm(v[0, :2]))
    return {
        "speed_m_s": float(np.linalg.norm(v[:, :2].mean(axis=0))),
        "stride_length_mm": stride_len,
        "stride_width_mm": width,
        "stride_duration_ms": stride_dur,
        "stride_frequency_hz": 1e3 / stride_dur if stride_dur > 0 else math.nan,
        "duty_factor": float(bouts[:, 0].mean()),
        "flight_share": float((~bouts.any(axis=1)).mean()),
        "contact_share": float(run.stance[w][:, 0].mean()),
        "hip_height_mm": float(head_z.mean() * 1e3),
        "tiptoe_extent_mm": {ax: float(np.ptp(rel[:, i]) * 1e3) for i, ax in enumerate("xyz")},
        "cost_eq21": float(sq.mean()),
        "cost_previous_period": float((prev**2).sum(axis=1).mean()) if prev is not None else None,
        "trunk_excursion": {
            "height_mm": float(np.ptp(head_z) * 1e3),
            "roll_deg": float(np.degrees(np.ptp(roll))),
            "pitch_deg": float(np.degrees(np.ptp(pitch))),
        },
        "periodicity_error": end,
        "touchdowns": tds[-4:],
        "steps_run": len(run.t),
        "fell": run.fell_at is not None,
        "mujoco_warnings": run.warnings,
        "timestep_s": sim.dt,
        "wall_s": run.wall_s,
    }


def unaided(sim: FreeSim, params: GaitParams, periods: int = UNAIDED_PERIODS) -> dict:
    """The same gait with the residual servos taken away: how many strides the lizard keeps.

    A stride is kept while, period after period from the start, each hind foot has a stance
    and the lizard has not fallen; ``periods_up`` is how long it ran before falling (it may
    fly without a stride: a gait that launches the body keeps no stride).
    """
    return unaided_record(sim, sim.run(params, residual_scale=0.0, periods=periods), periods)


def unaided_record(sim: FreeSim, run: FreeRun, periods: int) -> dict:
    """:func:`unaided`'s record of a run of ``periods`` periods with no residual servo."""
    n = sim.rail.n_period
    return {
        "periods_run": periods,
        "strides_kept": strides_kept(run, n),
        "periods_up": len(run.t) / n,
        "fell": run.fell_at is not None,
        "fall_reason": run.fall_reason,
        "peak_height_mm": float(run.com[:, 2].max() * 1e3),
    }


def strides_kept(run: FreeRun, n_period: int) -> int:
    """Whole periods from the start in each of which both hind feet have a stance."""
    bouts = stance_bouts(run.stance, n_period)
    kept = 0
    for k in range(len(run.t) // n_period):
        if not bouts[k * n_period : (k + 1) * n_period].any(axis=0).all():
            break
        kept += 1
    return kept


def by_period(sim: FreeSim, run) -> list[dict]:
    """Each whole period of a run: the feet's vertical impulse over m g T and the mean speed."""
    n, bw = sim.rail.n_period, body_weight(sim)
    out = []
    for k in range(len(run.t) // n):
        w = slice(k * n, (k + 1) * n)
        out.append(
            {
                "period": k + 1,
                "feet_impulse_over_mgT": _feet_impulse(sim, run, w, bw)[1],
                "speed_m_s": float(np.linalg.norm(run.com_vel[w][:, :2].mean(axis=0))),
            }
        )
    return out


#: Periods of the longer run that shows whether a gait's measured period has settled, how far
#: (share of m g T) the feet's impulse may move from the measured period's to its last, and
#: by how much (m/s) a settled stride's speed may still change over its last period.
SETTLE_PERIODS = 20
SETTLE_TOL = 0.01
SETTLE_SPEED_M_S = 0.005


def has_moved(settled_rec: dict, measured_share: float) -> bool:
    """Whether a :func:`settled` run's feet carry another share of m g T than the measured one."""
    return abs(settled_rec["feet_impulse_over_mgT"] - measured_share) > SETTLE_TOL


def settled(sim: FreeSim, params: GaitParams, periods: int = SETTLE_PERIODS) -> dict:
    """The gait run ``periods`` with the residual servos at full gains: its last period."""
    run = sim.run(params, residual_scale=1.0, periods=periods)
    out = {"periods": periods, "fell": run.fell_at is not None}
    if run.fell_at is None:
        out.update(by_period(sim, run)[-1])
        del out["period"]
    return out


def run_free_gait(
    params: GaitParams,
    *,
    preset: str | None,
    sim: FreeSim,
    residual_scale: float = defaults.FREE_RESIDUAL_SCALE,
    out_dir: Path | OutputSet | None = None,
    figures: bool = True,
    command: list[str] | None = None,
) -> dict:
    """Run one gait on the free trunk; write ``gait.json``, ``series.npz`` and figures.

    A folder gets them as one committed set (``gait.json`` last); an
    :class:`~lizard_mj.outputs.OutputSet` gets them staged, for its owner to commit.

    Raises:
        LizardInputError: the gait falls over (one line: when and why).
    """
    run = sim.run(params, residual_scale=residual_scale)
    if run.fell_at is not None:
        raise LizardInputError(
            f"the gait falls over on the free trunk at t = {run.fell_at * sim.dt:.4f} s "
            f"({run.fell_at / sim.rail.n_period:.2f} periods): {run.fall_reason} "
            f"(fall bound {defaults.FREE_FALL_TILT_DEG:g} deg); more --residuals hold it"
        )
    metrics = measure(sim, run)
    rec = {
        **metrics,
        "trunk": "free",
        "preset": preset,
        "residual_scale": residual_scale,
        "residuals": residuals(sim, run),
        "ground": ground(sim, run),
        "without_residuals": unaided(sim, params),
        "params": params.as_dict(),
        "params_order": list(PARAM_NAMES if params.period_s is None else FREE_PERIOD_NAMES),
        "morphology": sim.morph.as_dict(),
        "config": {
            "period_s": sim.rail.cfg.period,
            "periods": sim.periods,
            "start": "the rail model's periodic state of the same gait",
            "ground": {**defaults.FREE_GROUND, "mu": sim.mu, "timeconst_s": sim.contact_timeconst},
            "fall_tilt_deg": defaults.FREE_FALL_TILT_DEG,
            "stance": sim.stance.as_dict(),
            "free_yaw": sim.free_yaw,
        },
        "versions": versions(),
        "command": command if command is not None else sys.argv,
    }
    rows = table5_rows(metrics)
    rec["table5"] = [{"label": r["quantity"], **r} for r in rows]
    rec["table5_within_2sd"] = sum(r["within_2sd"] for r in rows)
    if isinstance(out_dir, OutputSet):  # part of the caller's set: it commits
        _stage(out_dir, sim, run, rec, preset, figures)
    elif out_dir is not None:
        Path(out_dir).mkdir(parents=True, exist_ok=True)
        with OutputSet(out_dir) as out:
            _stage(out, sim, run, rec, preset, figures)
            out.commit(last=["gait.json"])
    return rec


def _stage(out: OutputSet, sim: FreeSim, run: FreeRun, rec: dict, preset, figures: bool) -> None:
    """``series.npz``, ``stance_grf.png`` and ``gait.json`` (which describes them) into ``out``."""
    w = run.window
    np.savez_compressed(
        out.path("series.npz"),
        t_s=run.t[w],
        qpos=run.qpos[w],
        grf_N=run.grf[w],
        foot_moment_Nm=run.foot_moment[w],
        stance=run.stance[w],
        actuator_force=run.act_force[w],
        com_m=run.com[w],
        toe_m=run.toe[w],
    )
    if figures:
        from lizard_mj.biomech import figures as fig

        fig.stance_grf(sim, _Windowed(run), out.path("stance_grf.png"), title=preset or "")
    out.write_json("gait.json", rec)


class _Windowed:
    """A free run seen as :func:`~lizard_mj.biomech.figures.stance_grf` reads a rail run."""

    def __init__(self, run: FreeRun):
        w = run.window
        self.window = slice(0, w.stop - w.start)
        self.stance, self.com_vel, self.grf = run.stance[w], run.com_vel[w], run.grf[w]
