"""Gait search, sweeps and their engines : physics first, then plumbing that can fail."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from lizard_mj.biomech import gait, optimize, parallel, sim, study, sweeps
from lizard_mj.biomech.model import compile_model
from lizard_mj.cli import main
from lizard_mj.errors import LizardInputError
from lizard_mj.store import ResultStore, read_parts

ROOT = Path(__file__).resolve().parent.parent
AUTHORS = gait.preset("authors").vector()


def _points(n: int, seed: int = 0, scale: float = 0.05) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [AUTHORS + rng.normal(0.0, scale, 9) for _ in range(n)]


@pytest.fixture(scope="module")
def gs():
    return sim.GaitSim()


def _settled(gs, p: gait.GaitParams, periods: int = 6) -> tuple[float, float]:
    """Eq 21 cost and mean speed of the last of ``periods`` periods of one long run."""
    plan = gs.plan(p)
    n = gs.n_period
    fw = gs.forward(plan, periods * n)
    a = (periods - 1) * n
    acting = gs._acting(fw.start[a:], fw.after[a:], fw.sensor[a:], fw.stance[a:])[2]
    vel = gs.layout.sensor(fw.sensor[a:], "com_vel")[:, :2].mean(axis=0)
    return float((acting[:, gs.layout.cost_cols] ** 2).sum(axis=1).mean()), float(
        np.linalg.norm(vel)
    )


def test_evaluate_is_the_settled_runs_cost(gs):
    """The search's evaluation costs what the last of six periods does, to 0.1 %.

    On a fixed set: the authors' and optimum presets, two perturbed gaits, one with a period
    of its own, and a Fig 10 point at the sweep's step. Measured (experiments/
    window_accuracy.py): within 5.7e-4 over 37 gaits, the rule it replaced 2.1e-3.
    """
    fig10 = sweeps.fig10_points(sweeps.FIG10_AMPLITUDES_DEG, sweeps.FIG10_RESOLUTION)[4321]
    cases = [
        (gs, AUTHORS),
        (gs, gait.preset("optimum").vector()),
        *((gs, x) for x in _points(2, seed=3)),
        (gs, np.r_[_points(1, seed=4)[0], 0.045]),
        (sim.GaitSim(timestep=2e-5), sweeps.fig10_vector(AUTHORS, fig10)),
    ]
    for s, x in cases:
        p = gait.GaitParams.from_vector(x)
        fast = s.evaluate(p)
        cost, speed = _settled(s, p)
        assert fast["cost_eq21"] == pytest.approx(cost, rel=1e-3)
        assert fast["speed_m_s"] == pytest.approx(speed, rel=1e-3)
        assert fast["steps"] < 2.5 * s.n_period  # the 4-period run's steps: 4 periods


def test_evaluation_window_halves_a_mirror_symmetric_gait(gs):
    """The window is half a period where the gait is mirrored (Table 3), a whole one where not.

    The settled run's two half periods cost the same (the mirror symmetry the half window
    rests on), and the run starts in the left foot's stance, one step before lift-off.
    """
    from lizard_mj.biomech import window

    assert gs.symmetric
    plan = gs.plan(gait.preset("authors"))
    w = gs.eval_window(plan)
    assert w.half and w.unit == gs.n_period // 2
    assert plan.stance[w.start, 0] and not plan.stance[(w.start + 1) % gs.n_period, 0]
    assert w.plan.stance[w.first].any() and not w.plan.stance[w.first - 1].any()
    n = gs.n_period
    fw = gs.forward(plan, 6 * n)
    halves = []
    for a in (5 * n, 5 * n + n // 2):
        b = a + n // 2
        acting = gs._acting(fw.start[a:b], fw.after[a:b], fw.sensor[a:b], fw.stance[a:b])[2]
        halves.append(float((acting[:, gs.layout.cost_cols] ** 2).sum(axis=1).mean()))
    assert halves[0] == pytest.approx(halves[1], rel=1e-5)  # measured 3e-6
    lopsided = gs.model.body_mass.copy()
    try:
        gs.model.body_mass[gs.model.body("hind_left_foot").id] *= 1.01
        assert not window.mirror_symmetric(gs.model)
    finally:
        gs.model.body_mass[:] = lopsided
    assert not window.measure_window(plan, symmetric=False).half


def test_evaluation_does_not_depend_on_what_ran_before(gs):
    x = _points(1, seed=5)[0]
    first = gs.evaluate(gait.GaitParams.from_vector(x))
    other = sim.GaitSim()
    for y in _points(3, seed=9, scale=0.15):
        try:
            other.evaluate(gait.GaitParams.from_vector(y))
        except LizardInputError:
            pass
    assert other.evaluate(gait.GaitParams.from_vector(x)) == first


def test_a_plan_reused_from_the_last_is_the_plan_computed_whole(gs, monkeypatch):
    """A gait that differs from the last only in its tail reuses its legs: the same numbers.

    One whose fore legs move as the last one's (its hind legs changed) reuses their ankle
    angles; the waist moves the trunk's yaw (q3 = pelvis yaw - waist) and so the fore legs,
    and the period their rates: those compute them again. Its
    evaluation window is rolled to the run's start only when run: a warm start's window (from
    the first touch-down) is the plan begun at that step.
    """
    from lizard_mj.biomech import plan as bplan
    from lizard_mj.biomech import window

    asked = []
    frames = bplan.leg_frames
    monkeypatch.setattr(bplan, "leg_frames", lambda *a: asked.append(a[3]) or frames(*a))
    base = gait.preset("authors")
    tail = gait.GaitParams.from_vector([*AUTHORS[:3], AUTHORS[3] + 0.7, *AUTHORS[4:]])
    waist = gait.GaitParams.from_vector([AUTHORS[0], AUTHORS[1] + 0.4, *AUTHORS[2:]])
    hip = gait.GaitParams.from_vector([*AUTHORS[:4], AUTHORS[4] * 0.9, *AUTHORS[5:]])
    period = base.with_period(0.027)
    cases = ((tail, []), (waist, [bplan.LEGS]), (hip, [bplan.HIND]), (period, [bplan.LEGS]))
    for p, legs in cases:
        gs.plan(base)
        asked.clear()
        reused = gs.plan(p)  # the tail: from the memo; the others: legs computed again
        assert asked == legs
        gs.forget_plans()
        whole = gs.plan(p)
        for k in ("q", "qd", "stance", "swing_toe_z"):
            assert np.array_equal(getattr(reused, k), getattr(whole, k)), k
        assert reused.ground == whole.ground
    q_tail = gs.plan(tail).q[:, gs.layout.hinge_names.index("tail")]
    assert not np.array_equal(q_tail, gs.plan(base).q[:, gs.layout.hinge_names.index("tail")])
    plan = gs.plan(base)
    w = gs.eval_window(plan)
    warm = w.from_first_landing()
    assert np.array_equal(w.plan.q, window.rolled(plan, w.start).q)
    assert np.array_equal(warm.plan.q, window.rolled(plan, w.start + w.first).q)
    assert warm.first == 0 and warm.stance_at(0).any() and not warm.stance_at(-1).any()


def test_contact_switches_and_servo_inputs_from_one_period(gs):
    """The run's switch steps, found on one period of the plan, are the tiled plan's.

    And the servos' inputs, with each servo on its own hinge, are the planned angles and
    rates as the general product gives them.
    """
    plan = gs.plan(gait.preset("authors"))
    nstep = 3 * gs.n_period + 123
    fw = gs.forward(plan, nstep)
    tiled = np.tile(plan.stance, (4, 1))[:nstep]
    expect = np.flatnonzero(np.any(tiled[1:] != tiled[:-1], axis=1)) + 1
    got = np.flatnonzero(np.any(fw.stance[1:] != fw.stance[:-1], axis=1)) + 1
    assert np.array_equal(got, expect) and len(got) >= 6
    before = np.vstack([np.zeros((1, 2), bool), tiled[:-1]])
    landings = [(int(k), i) for k, i in zip(*np.nonzero(tiled & ~before), strict=True)]
    assert [(td["step"], ("left", "right").index(td["foot"])) for td in fw.touchdowns] == landings
    lay = gs.layout
    assert lay.act_identity
    general = plan.q @ lay.act_map.T + lay.servo_lead * (plan.qd @ lay.act_map.T)
    ctrl = fw.control[: gs.n_period, : gs.model.nu]
    assert np.array_equal(ctrl, general)


def test_results_do_not_depend_on_the_thread_count():
    """1 and 2 threads give the same bits: the inverse pass (blocks fed while the forward
    run steps) and the threads backend's evaluations."""
    p = gait.preset("authors")
    one, two = sim.GaitSim(nthread=1).run(p), sim.GaitSim(nthread=2).run(p)
    for name in ("qfrc_inverse", "tau", "grm", "grf", "foot_moment", "qpos", "qacc"):
        assert np.array_equal(getattr(one, name), getattr(two, name)), name
    xs = _points(3, seed=21)
    spec = parallel.EvalSpec(timestep=2e-5)
    with parallel.Evaluator(spec, "threads", workers=1) as e1:
        r1 = e1.map(xs)
    with parallel.Evaluator(spec, "threads", workers=2) as e2:
        r2 = e2.map(xs)
    assert repr(r1) == repr(r2)


