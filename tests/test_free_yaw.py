"""The free trunk with its yaw free (FreeSim.free_yaw): no moment prescribes the pelvis yaw."""

from __future__ import annotations

import json

import free_helpers
import numpy as np
import pytest

from lizard_mj.biomech import free_search, free_study, gait
from lizard_mj.biomech.free import FreeSim
from lizard_mj.biomech.optimize import SpeedHold
from lizard_mj.cli import main

STEP = 3e-5  # T / 1000, the authors' step: a quick free run


@pytest.fixture(scope="module")
def held():
    return FreeSim(timestep=STEP)


@pytest.fixture(scope="module")
def free():
    return FreeSim(timestep=STEP, free_yaw=True)


@pytest.fixture(scope="module")
def runs(held, free):
    p = gait.preset("authors")
    return held.run(p, residual_scale=1.0, periods=2), free.run(p, residual_scale=1.0, periods=2)


def test_with_the_yaw_free_no_servo_moment_acts_on_it(held, free, runs):
    """The GRM servo exerts nothing; the trunk's height, roll and pitch residuals still act."""
    h, f = runs
    grm = free.rail.layout.yaw_act
    assert np.all(f.act_force[:, grm] == 0.0)
    assert np.abs(h.act_force[:, grm]).max() > 0.0
    res_h, res_f = free_study.residuals(held, h), free_study.residuals(free, f)
    # what is left of the yaw residual is the height/roll/pitch servos' couple seen in the
    # heading frame of a tilted trunk: under 1e-3 of the held yaw's
    assert res_f["yaw_moment_Nm"]["rms"] < 1e-3 * res_h["yaw_moment_Nm"]["rms"]
    assert res_f["pitch_moment_Nm"]["rms"] > 0.0 and res_f["vertical_force_N"]["peak"] > 0.0
    # the yaw is then the body's and the feet's: it leaves the plan's
    yaw_h, yaw_f = h.qpos[:, held.yaw_q], f.qpos[:, free.yaw_q]
    assert np.abs(yaw_f - yaw_h).max() > 1e-3  # rad
    assert f.warnings == {} and f.fell_at is None


def test_inverse_dynamics_reproduce_the_servo_forces_with_the_yaw_free(free, runs):
    free_helpers.assert_inverse_reproduces_servo_forces(free, runs[1])


def test_with_the_yaw_free_the_ground_still_only_pushes(free, runs):
    f = runs[1]
    fz = f.grf[..., 2]
    assert f.stance.any() and fz.min() >= 0.0
    horizontal = np.linalg.norm(f.grf[..., :2], axis=-1)
    assert (horizontal <= free.mu * fz * (1 + 1e-9) + 1e-15).all()


def test_the_held_yaw_is_the_default_and_comes_back(held, free, runs):
    """free_yaw is the simulator's own: a held-yaw simulator's run is unchanged by another's."""
    assert FreeSim(timestep=STEP).free_yaw is False
    again = held.run(gait.preset("authors"), residual_scale=1.0, periods=2)
    np.testing.assert_array_equal(again.qpos, runs[0].qpos)
    np.testing.assert_array_equal(again.act_force, runs[0].act_force)


def test_gait_free_yaw_is_recorded_and_refused_on_the_rail(tmp_path, capsys):
    out = tmp_path / "free"
    argv = ["gait", "--preset", "authors", "--timestep", str(STEP), "--periods", "2"]
    assert main([*argv, "--trunk", "free", "--free-yaw", "--out", str(out), "--quiet"]) == 0
    rec = json.loads((out / "gait.json").read_text())
    assert rec["config"]["free_yaw"] is True
    # what is left about the vertical is the roll and pitch servos' couple on a tilted trunk
    # (1.4 % of the Hicks limit here)
    assert (
        rec["residuals"]["yaw_moment_Nm"]["rms"]
        < 0.05 * rec["residuals"]["thresholds"]["rms_moment_limit_Nm"]
    )
    for cmd in (argv, ["optimize"]):
        for flag in (["--free-yaw"], ["--contact-timeconst", "1e-3"]):
            bad = tmp_path / "bad"
            assert main([*cmd, *flag, "--out", str(bad), "--quiet"]) == 2
            err = capsys.readouterr().err.strip().splitlines()
            assert err == [f"lizard-mj: error: {flag[0]}: for --trunk free only"]
            assert not bad.exists()


@pytest.mark.parametrize("tc", ["1e-5", "0.02", "nan"])
def test_a_contact_time_constant_off_its_bounds_is_one_line(tc, tmp_path, capsys):
    out = tmp_path / "o"
    argv = ["gait", "--preset", "authors", "--trunk", "free", "--contact-timeconst", tc]
    assert main([*argv, "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "contact" in err[0] and err[0].startswith("lizard-mj: error:")
    assert not out.exists()


def test_a_free_yaw_search_s_workers_run_the_yaw_free_on_its_ground(tmp_path):
    """The pool's candidates are scored on the search's model (the yaw free, a softer ground):
    its optimum scores the same here."""
    out = tmp_path / "opt"
    soft = {"free_yaw": True, "contact_timeconst": 2e-3}
    rec = free_search.optimize_free(
        out, budget=20, timestep=STEP, periods=3, workers=2, quiet=True, **soft
    )
    assert rec["free_yaw"] is True and rec["ground_model"]["timeconst_s"] == 2e-3
    gait_rec = json.loads((out / "gait" / "gait.json").read_text())
    assert gait_rec["config"]["free_yaw"] is True
    assert gait_rec["config"]["ground"]["timeconst_s"] == 2e-3
    assert free_search.sim_options(rec) == {"periods": 3, "mu": 1.0, **soft}
    sim = FreeSim(timestep=STEP, **free_search.sim_options(rec))
    x = gait.GaitParams.from_mapping(rec["params"]).vector()
    again = free_search.evaluate(sim, x, SpeedHold(), rec["residual_weight"])
    assert rec["objective"] < rec["authors"]["f"]  # the best is a pool worker's candidate
    assert again["f"] == rec["objective"]
    assert (
        rec["residuals"]["yaw_moment_Nm"]["rms"]
        < 0.05 * rec["residuals"]["thresholds"]["rms_moment_limit_Nm"]
    )
