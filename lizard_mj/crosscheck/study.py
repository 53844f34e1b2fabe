"""``lizard-mj crosscheck``: our model beside the authors' code, gait by gait.

For each gait: their RunLizard.m under Octave (:mod:`.authors_run`), then on our side

* **kinematics**: their stance and flight rules on our model's kinematics
  (:func:`.compare.sliding_pin`) against their joint points J1..J20, stance flags, ground
  height and centre of mass, step by step; the Table 5 quantities of theirs, of that replica,
  of our no-slip kinematic reference and of our forward MuJoCo run;
* **inertia**: their joint-space inertia A (A1Mat..A15Mat) and gravity vector g against
  MuJoCo's, written in their coordinates, at postures of their run;
* **torques**: over a window of steps, their Tor against their own rules evaluated on MuJoCo's
  dynamics (flight: :func:`.dynamics.flight_torques`; stance:
  :func:`.dynamics.stance_torques`), with the conditioning of their stance projection.

The morphology is the authors' code's (``authors-code``), with box segments and no ankle
armature for the dynamics (what their matrices hold); the kinematics do not depend on either.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import mujoco
import numpy as np

from lizard_mj.biomech.gait import GaitConfig, GaitParams, preset
from lizard_mj.biomech.model import MORPHOLOGIES, compile_model
from lizard_mj.crosscheck import authors_run, compare, dynamics, slips
from lizard_mj.crosscheck.compare import STRIDE_METRICS
from lizard_mj.crosscheck.report import figures, markdown
from lizard_mj.errors import LizardInputError

THEIR_STEPS, THEIR_PERIODS = authors_run.THEIR_STEPS, authors_run.THEIR_PERIODS


def default_gaits() -> list[tuple[str, GaitParams]]:
    """The published gait, our optimum and three variations of the published gait.

    ``authors-body-still``: waist and tail amplitudes 2 deg (Fig 13's first point);
    ``authors-body-40``: both 40 deg (Fig 13's last point); ``authors-long-legs``: the hip z,
    hip y and knee amplitudes 1.2 times the published ones.
    """
    a = preset("authors")
    d2, d40 = math.radians(2.0), math.radians(40.0)
    still = dataclasses.replace(a, waist_amplitude=d2, tail_amplitude=-d2)
    big = dataclasses.replace(a, waist_amplitude=d40, tail_amplitude=-d40)
    legs = dataclasses.replace(
        a,
        hip_z_amplitude=1.2 * a.hip_z_amplitude,
        hip_y_amplitude=1.2 * a.hip_y_amplitude,
        knee_amplitude=1.2 * a.knee_amplitude,
    )
    return [
        ("authors", a),
        ("optimum", preset("optimum")),
        ("authors-body-still", still),
        ("authors-body-40", big),
        ("authors-long-legs", legs.validate()),
    ]


def parse_window(text: str | None) -> tuple[int, int] | None:
    """``START:STOP`` (their 1-based steps, STOP exclusive) -> (first, last) inclusive."""
    if text is None:
        return None
    try:
        a, b = (int(v) for v in text.split(":"))
    except ValueError:
        n = THEIR_STEPS * THEIR_PERIODS
        raise LizardInputError(
            f"`torque_window` must be START:STOP (their step numbers, 1..{n}), got {text!r}"
        ) from None
    n = THEIR_STEPS * THEIR_PERIODS
    if not (3 <= a < b <= n + 1) or b - a > 400:
        raise LizardInputError(
            f"`torque_window` {text}: need 3 <= START < STOP <= {n + 1} and at most 400 steps "
            "(their torque pass takes about a second a step)"
        )
    return a, b - 1


def _window_around_liftoff(cont: np.ndarray) -> tuple[int, int]:
    """40 steps of the last period around the left foot's lift-off (stance and flight)."""
    n = len(cont)
    last = np.arange(n - THEIR_STEPS, n)
    on = cont[last] == 1
    off = np.flatnonzero(on[:-1] & ~on[1:])
    i = int(last[off[0]]) + 1 if off.size else n - THEIR_STEPS // 2  # 0-based lift-off step
    a = max(3, i - 20 + 1)
    return a, min(n, a + 39)


def _their_kinematics(run: authors_run.AuthorsRun) -> dict:
    a = run.arrays
    return {
        "points": run.points,
        "cont": a["Cont"].astype(int),
        "com": a["Com"].T,
        "ground": float(a["LizHeight"][0]),
        "q": a["q"].T,
    }


def _max_diff(a: np.ndarray, b: np.ndarray, start: int) -> dict:
    d = np.abs(np.asarray(a)[start:] - np.asarray(b)[start:])
    k = np.unravel_index(int(d.argmax()), d.shape)
    return {"max_abs": float(d.max()), "at_step": int(k[0]) + start + 1}


def _metric_rows(theirs: dict, others: dict[str, dict]) -> dict:
    rows = {}
    for key in STRIDE_METRICS:
        t = theirs[key]
        rows[key] = {"authors_code": t}
        for name, m in others.items():
            v = m.get(key, float("nan"))
            rows[key][name] = v
            rows[key][f"{name}_rel_diff"] = (v - t) / abs(t) if t else float("nan")
    for ax in "xyz":
        key = f"tiptoe_extent_{ax}_mm"
        rows[key] = {"authors_code": theirs["tiptoe_extent_mm"][ax]}
        for name, m in others.items():
            ext = m.get("tiptoe_extent_mm")
            rows[key][name] = ext[ax] if ext else float("nan")
    return rows


def _torque_check(model: mujoco.MjModel, run: authors_run.AuthorsRun) -> dict:
    a = run.arrays
    q, dq, d2q, tor, frc = a["q"].T, a["dq"].T, a["d2q"].T, a["Tor"].T, a["For"].T
    cont = a["Cont"].astype(int)
    first, last = run.window
    data = mujoco.MjData(model)
    rows = []
    ours = np.zeros((last - first + 1, 33))
    for k, step in enumerate(range(first, last + 1)):
        i = step - 1
        dyn = dynamics.dynamics_in_their_coordinates(model, q[i], dq[i], data)
        if cont[i] == 0:
            tau, _ = dynamics.flight_torques(dyn, d2q[i])
            reaction, cond = None, None
        else:
            side = "left" if cont[i] == 1 else "right"
            Jc, jdqd = dynamics.contact_jacobian(model, dyn, side, data)
            tau, reaction, sv = dynamics.stance_torques(dyn, d2q[i], Jc, jdqd)
            cond = {"rank_tol_1e-9": int((sv > 1e-9 * sv[0]).sum()), "smallest_sv": float(sv[-1])}
        ours[k] = tau
        theirs = tor[i]
        peak = float(np.abs(theirs[3:]).max())
        diff = np.abs(tau - theirs)
        row = {
            "step": step,
            "phase": "flight" if cont[i] == 0 else "stance",
            "their_peak_Nm": peak,
            "max_abs_diff_Nm": float(diff[3:].max()),
            "max_rel_diff": float(diff[3:].max() / peak) if peak else float("nan"),
            "worst_joint": compare.THEIR_JOINTS[3 + int(diff[3:].argmax())],
            "their_virtual_max": float(np.abs(theirs[:3]).max()),
        }
        if reaction is not None:
            row["their_reaction"] = [float(v) for v in frc[i, :6]]
            row["our_reaction"] = [float(v) for v in reaction]
            row["projection"] = cond
        rows.append(row)
    flight = [r for r in rows if r["phase"] == "flight"]
    stance = [r for r in rows if r["phase"] == "stance"]

    def worst(rs):
        return max(rs, key=lambda r: r["max_rel_diff"]) if rs else None

    return {
        "window": [first, last],
        "steps": rows,
        "flight_max_rel_diff": worst(flight)["max_rel_diff"] if flight else None,
        "stance_max_rel_diff": worst(stance)["max_rel_diff"] if stance else None,
        "flight_worst": worst(flight),
        "stance_worst": worst(stance),
        "series": {"theirs": tor[first - 1 : last], "ours": ours},
    }


def _inertia_check(model: mujoco.MjModel, q: np.ndarray, steps: list[int], mats: dict) -> dict:
    """MuJoCo's A and g in their coordinates against theirs (``mats``) at ``q[steps]``."""
    out = {"steps": [s + 1 for s in steps], "A_max_scaled_diff": 0.0, "g_max_rel_diff": 0.0}
    worst = None
    data = mujoco.MjData(model)
    for k, s in enumerate(steps):
        dyn = dynamics.dynamics_in_their_coordinates(model, q[s], np.zeros(33), data)
        A, At = dyn["A"], mats["A"][k]
        g, gt = dyn["gravity"], mats["g"][k]
        scale = np.sqrt(np.outer(np.diag(At), np.diag(At)))
        R = np.abs(A - At) / scale
        r, c = np.unravel_index(int(R.argmax()), R.shape)
        if R.max() > out["A_max_scaled_diff"]:
            out["A_max_scaled_diff"] = float(R.max())
            worst = {
                "row": compare.THEIR_JOINTS[r],
                "col": compare.THEIR_JOINTS[c],
                "ours": float(A[r, c]),
                "theirs": float(At[r, c]),
                "step": s + 1,
            }
        out["g_max_rel_diff"] = max(
            out["g_max_rel_diff"], float(np.abs(g - gt).max() / np.abs(gt).max())
        )
        diag = np.abs(np.diag(A) - np.diag(At)) / np.diag(At)
        out.setdefault("diag_rel_diff", {})
        out.setdefault("diag_theirs_minus_ours", {})
        for j, v in enumerate(diag):
            name = compare.THEIR_JOINTS[j]
            if v >= out["diag_rel_diff"].get(name, -1.0):
                out["diag_rel_diff"][name] = float(v)
                out["diag_theirs_minus_ours"][name] = float(At[j, j] - A[j, j])
    out["A_worst"] = worst
    return out


def crosscheck_gait(
    repo: Path, name: str, params: GaitParams, window: tuple[int, int] | None, progress=None
) -> dict:
    """Everything the cross-check compares for one gait (see the module docstring)."""
    from lizard_mj.biomech.kinematic_stance import kinematic_stride, sliding_pin
    from lizard_mj.biomech.sim import GaitSim
    from lizard_mj.biomech.study import measure

    cfg = GaitConfig()
    morph = MORPHOLOGIES["authors-code"]
    dt = cfg.period / THEIR_STEPS
    model = compile_model(morph)
    foot = morph.link("hind_foot")[0]
    replica = compare.sliding_pin(
        model,
        compare.their_plan(params, cfg, THEIR_STEPS),
        foot,
        cfg.hind_ankle_angle,
        THEIR_PERIODS,
    )
    if window is None:  # the replica's contact flags are theirs (checked below)
        window = _window_around_liftoff(replica["cont"])
    run = authors_run.run_authors(
        repo, params.vector(), periods=THEIR_PERIODS, window=window, progress=progress
    )
    theirs = _their_kinematics(run)
    start = 2  # their first two steps are drawn with the yaw of the step before
    kinematics = {
        "points_J1_J20_m": _max_diff(replica["points"], theirs["points"], start),
        "com_m": _max_diff(replica["com"], theirs["com"], start),
        "q": _max_diff(replica["q"], theirs["q"], start),
        "stance_flag_mismatches": int((replica["cont"] != theirs["cont"]).sum()),
        "ground_height_m": abs(replica["ground"] - theirs["ground"]),
    }
    m_theirs = compare.gait_metrics(
        theirs["points"], theirs["cont"], theirs["com"], theirs["ground"], THEIR_STEPS, dt
    )
    m_replica = compare.gait_metrics(
        replica["points"], replica["cont"], replica["com"], replica["ground"], THEIR_STEPS, dt
    )
    sim = GaitSim(morph, cfg)
    fwd = sim.run(params)
    ours = measure(sim, fwd)
    plan = fwd.plan
    fwd_m = {
        "stride_length_mm": ours["stride_length_mm"],
        "speed_m_s": ours["speed_m_s"],
        "stride_width_mm": ours["stride_width_mm"],
        "duty_factor": ours["duty_factor"],
        "both_feet_up": float((~plan.stance.any(axis=1)).mean()),
        "hip_height_mm": ours["hip_height_mm"],
        "tiptoe_extent_mm": ours["tiptoe_extent_mm"],
    }
    nosl = {
        "stride_length_mm": ours["kinematic_stride_length_mm"],
        "speed_m_s": ours["kinematic_speed_m_s"],
    }
    # Our kinematic reference with the authors' sliding pin, on our own plan at their step.
    sim_k = GaitSim(morph, dataclasses.replace(cfg, periods=THEIR_PERIODS), timestep=dt)
    plan_k = sim_k.plan(params)
    slid = kinematic_stride(sim_k, plan_k, pin="sliding")
    kinematics["our_plan_sliding_pin_flag_mismatches"] = int(
        (sliding_pin(sim_k, plan_k, THEIR_PERIODS)["cont"] != theirs["cont"]).sum()
    )
    slide_theirs = compare.toe_slide(theirs["points"], theirs["cont"], dt)
    slide_replica = compare.toe_slide(replica["points"], replica["cont"], dt)
    dyn_model = compile_model(dataclasses.replace(morph, segment_shape="box"))
    dyn_model.dof_armature[:] = 0.0  # their matrices have none
    cyl_model = model  # the replica is done with it: kinematics do not read the armature
    cyl_model.dof_armature[:] = 0.0
    torques = _torque_check(dyn_model, run)
    torques_cyl = _torque_check(cyl_model, run)
    # Their matrices at four postures of the last period, once for both segment shapes.
    steps = [len(theirs["q"]) - THEIR_STEPS + k for k in (0, 250, 500, 750)]
    mats = authors_run.octave_matrices(repo, theirs["q"][steps], authors_run.read_morphology(repo))
    inertia = _inertia_check(dyn_model, theirs["q"], steps, mats)
    inertia_cyl = _inertia_check(cyl_model, theirs["q"], steps, mats)
    femur_model = slips.their_femur_inertia(
        compile_model(dataclasses.replace(morph, segment_shape="box")), morph
    )
    femur_model.dof_armature[:] = 0.0
    inertia_femur = _inertia_check(femur_model, theirs["q"], steps, mats)
    # their femur term and their feet turning with the legs
    slips_model = slips.their_slips_model(morph)
    inertia_slips = _inertia_check(slips_model, theirs["q"], steps, mats)
    torques_slips = _torque_check(slips_model, run)
    series = torques.pop("series")
    torques_cyl.pop("series")
    torques_slips.pop("series")
    return {
        "gait": name,
        "params": params.as_dict(),
        "octave_seconds": run.seconds,
        "kinematics": kinematics,
        "metrics": _metric_rows(
            m_theirs,
            {
                "our_sliding_replica": m_replica,
                "our_sliding_pin_reference": slid,
                "our_no_slip_reference": nosl,
                "our_forward_model": fwd_m,
            },
        ),
        "toe_slide": {
            "authors_code": slide_theirs,
            "our_sliding_replica": slide_replica,
            "our_forward_model_max_mm": ours["toe_slip_mm_max"],
        },
        "inertia_box": inertia,
        "inertia_cylinder": inertia_cyl,
        "inertia_box_their_femur_axis": inertia_femur,
        "inertia_box_their_slips": inertia_slips,
        "torques_box": torques,
        "torques_box_their_slips": torques_slips,
        "torques_cylinder": torques_cyl,
        "_figures": {
            "theirs": theirs,
            "replica": replica,
            "forward": fwd,
            "sim": sim,
            "torque_series": series,
            "window": torques["window"],
        },
    }


def repo_commit(repo: Path) -> str | None:
    """The snapshot's git commit, when the folder is a git checkout."""
    import subprocess

    try:
        out = subprocess.run(
            ["git", "-C", str(repo), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None


def run_crosscheck(
    repo: Path,
    gaits: list[tuple[str, GaitParams]],
    out,
    window: tuple[int, int] | None,
    command: list[str],
    progress: bool = True,
    fig10_table: Path | None = None,
) -> dict:
    """Cross-check every gait into the output set ``out`` (:class:`~lizard_mj.outputs.OutputSet`).

    Stages ``crosscheck.md``, the figures and ``crosscheck.json`` (the owner commits it last).
    ``fig10_table``: a ``sweep fig10`` table compared with their Fig 10 spreadsheets
    (:mod:`.fig10`, no Octave needed): ``fig10`` in the record, ``fig10_vs_authors.png``.
    """
    from tqdm import tqdm

    from lizard_mj.records import versions

    records = []
    total = THEIR_STEPS * THEIR_PERIODS
    for name, params in gaits:
        bar = tqdm(total=total, desc=f"authors' code: {name}", unit="step", disable=not progress)

        def step(i, bar=bar):
            bar.update(i - bar.n)

        try:
            rec = crosscheck_gait(repo, name, params, window, progress=step)
        finally:
            bar.close()
        safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in name)
        figures(rec, out.path(f"toe_paths_{safe}.png"), out.path(f"torques_{safe}.png"))
        rec.pop("_figures")
        records.append(rec)
    commit = repo_commit(repo)
    extra_md, fig10_rec = "", None
    if fig10_table is not None:
        from lizard_mj.crosscheck import fig10

        rows = fig10.read_our_table(fig10_table)
        panels = fig10.read_authors_fig10(repo)
        fig10_rec = {"table": str(fig10_table), **fig10.compare(rows, panels)}
        fig10.figure(rows, panels, fig10_rec, out.path("fig10_vs_authors.png"))
        extra_md = "\n" + fig10.markdown(fig10_rec, fig10_table.name)
    doc = {
        "gaits": records,
        "fig10": fig10_rec,
        "authors_repo": str(repo),
        "authors_commit": commit,
        "morphology": MORPHOLOGIES["authors-code"].as_dict(),
        "their_steps_per_period": THEIR_STEPS,
        "their_periods": THEIR_PERIODS,
        "versions": versions(),
        "command": command,
    }
    if records:
        md = markdown(records, commit)
    else:  # the Fig 10 comparison alone
        md = (
            "# Fig 10: ours against the authors' data\n\nWritten by `lizard-mj crosscheck "
            f"--no-gaits --fig10 TABLE` (their repository at {commit or 'an unknown commit'}); "
            "the table made by `lizard-mj sweep fig10 --resolution 8 --amplitudes 0 10 20 30 "
            "--out DIR` (their grid: a zero first amplitude, see below) or any even resolution "
            "dividing 40.\n"
        )
    out.write_text("crosscheck.md", md + extra_md)
    out.write_json("crosscheck.json", doc)
    return doc