def test_backends_agree_bit_for_bit():
    """serial, threads, processes and a local Ray instance give identical results."""
    pytest.importorskip("ray")
    xs = [*_points(5, seed=11), AUTHORS + np.r_[0, 0, 0, 0, 0, 0, 0.8, 0, 0]]  # last: fails
    spec = parallel.EvalSpec()
    results = {}
    for backend in parallel.BACKENDS:
        with parallel.Evaluator(spec, backend, workers=2) as ev:
            results[backend] = ev.map(xs)
    ref = results["serial"]
    assert not ref[-1]["ok"] and "range" in ref[-1]["error"]
    assert sum(r["ok"] for r in ref) == 5
    for backend, res in results.items():  # repr of a float is exact: bit for bit, NaN too
        assert json.dumps(res) == json.dumps(ref), backend


def test_evaluator_rejects_bad_settings():
    with pytest.raises(LizardInputError, match="unknown backend"):
        parallel.Evaluator(parallel.EvalSpec(), "gpu")
    with pytest.raises(LizardInputError, match="workers"):
        parallel.Evaluator(parallel.EvalSpec(), "threads", workers=0)
    with pytest.raises(LizardInputError, match="`address` is for `backend` ray"):
        parallel.Evaluator(parallel.EvalSpec(), "threads", address="ray://x:1")
    with (
        parallel.Evaluator(parallel.EvalSpec(), "serial") as ev,
        pytest.raises(LizardInputError, match="need 9"),
    ):
        ev.map([[0.1, 0.2]])


