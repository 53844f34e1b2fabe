"""The free trunk's compliant stance and the unaided search (lizard_mj.biomech.compliant)."""

from __future__ import annotations

import json
import math

import free_helpers
import mujoco
import numpy as np
import pytest

from lizard_mj.biomech import free_study, gait, unaided_search
from lizard_mj.biomech.balance import GAIN_SCALES, GAINS
from lizard_mj.biomech.compliant import Stance
from lizard_mj.biomech.free import FreeSim
from lizard_mj.biomech.model import compile_model
from lizard_mj.biomech.optimize import param_bounds
from lizard_mj.biomech.sim import GaitSim
from lizard_mj.cli import main
from lizard_mj.errors import LizardInputError

STEP = 3e-5  # T / 1000, the authors' step: a quick free run
SOFT = Stance(stiffness=0.2, depth_m=2e-4)


@pytest.fixture(scope="module")
def free():
    return FreeSim(timestep=STEP)


@pytest.fixture(scope="module")
def soft_run(free):
    free.stance = SOFT
    try:
        return free.run(gait.preset("authors"), residual_scale=1.0, periods=2)
    finally:
        free.stance = Stance()


@pytest.mark.parametrize("depth", [0.0, 3e-4])
def test_the_stance_ankle_plans_the_toe_that_deep_below_the_floor(depth):
    """MuJoCo's kinematics of the planned stance posture: the toe at -depth, every step."""
    sim = GaitSim()
    lay = sim.layout
    plan = sim.plan(gait.preset("authors"), stance_depth=depth)
    m = sim.model
    d = mujoco.MjData(m)
    m.body_pos[lay.root][2] = plan.hip_height  # the body plane: the floor at z = 0
    for k in np.flatnonzero(plan.stance[:, 0])[::25]:
        d.qpos[:] = 0.0
        d.qpos[lay.hinge_qpos] = plan.q[k]
        mujoco.mj_kinematics(m, d)
        assert d.site_xpos[lay.toe_site[0]][2] == pytest.approx(-depth, abs=1e-12)


def test_inverse_dynamics_reproduce_the_compliant_stance_s_servo_forces(free, soft_run):
    """The servo gains change with the planned stance; the recorded forces are still theirs."""
    r = soft_run
    assert r.gain_scale is not None
    hind = [a for a in range(free.model.nu) if free.model.actuator(a).name.startswith("hind_")]
    assert set(np.unique(r.gain_scale[:, hind])) == {SOFT.stiffness, 1.0}
    free_helpers.assert_inverse_reproduces_servo_forces(free, r)


def test_a_stance_a_hair_off_braced_runs_as_the_braced_one(free):
    """Rollouts cut at each stance switch, the solver warm across: the same motion to 1e-6."""
    p = gait.preset("authors")
    braced = free.run(p, residual_scale=1.0, periods=2)
    free.stance = Stance(stiffness=1.0 - 1e-12)
    try:
        cut = free.run(p, residual_scale=1.0, periods=2)
    finally:
        free.stance = Stance()
    assert braced.gain_scale is None and cut.gain_scale is not None
    span = np.ptp(braced.qpos, axis=0).max()
    assert np.abs(cut.qpos - braced.qpos).max() < 1e-6 * span
    # the braced gains are back after the run
    again = free.run(p, residual_scale=1.0, periods=2)
    np.testing.assert_array_equal(again.qpos, braced.qpos)


@pytest.mark.parametrize(
    "stance",
    [
        Stance(stiffness=0.0),
        Stance(stiffness=1.5),
        Stance(stiffness=math.nan),
        Stance(depth_m=-1e-4),
        Stance(depth_m=2e-3),
        Stance(sweep_phase=4.0),
        Stance(sweep_phase=math.inf),
    ],
)
def test_a_stance_out_of_bounds_is_refused(free, stance):
    free.stance = stance
    try:
        with pytest.raises(LizardInputError, match="stance"):
            free.run(gait.preset("authors"), residual_scale=1.0, periods=2)
    finally:
        free.stance = Stance()


