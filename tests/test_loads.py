"""What the rail and the ground supply (lizard_mj.biomech.loads) against independent physics."""

from __future__ import annotations

import copy
import json

import mujoco
import numpy as np
import pytest

from lizard_mj.biomech import gait, loads, model, sim, study
from lizard_mj.mjutil import compile_spec


@pytest.fixture(scope="module")
def authors():
    s = sim.GaitSim()
    run = s.run(gait.preset("authors"))
    return s, run, loads.rail_wrench(s, run)


def test_free_trunk_spec_adds_the_held_dofs_and_changes_nothing_else():
    rail = compile_spec(model.make_spec())
    free = compile_spec(model.make_spec(trunk="free"))
    assert (rail.nq, rail.nv, rail.nu) == (33, 33, 31)
    assert (free.nq, free.nv, free.nu) == (36, 36, 34)
    assert [free.joint(i).name for i in range(6)] == [
        "root_x",
        "root_y",
        "root_yaw",
        *model.TRUNK_HELD,
    ]
    np.testing.assert_array_equal(free.body_mass, rail.body_mass)
    np.testing.assert_array_equal(free.actuator_gainprm[:31], rail.actuator_gainprm)
    np.testing.assert_array_equal(free.actuator_biasprm[:31], rail.actuator_biasprm)
    assert [free.actuator(a).name for a in range(31, 34)] == list(model.TRUNK_HELD)
    assert free.key("home").qpos.shape == (36,)


def _momentum(m, d, root):
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    mujoco.mj_comVel(m, d)
    mujoco.mj_subtreeVel(m, d)
    p = d.subtree_linvel[root] * m.body_subtreemass[root]
    return p.copy(), d.subtree_angmom[root].copy(), d.subtree_com[root].copy()


def test_residual_wrench_is_the_whole_body_momentum_balance(authors):
    """Newton and Euler for the whole animal: the rail's share is what gravity and the feet miss.

    The oracle differentiates MuJoCo's subtree momentum along each step's (qvel, qacc) and
    subtracts gravity and the feet's wrenches; it never sees the six-DOF model or its inverse.
    """
    s, run, wr = authors
    m = copy.copy(s.model)
    d = mujoco.MjData(m)
    w, root, h = run.window, s.layout.root, 1e-7
    mass = m.body_subtreemass[root]
    steps = np.arange(0, w.stop - w.start, 23)
    yaw_col = s.layout.hinge_qpos[s.layout.hinge_names.index("root_yaw")]
    for r in steps:
        k = w.start + r
        q, v, a = run.qpos[k], run.qvel[k], run.qacc[k]
        d.qpos[:], d.qvel[:] = q + h * v, v + h * a
        p1, l1, _ = _momentum(m, d, root)
        d.qpos[:], d.qvel[:] = q - h * v, v - h * a
        p0, l0, _ = _momentum(m, d, root)
        d.qpos[:], d.qvel[:] = q, v
        _, _, com = _momentum(m, d, root)
        dp, dl = (p1 - p0) / (2 * h), (l1 - l0) / (2 * h)
        fz = dp[2] + mass * 9.81 - run.grf[r, :, 2].sum()
        feet = sum(
            np.cross(d.site_xpos[s.layout.toe_site[i]] - com, run.grf[r, i]) + run.foot_moment[r, i]
            for i in range(2)
        )
        moment = dl - feet
        c, sn = np.cos(q[yaw_col]), np.sin(q[yaw_col])
        heading = [moment[0] * c + moment[1] * sn, -moment[0] * sn + moment[1] * c, moment[2]]
        assert wr["force_N"][r, 2] == pytest.approx(fz, abs=1e-9 * 10)
        np.testing.assert_allclose(wr["moment_com_Nm"][r], heading, atol=1e-9)