def test_speed_penalty_and_failed_gaits():
    hold = optimize.SpeedHold(target=4.0, tol=0.05, weight=100.0)
    assert hold.penalty(4.04) == 0.0
    assert hold.penalty(4.55) == pytest.approx(100.0 * 0.5**2)
    assert hold.penalty(3.45) == pytest.approx(100.0 * 0.5**2)
    assert optimize.SpeedHold(tol=math.inf).penalty(9.0) == 0.0
    ok = {"ok": True, "cost_eq21": 0.3, "speed_m_s": 4.0}
    assert optimize.objective(ok, hold) == 0.3
    assert optimize.objective({"ok": False}, hold) == optimize.FAIL_COST
    with pytest.raises(LizardInputError, match="`speed`"):
        optimize.SpeedHold(target=-1.0).validate()


def test_bounds_come_from_the_joint_ranges():
    m = compile_model()
    lo, hi = optimize.param_bounds(m)
    assert np.all(lo <= AUTHORS) and np.all(AUTHORS <= hi)
    waist = m.jnt_range[m.joint("waist").id]
    assert hi[0] == pytest.approx(min(waist[1], math.pi / 2))
    hip_x = m.jnt_range[m.joint("hind_left_hip_x").id]
    assert hi[6] == pytest.approx(hip_x[1] / 2)  # the hip x angle spans [0, 2 a]