def test_period_rows_carry_the_by_period_numbers(free, soft_run):
    rows = unaided_search.period_rows(free, soft_run)
    ref = free_study.by_period(free, soft_run)
    assert [r["period"] for r in rows] == [r["period"] for r in ref]
    for a, b in zip(rows, ref, strict=True):
        assert a["feet_impulse_over_mgT"] == pytest.approx(b["feet_impulse_over_mgT"], rel=1e-12)
        assert a["speed_m_s"] == b["speed_m_s"]
        assert 0.0 <= a["contact_share"] <= 1.0


def test_the_sweep_phase_turns_the_hind_hips_fore_aft_sweep_alone():
    """Zero is Table 3's plan bit for bit; a phase moves hip z's sine, the rest as planned."""
    sim = GaitSim()
    lay, p, phi = sim.layout, gait.preset("authors"), 0.7
    base = sim.plan(p)
    sim.forget_plans()
    assert np.array_equal(sim.plan(p, 0.0, 0.0).q, base.q)
    sim.forget_plans()
    turned = sim.plan(p, 0.0, phi)
    w = 2 * math.pi / sim.cfg.period
    wt = w * sim.dt * np.arange(sim.n_period)
    left = lay.hinge_names.index("hind_left_hip_z")
    right = lay.hinge_names.index("hind_right_hip_z")
    a, c = p.hip_z_amplitude, p.hip_z_offset
    np.testing.assert_allclose(turned.q[:, left], a * np.sin(wt + phi) + c, atol=1e-12)
    np.testing.assert_allclose(turned.q[:, right], -a * np.sin(wt + phi + math.pi) - c, atol=1e-12)
    ankles = {c for cols in lay.ankle_cols.values() for c in cols}
    same = [j for j in range(len(lay.hinge_names)) if j not in {left, right, *ankles}]
    assert np.array_equal(turned.q[:, same], base.q[:, same])
    assert Stance(sweep_phase=phi).as_dict()["sweep_phase"] == phi
    assert "sweep_phase" not in Stance().as_dict()  # Table 3's phase: the record as before


def test_the_ground_s_push_is_the_speed_the_feet_give(free):
    """Only the ground pushes the trunk sideways: its fore-aft impulse is the COM's gain."""
    r = free.run(gait.preset("authors"), residual_scale=1.0, periods=3)
    n = free.rail.n_period
    rows = unaided_search.period_rows(free, r)
    for k, row in enumerate(rows[:-1]):
        v = r.com_vel[k * n : (k + 1) * n, :2].mean(axis=0)
        gain = (r.com_vel[(k + 1) * n, :2] - r.com_vel[k * n, :2]) @ (v / np.linalg.norm(v))
        assert row["ground_push_m_s"] == pytest.approx(gain, rel=0.03, abs=1e-3)
        assert row["ground_push_m_s"] < 0.0  # the authors' gait on the floor: it brakes
        assert row["toe_slip_m_s"] > 0.0


def test_the_score_counts_the_strides_missed_and_the_misses_of_each_period():
    row = {
        "feet_impulse_over_mgT": 1.0,
        "speed_m_s": 4.0,
        "height_range_mm": 0.0,
        "roll_range_deg": 0.0,
        "pitch_range_deg": 0.0,
    }
    assert unaided_search.score([row] * 3, 3, 3) == 0.0
    assert unaided_search.score([row] * 2, 1, 3) == pytest.approx(2.0)
    low = {**row, "feet_impulse_over_mgT": 0.5, "height_range_mm": 5.0, "speed_m_s": 3.0}
    assert unaided_search.score([low], 1, 1) == pytest.approx(0.25 + 1.0 + 0.0625)
    assert unaided_search.score([], 0, 3) > 3.0