def test_slides_and_grm_rows_equal_the_runs_own_inverse_pass(authors):
    s, run, wr = authors
    gen = wr["generalized"]
    np.testing.assert_allclose(gen[:, :2], run.qfrc_inverse[:, s.layout.slide_dof], atol=1e-12)
    np.testing.assert_allclose(gen[:, 2], run.qfrc_inverse[:, s.layout.yaw_dof], atol=1e-12)
    # nothing pushes the trunk along the slides
    assert np.abs(wr["force_N"][:, :2]).max() < 1e-6


def test_vertical_impulse_of_feet_and_rail_carries_the_weight(authors):
    """Over a periodic period the feet and the rail together give m g T, impacts included.

    Between touch-downs the feet pull (their mean Fz is negative); each impact's vertical
    momentum change is the landing toe's impulse and the rail's; nothing moves the slides.
    """
    s, run, wr = authors
    w = run.window
    duration = (w.stop - w.start) * s.dt
    weight = s.morph.total_mass * 9.81
    impacts = loads.touchdown_impulses(s, run)
    assert {i["foot"] for i in impacts} == {"left", "right"}
    for i in impacts:
        assert np.abs(i["rail_impulse_N_s"][:2]).max() < 1e-9
        assert i["toe_impulse_N_s"][2] > 0  # the landing foot is pushed up
    smooth = (run.grf[:, :, 2].sum(axis=1) + wr["force_N"][:, 2]).sum() * s.dt
    kicks = sum(i["momentum_change_N_s"][2] for i in impacts)
    assert smooth + kicks == pytest.approx(weight * duration, rel=1e-3)
    res = loads.residuals(s, run, wr, impacts)
    g = loads.ground(s, run, impacts)
    assert g["vertical_impulse_over_mgT"] + res["vertical_impulse_over_mgT"] == pytest.approx(
        1.0, abs=1e-3
    )
    assert g["vertical_impulse_between_touchdowns_over_mgT"] < 0


def test_ground_record_of_the_paper_model(authors):
    """The authors' gait on the rail: a welded foot that the ground pulls most of its stance."""
    s, run, _ = authors
    g = loads.ground(s, run)
    for side in ("left", "right"):
        f = g["feet"][side]
        assert f["stance_steps"] > 0
        assert 0.5 < f["stance_share_pulling"] < 0.8
        assert f["fz_min_bw"] < -10 and f["fz_max_bw"] > 10
        assert f["mu_needed_median"] > 1
        assert f["yaw_moment_over_capacity"] > 1
    grf_z = run.grf[:, :, 2].sum() * s.dt
    duration = (run.window.stop - run.window.start) * s.dt
    assert g["vertical_impulse_between_touchdowns_over_mgT"] == pytest.approx(
        grf_z / (s.morph.total_mass * 9.81 * duration)
    )


def test_gait_json_gains_trunk_residuals_and_ground(tmp_path):
    rec = study.run_gait(
        gait.preset("authors"),
        preset="authors",
        morph=model.MORPHOLOGIES["paper"],
        cfg=gait.GaitConfig(periods=2),
        timestep=3e-5,
        out_dir=tmp_path,
        command=["test"],
    )
    on_disk = json.loads((tmp_path / "gait.json").read_text())
    assert on_disk["trunk"] == rec["trunk"] == "rail"
    res = on_disk["residuals"]
    assert set(res["thresholds"]) >= {
        "peak_net_external_force_N",
        "peak_force_limit_N",
        "rms_moment_limit_Nm",
        "vertical_force_peak_within",
    }
    assert res["vertical_force_bw"]["peak"] == pytest.approx(
        res["vertical_force_N"]["peak"] / res["body_weight_N"]
    )
    assert set(on_disk["ground"]["feet"]) == {"left", "right"}
    assert (tmp_path / "stance_grf.png").stat().st_size > 10_000
    arrays = np.load(tmp_path / "series.npz")
    assert arrays["residual_force_N"].shape == arrays["com_m"].shape