def test_cmaes_beats_the_authors_and_is_seeded():
    """A short CMA-ES already finds a cheaper gait at the held speed; a seed repeats it."""
    b = optimize.param_bounds(compile_model())
    hold = optimize.SpeedHold()
    with parallel.Evaluator(parallel.EvalSpec(), "threads", workers=2) as ev:
        authors = optimize.objective(ev.map([AUTHORS])[0], hold)
        r1 = optimize.cmaes(ev, AUTHORS, bounds=b, budget=60, seed=3, hold=hold)
        r2 = optimize.cmaes(ev, AUTHORS, bounds=b, budget=60, seed=3, hold=hold)
    assert r1.f < authors
    assert abs(r1.result["speed_m_s"] - 4.0) <= hold.tol + 0.05
    assert r1.evaluations <= 60
    assert [h["best_f"] for h in r1.history] == [h["best_f"] for h in r2.history]
    assert np.array_equal(r1.x, r2.x)
    best = [h["best_f"] for h in r1.history]
    assert best == sorted(best, reverse=True)  # the best so far never gets worse
    # The optimum, run in full (4 periods, mj_inverse), costs what the search said.
    gs = sim.GaitSim()
    full = study.measure(gs, gs.run(gait.GaitParams.from_vector(r1.x)))
    assert full["cost_eq21"] == pytest.approx(r1.result["cost_eq21"], rel=2e-3)


def test_fig10_points_and_grid():
    pts = sweeps.fig10_points([10, 40], 4)
    assert len(pts) == 2 * 2 * 4 * 4
    assert [p["index"] for p in pts] == list(range(len(pts)))
    assert {p["waist_phase_rad"] for p in pts} == {k * math.pi / 2 for k in range(4)}
    with pytest.raises(LizardInputError, match="resolution"):
        sweeps.fig10_points([10], 1)
    with pytest.raises(LizardInputError, match="amplitudes"):
        sweeps.fig10_points([90], 4)


def test_store_refuses_to_overwrite_and_checks_settings(tmp_path):
    s = ResultStore(tmp_path, "t", {"settings": {"a": 1}}, match=("settings",))
    s.add({"index": 0, "v": 1.0})
    s.finish()
    with pytest.raises(LizardInputError, match="`resume`"):
        ResultStore(tmp_path, "t", {"settings": {"a": 1}}, match=("settings",))
    with pytest.raises(LizardInputError, match="settings"):
        ResultStore(tmp_path, "t", {"settings": {"a": 2}}, match=("settings",), resume=True)
    again = ResultStore(tmp_path, "t", {"settings": {"a": 1}}, match=("settings",), resume=True)
    assert again.done_indices() == {0}
    meta = pq.read_table(tmp_path / "t.parquet").schema.metadata[b"lizard_mj"]
    assert json.loads(meta)["settings"] == {"a": 1}


def _sweep_cmd(out: Path, *extra: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "lizard_mj.cli",
        "sweep",
        "fig10",
        "--out",
        str(out),
        "--resolution",
        "5",
        "--amplitudes",
        "10",
        "40",
        "--backend",
        "serial",
        "--flush-every",
        "0",
        "--quiet",
        *extra,
    ]