def test_the_unaided_search_is_deterministic_and_keeps_its_bounds(free):
    settings = {**unaided_search.UNAIDED_SEARCH, "budget": 8, "restarts": 2, "popsize": 4}
    settings["periods"] = 2
    bounds = param_bounds(compile_model())
    runs = [
        unaided_search.search(free, gait.preset("authors"), Stance(0.1, 1e-4), bounds, settings)
        for _ in range(2)
    ]
    assert runs[0]["x"] == runs[1]["x"]
    assert runs[0]["evaluations"] == 8
    assert [h["restart"] for h in runs[0]["history"]] == [0, 1]  # a generation each
    assert min(runs[0]["restart_best_scores"]) == runs[0]["best"]["score"]
    st = runs[0]["stance"].validate()
    assert 1e-3 <= st.stiffness <= 1.0 and 0.0 <= st.depth_m <= 1e-3
    assert math.isfinite(runs[0]["best"]["score"])
    swept = unaided_search.search(
        free, gait.preset("authors"), Stance(0.1, 1e-4), bounds, settings, sweep=True
    )
    phase = swept["stance"].sweep_phase
    assert len(swept["x"]) == 12 and phase == swept["x"][11] and 0.0 < abs(phase) <= math.pi
    again = unaided_search.evaluate(free, np.array(swept["x"]), settings["periods"], settings)
    assert again["score"] == swept["best"]["score"]  # the phase is part of the candidate
    names = ("swing_speed_kp", "pitch_kp")
    fed = unaided_search.search(
        free, gait.preset("authors"), Stance(0.1, 1e-4), bounds, settings, balance=names
    )
    assert len(fed["x"]) == 13 and free.balance is None  # the feedback only while it runs
    gains = {g: v for g, v in fed["balance"].items() if g != "tick_s" and v}
    scale = dict(zip(GAINS, GAIN_SCALES, strict=True))
    assert set(gains) <= set(names)
    assert all(abs(v) <= unaided_search.BALANCE_BOX * scale[g] for g, v in gains.items())
    x = np.array(fed["x"])
    again = unaided_search.evaluate(free, x, settings["periods"], settings, None, names)
    assert again["score"] == fed["best"]["score"]
    with pytest.raises(LizardInputError, match="unknown balance gain"):
        unaided_search.search(
            free, gait.preset("authors"), Stance(), bounds, settings, balance=("k",)
        )


def test_gait_trunk_free_takes_the_stance_and_records_it(tmp_path, capsys):
    out = tmp_path / "g"
    argv = ["gait", "--preset", "authors", "--trunk", "free", "--timestep", str(STEP)]
    argv += ["--stance-stiffness", "0.2", "--stance-depth", "2e-4", "--no-figures", "--quiet"]
    assert main([*argv, "--out", str(out)]) == 0
    rec = json.loads((out / "gait.json").read_text())
    assert rec["config"]["stance"] == {"stiffness": 0.2, "depth_m": 2e-4}
    assert main([*argv, "--stance-sweep-phase", "0.5", "--out", str(tmp_path / "s")]) == 0
    rec = json.loads((tmp_path / "s" / "gait.json").read_text())
    assert rec["config"]["stance"] == {"stiffness": 0.2, "depth_m": 2e-4, "sweep_phase": 0.5}


@pytest.mark.parametrize(
    ("extra", "says"),
    [
        (["--stance-depth", "1e-4"], "--stance-depth: for --trunk free only"),
        (["--trunk", "free", "--stance-stiffness", "0"], "stance stiffness must be in"),
        (["--trunk", "free", "--stance-depth", "nan"], "--stance-depth"),
        (["--stance-sweep-phase", "0.5"], "--stance-sweep-phase: for --trunk free only"),
        (["--trunk", "free", "--stance-sweep-phase", "4"], "stance sweep_phase must be in"),
    ],
)
def test_bad_stance_input_is_one_line(extra, says, tmp_path, capsys):
    out = tmp_path / "g"
    assert main(["gait", "--preset", "authors", "--out", str(out), "--quiet", *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0]
    assert not out.exists()


def test_a_budget_too_small_for_its_restarts_is_refused(free):
    settings = {**unaided_search.UNAIDED_SEARCH, "budget": 20, "restarts": 4, "popsize": 12}
    with pytest.raises(LizardInputError, match="budget"):
        unaided_search.search(
            free, gait.preset("authors"), Stance(), param_bounds(compile_model()), settings
        )


def test_the_stride_map_refuses_a_compliant_stance(free):
    """Its batched rollouts run a whole period on one set of gains: the braced stance's."""
    from lizard_mj.biomech.shooting import StrideMap

    free.stance = SOFT
    try:
        with pytest.raises(LizardInputError, match="braced stance only"):
            StrideMap(free, gait.preset("authors"))
    finally:
        free.stance = Stance()
