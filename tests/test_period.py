"""The stride period as a design variable (``period_s``): physics first, then its contract."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from lizard_mj.biomech import gait, momentum, optimize, parallel, sim, study, sweeps
from lizard_mj.biomech.kinematic_stance import kinematic_stride
from lizard_mj.biomech.model import compile_model
from lizard_mj.cli import main
from lizard_mj.errors import LizardInputError

AUTHORS = gait.preset("authors")


@pytest.fixture(scope="module")
def gs():
    return sim.GaitSim()


def test_same_joint_angles_at_another_period_scale_speed_as_one_over_t(gs):
    """Kinematic reference: the same angle sequence on the same step grid covers the same
    stride, so its speed is stride / T; the planned angles do not change with T."""
    base = gs.plan(AUTHORS)
    ref = kinematic_stride(gs, base)
    for T in (0.015, 0.06, 0.08, 0.12):
        plan = gs.plan(AUTHORS.with_period(T))
        assert gs.dt == pytest.approx(T / gs.n_period, rel=1e-15)
        assert np.allclose(plan.q, base.q, rtol=0, atol=1e-12)
        assert np.allclose(plan.qd, base.qd * (0.03 / T), rtol=1e-12, atol=1e-9)
        kin = kinematic_stride(gs, plan)
        assert kin["stride_length_mm"] == pytest.approx(ref["stride_length_mm"], rel=1e-9)
        assert kin["speed_m_s"] == pytest.approx(ref["speed_m_s"] * 0.03 / T, rel=1e-9)


def test_the_dynamic_run_follows_the_kinematic_speed_at_every_period(gs):
    """Forward dynamics: stride nearly unchanged, speed close to 1/T (the servos' lag and the
    touch-down impacts are the difference), cost falling steeply with T (inertial torques)."""
    res = {T: gs.evaluate(AUTHORS.with_period(T)) for T in (0.03, 0.06)}
    assert res[0.06]["stride_duration_ms"] == pytest.approx(60.0)
    # Measured: stride 133.1 -> 131.5 mm, speed 4.44 -> 2.19 m/s, cost 0.717 -> 0.044.
    assert res[0.06]["stride_length_mm"] == pytest.approx(res[0.03]["stride_length_mm"], rel=0.02)
    assert res[0.06]["speed_m_s"] == pytest.approx(res[0.03]["speed_m_s"] / 2, rel=0.02)
    assert res[0.06]["cost_eq21"] < res[0.03]["cost_eq21"] / 10


def test_params_without_a_period_give_todays_results_bit_for_bit(gs, tmp_path):
    fresh = sim.GaitSim().evaluate(AUTHORS)
    gs.evaluate(AUTHORS.with_period(0.08))  # a gait with a period of its own in between
    assert gs.evaluate(AUTHORS) == fresh
    assert gs.evaluate(AUTHORS.with_period(0.03)) == fresh  # the base period, given
    assert gs.model.opt.timestep == sim.GaitSim().model.opt.timestep
    f = tmp_path / "p.json"
    f.write_text(json.dumps({"params": AUTHORS.as_dict()}))
    read = gait.GaitParams.from_json(f)
    assert read == AUTHORS and read.period_s is None and len(read.vector()) == 9
    assert "period_s" not in read.as_dict()
    # A vector of ten runs at its period; one of nine at the simulator's.
    with parallel.Evaluator(parallel.EvalSpec(), "serial") as ev:
        nine, ten = ev.map([AUTHORS.vector(), AUTHORS.with_period(0.03).vector()])
    assert {k: nine[k] for k in parallel.RESULT_KEYS} == {k: fresh[k] for k in parallel.RESULT_KEYS}
    assert nine == ten


def test_a_long_period_keeps_its_step_honest(gs):
    """3000 steps per period at 120 ms (4e-5 s): half the step changes cost and stride by
    under 1 %, as at 30 ms."""
    p = gait.preset("optimum").with_period(0.12)
    coarse = gs.evaluate(p)
    fine = sim.GaitSim(timestep=0.5e-5).evaluate(p)
    assert fine["stride_duration_ms"] == coarse["stride_duration_ms"] == pytest.approx(120.0)
    assert fine["cost_eq21"] == pytest.approx(coarse["cost_eq21"], rel=0.01)
    assert fine["stride_length_mm"] == pytest.approx(coarse["stride_length_mm"], rel=0.01)


def test_yaw_budget_closes_at_another_period():
    s = sim.GaitSim()
    run = s.run(gait.preset("optimum").with_period(0.08))
    b = momentum.yaw_budget(s, run)
    assert b["summary"]["closure_max_rel_err"] < 1e-6
    met = study.measure(s, run, b)
    assert met["stride_duration_ms"] == pytest.approx(80.0, rel=1e-6)
    assert met["fwd_inv_max_rel_err"] < 1e-6
    assert met["mujoco_warnings"] == {}


@pytest.mark.parametrize("value", [0.0149, 0.121, math.nan, -0.03])
def test_period_bounds_are_enforced(value):
    with pytest.raises(LizardInputError, match=r"'period_s' must be within \[0.015, 0.12\] s"):
        gait.GaitParams.from_mapping({**AUTHORS.as_dict(), "period_s": value})
    with pytest.raises(LizardInputError, match="period_s"):
        AUTHORS.with_period(value)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["optimize", "--period", "0.2"], "'period_s' must be within [0.015, 0.12] s"),
        (["optimize", "--period", "0.01"], "'period_s' must be within [0.015, 0.12] s"),
        (["optimize", "--period", "0.08", "--free-period"], "exclude each other"),
        (["sweep", "fig10", "--fixed-period"], "--fixed-period is for sweep fig13 only"),
    ],
)
def test_period_cli_errors_are_one_line(tmp_path, capsys, argv, message):
    assert main([*argv, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("lizard-mj: error:") and message in err[0]
    assert not (tmp_path / "x").exists()


def test_gait_file_with_a_bad_period_is_one_line(tmp_path, capsys):
    f = tmp_path / "p.json"
    f.write_text(json.dumps({**AUTHORS.as_dict(), "period_s": 0.5}))
    assert main(["gait", "--params", str(f), "--out", str(tmp_path / "g")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'period_s' must be within" in err[0]


def test_a_free_period_search_moves_the_period_inside_its_bounds():
    bounds = optimize.param_bounds(compile_model(), period=True)
    assert bounds[0][-1] == gait.PERIOD_BOUNDS_S[0] and bounds[1][-1] == gait.PERIOD_BOUNDS_S[1]
    with parallel.Evaluator(parallel.EvalSpec(), "threads", 2) as ev:
        r = optimize.cmaes(
            ev,
            AUTHORS.with_period(0.03).vector(),
            bounds=bounds,
            budget=40,
            sigma0=0.2,
            seed=3,
            restarts=0,
        )
    assert len(r.x) == 10 and set(r.params()) == set(gait.FREE_PERIOD_NAMES)
    assert gait.PERIOD_BOUNDS_S[0] <= r.x[-1] <= gait.PERIOD_BOUNDS_S[1]
    assert r.x[-1] != 0.03
    assert r.result["stride_duration_ms"] == pytest.approx(1e3 * r.x[-1])
    with pytest.raises(LizardInputError, match="must match"):
        optimize.cmaes(ev, AUTHORS.vector(), bounds=bounds, budget=40)


def test_optimize_free_period_writes_period_and_table5(tmp_path):
    rc = main(
        [
            "optimize",
            "--free-period",
            "--out",
            str(tmp_path),
            "--budget",
            "20",
            "--restarts",
            "0",
            "--backend",
            "serial",
            "--quiet",
        ]
    )
    assert rc == 0
    rec = json.loads((tmp_path / "optimum.json").read_text())
    assert set(rec["params"]) == set(gait.FREE_PERIOD_NAMES)
    assert rec["period_s"] == rec["params"]["period_s"] and rec["free_period"]
    assert "period_s" not in rec["params_deg"]
    keys = [r["key"] for r in rec["table5"]]
    assert keys == [
        "speed_m_s",
        "stride_length_mm",
        "stride_width_mm",
        "stride_duration_ms",
        "duty_factor",
        "hip_height_mm",
    ]
    for r in rec["table5"]:
        assert set(r) >= {"quantity", "ours", "paper_model", "real_mean", "real_sd", "within_2sd"}
        assert r["within_2sd"] == (abs(r["ours"] - r["real_mean"]) <= 2 * r["real_sd"])
    dur = next(r for r in rec["table5"] if r["key"] == "stride_duration_ms")["ours"]
    assert dur == pytest.approx(1e3 * rec["period_s"], rel=1e-6)
    assert rec["table5_within_2sd"] == sum(r["within_2sd"] for r in rec["table5"])
    assert abs(rec["timestep_check"]["cost_rel_change"]) < 0.01
    g = json.loads((tmp_path / "gait" / "gait.json").read_text())
    assert g["config"]["period_s"] == rec["period_s"]
    assert g["params_order"][-1] == "period_s"


def test_optimize_at_a_held_period(tmp_path):
    rc = main(
        [
            "optimize",
            "--period",
            "0.08",
            "--out",
            str(tmp_path),
            "--budget",
            "20",
            "--restarts",
            "0",
            "--backend",
            "serial",
            "--quiet",
        ]
    )
    assert rc == 0
    rec = json.loads((tmp_path / "optimum.json").read_text())
    assert rec["params"]["period_s"] == 0.08 == rec["period_held_s"]
    assert rec["result"]["stride_duration_ms"] == pytest.approx(80.0)


def test_fig13_trend_is_spearman_against_amplitude():
    rows = [
        {
            "ok": True,
            "amplitude_deg": a,
            "stride_length_mm": 100 + a**2,
            "stride_duration_ms": 30 - a,
            "stride_frequency_hz": 1 / (30 - a),
            "duty_factor": 0.25,
            "flight_share": 0.3,
            "period_s": 0.03,
            "speed_m_s": 4.0,
            "cost_eq21": 1.0 + (a - 3) ** 2,
        }
        for a in (1.0, 2.0, 3.0, 4.0, 5.0)
    ]
    rows.append({**rows[0], "ok": False, "amplitude_deg": 6.0})
    t = sweeps.fig13_trend(rows)
    assert t["amplitudes"] == 5 and t["failed"] == 1
    assert t["stride_length_mm"]["rho"] == pytest.approx(1.0)
    assert t["stride_duration_ms"]["rho"] == pytest.approx(-1.0)
    assert t["stride_length_mm"]["first"] == 101.0 and t["stride_length_mm"]["last"] == 125.0
    assert t["stride_length_mm"]["paper"] == [97.8, 135.2]
    assert math.isnan(t["duty_factor"]["rho"])  # flat: no rank correlation


def test_gait_cli_runs_a_preset_at_another_period(tmp_path, capsys):
    out = tmp_path / "g"
    assert (
        main(
            [
                "gait",
                "--preset",
                "authors",
                "--period",
                "0.08",
                "--out",
                str(out),
                "--no-figures",
                "--quiet",
            ]
        )
        == 0
    )
    rec = json.loads((out / "gait.json").read_text())
    assert rec["config"]["period_s"] == 0.08 == rec["params"]["period_s"]
    assert rec["stride_duration_ms"] == pytest.approx(80.0, rel=1e-6)
    assert rec["preset"] == "authors at period 0.08 s"
    assert rec["timestep_s"] == pytest.approx(0.08 / 3000)
    assert (
        main(["gait", "--preset", "authors", "--period", "0.5", "--out", str(tmp_path / "bad")])
        == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'period_s' must be within" in err[0]