def test_sweep_killed_with_sigkill_resumes_without_recomputing(tmp_path):
    """kill -9 mid-sweep, then --resume: every point once, equal to an uninterrupted run."""
    out = tmp_path / "killed"
    env = {**os.environ, "MUJOCO_GL": "egl"}
    proc = subprocess.Popen(_sweep_cmd(out), cwd=ROOT, env=env)
    parts = out / "fig10.parts"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if parts.exists() and len(list(parts.glob("part-*.parquet"))) >= 15:
            break
        if proc.poll() is not None:
            pytest.fail("the sweep ended before it could be killed")
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (out / "fig10.parquet").exists()
    finished = len(read_parts(out, "fig10"))
    assert 15 <= finished < 100
    # A write that the kill cut short leaves a temporary file: it must not break the resume.
    (parts / "part-999999-1.parquet.tmp").write_bytes(b"PAR1 truncated")
    subprocess.run(_sweep_cmd(out, "--resume"), cwd=ROOT, env=env, check=True)
    summary = json.loads((out / "fig10_summary.json").read_text())
    assert summary["computed"] == 100 - finished
    assert set(summary["versions"]) >= {"lizard_mj", "mujoco", "numpy"}
    assert not list(parts.glob("*.tmp"))
    rows = pq.read_table(out / "fig10.parquet").to_pylist()
    assert [r["index"] for r in rows] == list(range(100))
    # The same sweep uninterrupted, in this process: the same numbers bit for bit.
    ref_out = tmp_path / "clean"
    assert main(_sweep_cmd(ref_out)[3:]) == 0
    ref = pq.read_table(ref_out / "fig10.parquet").to_pylist()
    key = ("cost_eq21", "speed_m_s", "ok", "waist_phase_rad", "tail_phase_rad")
    assert [[r[k] for k in key] for r in rows] == [[r[k] for k in key] for r in ref]
    assert (ref_out / "fig10.png").stat().st_size > 10_000
    # Without --resume a finished sweep is not overwritten.
    assert main(_sweep_cmd(ref_out)[3:]) == 2


FIG13_COLUMNS = [
    "amplitude_deg",
    "stride_length_mm",
    "stride_duration_ms",
    "stride_frequency_hz",
    "duty_factor",
    "period_s",
    "speed_m_s",
    "cost_eq21",
]


def test_fig13_sweep_at_the_held_period(tmp_path):
    rc = main(
        [
            "sweep",
            "fig13",
            "--out",
            str(tmp_path),
            "--amplitudes",
            "10",
            "40",
            "--budget",
            "16",
            "--quiet",
            "--fixed-period",
        ]
    )
    assert rc == 0
    lines = (tmp_path / "fig13.csv").read_text().splitlines()
    assert lines[0].split(",")[: len(FIG13_COLUMNS)] == FIG13_COLUMNS
    assert len(lines) == 3
    rows = pq.read_table(tmp_path / "fig13.parquet").to_pylist()
    for r, a in zip(rows, (10.0, 40.0), strict=True):
        assert r["ok"] and r["pass"] == 1
        assert r["waist_amplitude"] == pytest.approx(math.radians(a))
        assert r["tail_amplitude"] == pytest.approx(-math.radians(a))
        assert r["stride_duration_ms"] == pytest.approx(30.0) and r["period_s"] == 0.03
    assert (tmp_path / "fig13.png").exists()
    summ = json.loads((tmp_path / "fig13_summary.json").read_text())
    assert not summ["free_period"] and summ["passes"] == 1
    assert summ["versions"]["mujoco"] == __import__("mujoco").__version__


def test_fig13_sweep_with_the_period_free(tmp_path, capsys):
    rc = main(
        [
            "sweep",
            "fig13",
            "--out",
            str(tmp_path),
            "--amplitudes",
            "10",
            "25",
            "40",
            "--budget",
            "9",
        ]
    )
    assert rc == 0
    lines = (tmp_path / "fig13.csv").read_text().splitlines()
    head = lines[0].split(",")
    assert head[: len(FIG13_COLUMNS)] == FIG13_COLUMNS and len(lines) == 4
    rows = pq.read_table(tmp_path / "fig13.parquet").to_pylist()
    assert len(rows) == 6 and [r["pass"] for r in rows] == [1, 1, 1, 2, 2, 2]
    assert [r["amplitude_deg"] for r in rows[3:]] == [40.0, 25.0, 10.0]
    kept = sweeps.best_per_amplitude(rows)
    for line, r in zip(lines[1:], kept, strict=True):
        vals = dict(zip(head, line.split(","), strict=True))
        assert float(vals["period_s"]) == r["period_s"]
        assert float(vals["stride_duration_ms"]) == pytest.approx(1e3 * r["period_s"])
        others = [q for q in rows if q["amplitude_deg"] == r["amplitude_deg"] and q["ok"]]
        assert r["objective"] == min(q["objective"] for q in others)
    assert any(r["period_s"] != 0.03 for r in rows)
    summ = json.loads((tmp_path / "fig13_summary.json").read_text())
    assert summ["free_period"] and summ["passes"] == 2 and summ["amplitudes"] == 3
    assert -1.0 <= summ["stride_length_mm"]["rho"] <= 1.0
    assert "Spearman rho" in capsys.readouterr().out


def test_optimize_cli_writes_the_contract_keys(tmp_path, capsys):
    rc = main(
        ["optimize", "--out", str(tmp_path), "--budget", "30", "--seed", "2", "--backend", "serial"]
    )
    assert rc == 0
    rec = json.loads((tmp_path / "optimum.json").read_text())
    for k in (
        "params",
        "cost_eq21",
        "authors_cost_eq21",
        "evaluations",
        "wall_s",
        "seed",
        "history",
        "speed_m_s",
        "speed_hold",
    ):
        assert k in rec, k
    assert set(rec["params"]) == set(gait.PARAM_NAMES)
    assert rec["seed"] == 2 and rec["evaluations"] <= 30
    assert rec["authors_cost_eq21"] == pytest.approx(0.7170, rel=1e-3)
    assert (tmp_path / "convergence.png").exists()
    assert (tmp_path / "gait" / "gait.json").exists()
    assert "optimum: Eq 21 cost" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["optimize", "--budget", "1"], "--budget"),
        (["optimize", "--sigma0", "3"], "--sigma0"),
        (["optimize", "--speed", "-2"], "--speed"),
        (["optimize", "--backend", "threads", "--address", "ray://h:1"], "--address"),
        (["optimize", "--timestep", "7e-6"], "divide the period"),
        (["sweep", "fig10", "--resolution", "1"], "--resolution"),
        (["sweep", "fig13", "--amplitudes", "75"], "amplitudes"),
        (["sweep", "fig13", "--passes", "3"], "--passes"),
        (["sweep", "fig10", "--passes", "2"], "--passes is for sweep fig13 only"),
    ],
)
def test_cli_errors_are_one_line(tmp_path, capsys, argv, message):
    assert main([*argv, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("lizard-mj: error:") and message in err[0]


@pytest.mark.parametrize(
    "address, message",
    [
        ("127.0.0.1:9", "no Ray head answers at 127.0.0.1:9"),
        ("ray://127.0.0.1:9", "no Ray head answers at ray://127.0.0.1:9"),
        ("localhost", "must be host:port"),
        ("ray://:10001", "must be host:port"),
    ],
)
def test_a_ray_address_where_nothing_answers_is_one_line_at_once(address, message):
    spec = parallel.EvalSpec()
    t = time.perf_counter()
    with pytest.raises(LizardInputError, match=message):
        parallel.Evaluator(spec, "ray", 1, address)
    assert time.perf_counter() - t < 30


def test_the_ray_extra_brings_the_client():
    import tomllib

    extras = tomllib.loads((Path(__file__).parent.parent / "pyproject.toml").read_text())[
        "project"
    ]["optional-dependencies"]
    assert any(d.startswith("ray[client]") for d in extras["ray"])
    import grpc  # noqa: F401  (what ray:// needs; the test extra installs it too)
