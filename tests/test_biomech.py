"""Physics checks of the 33-DOF biomechanical lizard (paper sections 3-4)."""

from __future__ import annotations

import json
import math

import mujoco
import numpy as np
import pytest

from lizard_mj import paths
from lizard_mj.biomech import fk, gait, model, momentum, sim, study
from lizard_mj.cli import main
from lizard_mj.errors import LizardInputError

# Table 2 (g): body1..3, then one fore leg and one hind leg (femur, tibia, foot).
TABLE2_MASS_G = {
    "anterior": 3.6,
    "posterior": 2.9,
    "tail": 2.0,
    "fore_left_femur": 0.11,
    "fore_left_tibia": 0.06,
    "fore_left_foot": 0.03,
    "hind_left_femur": 0.36,
    "hind_left_tibia": 0.18,
    "hind_left_foot": 0.08,
}


@pytest.fixture(scope="module")
def sim_and_run():
    s = sim.GaitSim()
    return s, s.run(gait.preset("authors"))


@pytest.fixture(scope="module")
def metrics(sim_and_run):
    return study.measure(*sim_and_run)


def test_sizes_and_names_are_pinned():
    m = model.compile_model()
    assert (m.nq, m.nv, m.nu, m.nbody) == (33, 33, 31, 18)  # 15 links + world + 2 anchors
    joints = [m.joint(i).name for i in range(m.njnt)]
    assert sorted(joints) == sorted(model.PAPER_JOINTS)
    assert model.PAPER_JOINTS[:5] == ("root_x", "root_y", "root_yaw", "waist", "tail")
    assert model.PAPER_JOINTS[19:26] == (
        "hind_left_hip_z",
        "hind_left_hip_x",
        "hind_left_hip_y",
        "hind_left_knee",
        "hind_left_ankle_z",
        "hind_left_ankle_x",
        "hind_left_ankle_y",
    )
    for a in range(m.nu):  # every actuator named like its joint
        assert m.actuator(a).name == m.joint(m.actuator_trnid[a, 0]).name
    assert {m.actuator(a).name for a in range(m.nu)} == set(model.ACTUATED)
    assert m.neq == 4 and m.nmocap == 2
    lf = model.MORPHOLOGIES["paper"].link("hind_foot")[0]  # Table 2: 13 mm
    for side in ("left", "right"):
        toe, lat = m.site(f"hind_{side}_toe"), m.site(f"hind_{side}_toe_lateral")
        foot = m.body(f"hind_{side}_foot").id
        # the toe at the foot's tip, the lateral point one foot length beside it
        assert toe.bodyid[0] == lat.bodyid[0] == foot
        np.testing.assert_allclose(toe.pos, [lf, 0, 0], atol=1e-12)
        np.testing.assert_allclose(lat.pos, [lf, lf, 0], atol=1e-12)
        # both off until a touch-down switches them on (eq_active)
        for eq, site1, site2, active in (
            (f"hind_{side}_stance", toe.id, m.site(f"hind_{side}_anchor").id, 0),
            (f"hind_{side}_stance_twist", lat.id, m.site(f"hind_{side}_anchor_lateral").id, 0),
        ):
            e = m.equality(eq)
            assert e.type[0] == mujoco.mjtEq.mjEQ_CONNECT
            assert m.eq_objtype[e.id] == mujoco.mjtObj.mjOBJ_SITE
            assert (e.obj1id[0], e.obj2id[0], e.active0[0]) == (site1, site2, active)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_DISCRETE


def test_masses_match_table2():
    m = model.compile_model()
    for body, grams in TABLE2_MASS_G.items():
        assert m.body(body).mass[0] * 1e3 == pytest.approx(grams, rel=1e-9)
        twin = body.replace("left", "right")
        assert m.body(twin).mass[0] == m.body(body).mass[0]
    total = m.body_subtreemass[m.body("anterior").id]
    assert total * 1e3 == pytest.approx(3.6 + 2.9 + 2.0 + 2 * (0.2 + 0.62), rel=1e-9)


def test_authors_code_morphology_is_an_mjspec_edit():
    m = model.compile_model(model.morphology("authors-code"))
    assert m.body_subtreemass[m.body("anterior").id] * 1e3 == pytest.approx(
        4.4 + 2.76 + 2.0 + 2 * (0.2 + 0.62)
    )
    assert m.body_pos[m.body("posterior").id][0] == pytest.approx(0.055)
    assert m.body_pos[m.body("hind_left_femur").id][:2] == pytest.approx([0.022 - 0.006, -0.006])
    with pytest.raises(LizardInputError, match="unknown morphology"):
        model.morphology("gecko")


def test_batch_kinematics_is_mujocos(sim_and_run):
    s, _ = sim_and_run
    m, d = s.model, mujoco.MjData(s.model)
    rng = np.random.default_rng(1)
    poses = rng.uniform(-1.0, 1.0, (20, m.nq))
    xpos, xmat = fk.batch_kinematics(m, poses)
    for k in range(len(poses)):
        d.qpos[:] = poses[k]
        mujoco.mj_kinematics(m, d)
        np.testing.assert_allclose(xpos[k], d.xpos, atol=1e-14)
        np.testing.assert_allclose(xmat[k].reshape(-1, 9), d.xmat, atol=1e-14)


def test_foot_force_and_moment_are_the_stance_constraint_rows(sim_and_run):
    """The GRF is the two stance equalities' forces on the foot, the GRM their moment."""
    s, run = sim_and_run
    m, d = s.model, mujoco.MjData(s.model)
    k = run.window.start + int(np.flatnonzero(run.stance[run.window, 0])[5])
    d.qpos[:], d.qvel[:], d.qacc[:] = run.qpos[k], run.qvel[k], run.qacc[k]
    d.eq_active[:] = [*run.stance[k], *run.stance[k]]  # toe and twist, left and right
    d.mocap_pos[:] = run.anchors[k]
    d.mocap_quat[:] = run.anchor_quat[k]
    s.set_phase(run.stance[k])
    mujoco.mj_inverse(m, d)
    s.set_phase((False, False))

    def rows(name):
        return d.efc_force[
            np.flatnonzero(
                (d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)
                & (d.efc_id[: d.nefc] == m.equality(name).id)
            )
        ]

    f_toe, f_lat = rows("hind_left_stance"), rows("hind_left_stance_twist")
    r = k - run.window.start
    np.testing.assert_allclose(run.grf[r, 0], f_toe + f_lat, rtol=1e-9)
    arm = d.site_xpos[m.site("hind_left_toe_lateral").id] - d.site_xpos[m.site("hind_left_toe").id]
    np.testing.assert_allclose(run.foot_moment[r, 0], np.cross(arm, f_lat), rtol=1e-9)
    assert abs(run.foot_moment[r, 0, 2]) > 1e-3  # the ground twists the foot: a GRM


def test_welded_foot_neither_moves_nor_turns(metrics):
    """From touch-down to lift-off the foot keeps its place, heading and roll (Eq 11's J_c).

    The weld is MuJoCo's soft equality (time constant 2e-5 s, two steps): the toe stays
    within 3.5e-4 mm of its anchor; the foot's transverse axis turns by 8e-6 rad at most, the
    constraint's response to the foot's own rotation rates (halving the step gives 3e-6 rad).
    """
    assert metrics["toe_slip_3d_mm_max"] * 1e-3 < 1e-6  # m
    assert metrics["foot_turn_rad_max"] < 1e-5
    # The ground supplies the stance GRM through the foot; the head servo, none of it.
    assert metrics["grm_foot_peak_Nm"] > 0.1
    assert metrics["grm_head_peak_stance_Nm"] < 1e-8 * metrics["grm_foot_peak_Nm"]
    assert metrics["grm_head_share_stance"] < 1e-8


def test_yaw_momentum_balance(sim_and_run):
    """The GRM the weld supplies is what the body's yaw needs: dL_z/dt about the centre of
    mass (from kinematics alone) equals the ground's moments about it plus the head servo's
    (from the inverse pass), to 1e-6 of their peak, in stance and in flight."""
    s, run = sim_and_run
    st = run.stance[run.window]
    steps = np.arange(0, len(st), 7)
    b = momentum.yaw_balance(s, run, steps)
    peak = np.abs(b["external"]).max()
    assert np.abs(b["rate"] - b["external"]).max() < 1e-6 * peak
    stance = st[steps].any(axis=1)
    assert np.abs(b["head"][stance]).max() < 1e-8 * peak  # in stance the ground alone
    assert np.abs(b["ground_couple"][stance]).max() > 0.1 * peak
    assert np.abs(b["root"]).max() < 1e-6 * peak  # nothing pushes the root


def test_connect_stance_and_yaw_free_in_flight():
    """Today's other contact models: a point toe (the GRM from the head servo, none from
    the foot), and no external moment in flight (the yaw free there)."""
    c = sim.GaitSim(cfg=gait.GaitConfig(stance="connect"))
    rc = c.run(gait.preset("authors"))
    mc = study.measure(c, rc)
    assert np.abs(rc.foot_moment).max() == 0.0
    assert mc["grm_head_share_stance"] == pytest.approx(1.0)
    assert mc["toe_slip_3d_mm_max"] * 1e-3 < 1e-6 and mc["fwd_inv_max_rel_err"] < 1e-6
    f = sim.GaitSim(cfg=gait.GaitConfig(yaw_hold="stance"))
    rf = f.run(gait.preset("authors"))
    mf = study.measure(f, rf)
    assert mf["grm_head_peak_flight_Nm"] < 1e-9 and mf["grm_head_peak_stance_Nm"] < 1e-9
    b = momentum.yaw_balance(f, rf, np.arange(0, f.n_period, 11))
    flight = ~rf.stance[rf.window][np.arange(0, f.n_period, 11)].any(axis=1)
    # Nothing external in flight: the angular momentum about the centre of mass is kept.
    assert np.abs(b["rate"][flight]).max() < 1e-6 * np.abs(b["external"]).max()
    assert mf["mujoco_warnings"] == {} and mf["fwd_inv_max_rel_err"] < 1e-6


def test_no_warning_and_periodic_touchdowns(sim_and_run):
    s, run = sim_and_run
    assert run.warnings == {}
    assert s.nstep == 4 * s.n_period
    last = [td for td in run.touchdowns if td["foot"] == "left"][-2:]
    assert last[1]["t"] - last[0]["t"] == pytest.approx(s.cfg.period)


def test_stance_toe_does_not_slip(metrics):
    assert metrics["toe_slip_mm_max"] < 0.1


def test_flight_centre_of_mass_coasts(metrics):
    # No horizontal force acts in flight; what is left is the first-order integrator's error
    # (5.6e-4 at dt = 1e-5 s, 2.8e-4 at dt/2), a first-order integrator's floor (docs).
    assert metrics["flight_com_velocity_max_rel_change"] < 1e-3


def test_inverse_dynamics_reproduces_forward_forces(metrics):
    # Tolerance 1e-6 of the peak servo torque (measured < 1e-10: discrete-time inverse of the
    # discrete step, mjENBL_INVDISCRETE, with the welded stance foot).
    assert metrics["fwd_inv_max_rel_err"] < 1e-6
    # The unactuated root slides carry (almost) nothing against toe forces of ~15 N.
    assert metrics["root_slide_force_max_N"] < 1e-4
    assert metrics["grf_peak_N"] > 1.0


def test_tracking_and_table5_kinematics(metrics):
    assert metrics["tracking_rms_deg"] < 2.0
    # Kinematic quantities the paper reports for its model (Table 5, Fig 12), within 5 %.
    assert metrics["stride_length_mm"] == pytest.approx(135.2, rel=0.05)
    assert metrics["hip_height_mm"] == pytest.approx(30.3, rel=0.05)
    assert metrics["tiptoe_extent_mm"]["x"] == pytest.approx(58.5, rel=0.05)
    assert metrics["tiptoe_extent_mm"]["z"] == pytest.approx(8.7, rel=0.05)
    assert metrics["stride_duration_ms"] == pytest.approx(30.0)


def test_cost_eq21_is_the_mean_summed_squared_torque(sim_and_run, metrics):
    """Eq 21 from gait.json against the inverse pass's q4..q33 torques, summed and averaged
    over the measured period here (and against the short evaluation the search uses)."""
    s, run = sim_and_run
    lay = s.layout
    dofs = [lay.hinge_dof[lay.hinge_names.index(j)] for j in model.COST_JOINTS]
    assert len(dofs) == 30 and run.tau.shape[0] == s.n_period
    expected = float(np.mean(np.sum(run.tau[:, dofs] ** 2, axis=1)))
    assert metrics["cost_eq21"] == pytest.approx(expected, rel=1e-9)
    assert s.evaluate(gait.preset("authors"))["cost_eq21"] == pytest.approx(expected, rel=3e-3)


def test_cost_per_joint_from_the_inverse_pass_matches_the_forward_servos(sim_and_run):
    """Eq 21 per joint from mj_inverse's torques (gait.json) against the same joint's forward
    servo force over the measured period, and against the short evaluation that the search
    uses (another run: from the second landing, no inverse pass)."""
    s, run = sim_and_run
    met = study.measure(s, run)
    fwd = run.actuator_force[run.window]
    for j in model.COST_JOINTS:
        f = fwd[:, s.layout.act_names.index(j)]
        assert met["cost_per_joint"][j] == pytest.approx(np.mean(f**2), rel=1e-5, abs=1e-12), j
    short = s.evaluate(gait.preset("authors"))
    assert short["cost_waist"] == pytest.approx(met["cost_per_joint"]["waist"], rel=1e-3)
    assert short["cost_tail"] == pytest.approx(met["cost_per_joint"]["tail"], rel=1e-3)
    assert short["cost_eq21"] == pytest.approx(met["cost_eq21"], rel=1e-3)


def test_stiff_servos_approach_the_kinematic_model(metrics):
    # The authors' kinematic stance is our forward model's limit of infinitely stiff joints.
    kin = metrics["kinematic_stride_length_mm"]
    assert metrics["stride_length_mm"] == pytest.approx(kin, rel=0.04)  # 1500 rad/s: +3 %
    stiff = sim.GaitSim(servo_bandwidth=4500.0, timestep=0.5e-5)
    ms = study.measure(stiff, stiff.run(gait.preset("authors")))
    assert ms["stride_length_mm"] == pytest.approx(ms["kinematic_stride_length_mm"], rel=0.005)
    assert abs(ms["stride_length_mm"] - kin) < abs(metrics["stride_length_mm"] - kin)


def test_grm_on_the_pelvis():
    # Where the head servo's moment acts matters where it acts in stance: a connect stance.
    cfg = gait.GaitConfig(stance="connect")
    root = sim.GaitSim(cfg=cfg)
    metrics = study.measure(root, root.run(gait.preset("authors")))
    s = sim.GaitSim(cfg=cfg, grm_at="pelvis")
    m = s.model
    assert (
        m.nu == 31 and "pelvis_yaw" in s.layout.act_names and "root_yaw" not in s.layout.act_names
    )
    run = s.run(gait.preset("authors"))
    met = study.measure(s, run)
    assert met["mujoco_warnings"] == {} and met["fwd_inv_max_rel_err"] < 1e-6
    # The external moment acts on the pelvis: equal generalized forces on q3 and the waist,
    # so the joint torque left on the waist is small; the gait itself hardly changes.
    # The inverse pass's waist torque and GRM against the forward servos that made the run.
    q4 = m.jnt_dofadr[m.joint("waist").id]
    fwd = run.actuator_force[run.window]
    waist_fwd = fwd[:, s.layout.act_names.index("waist")]
    grm_fwd = fwd[:, s.layout.act_names.index("pelvis_yaw")]
    np.testing.assert_allclose(run.tau[:, q4], waist_fwd, atol=1e-6 * np.abs(grm_fwd).max())
    np.testing.assert_allclose(run.grm, grm_fwd, atol=1e-6 * np.abs(grm_fwd).max())
    assert met["cost_per_joint"]["waist"] < 0.2 * metrics["cost_per_joint"]["waist"]
    assert met["stride_length_mm"] == pytest.approx(metrics["stride_length_mm"], rel=0.02)
    assert met["grm_peak_Nm"] == pytest.approx(metrics["grm_peak_Nm"], rel=0.1)


def test_bit_identical_reruns(sim_and_run):
    _, run = sim_and_run
    again = sim.GaitSim().run(gait.preset("authors"))
    assert np.array_equal(again.qpos, run.qpos)
    assert np.array_equal(again.tau, run.tau)


def test_halving_the_timestep(metrics):
    half = sim.GaitSim(timestep=0.5e-5)
    mh = study.measure(half, half.run(gait.preset("authors")))
    # Measured: stride -0.02 %, cost +0.2 %.
    assert mh["stride_length_mm"] == pytest.approx(metrics["stride_length_mm"], rel=0.01)
    assert mh["cost_eq21"] == pytest.approx(metrics["cost_eq21"], rel=0.01)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"waist_amplitude": 1.3}, "waist"),
        ({"hip_z_offset": math.nan}, "finite"),
        ({"knee_amplitude": 2.0}, "90 deg"),
    ],
)
def test_bad_gait_parameters(change, match):
    p = gait.preset("authors").as_dict() | change
    with pytest.raises(LizardInputError, match=match):
        sim.GaitSim().run(gait.GaitParams.from_mapping(p))


def test_parameter_files(tmp_path):
    p = gait.preset("authors").as_dict()
    f = tmp_path / "g.json"
    f.write_text(json.dumps({"params": p}))
    assert gait.GaitParams.from_json(f) == gait.preset("authors")
    with pytest.raises(LizardInputError, match="unknown gait parameter 'hip_w"):
        gait.GaitParams.from_mapping(p | {"hip_w_amplitude": 0.1})
    del p["tail_phase"]
    with pytest.raises(LizardInputError, match="missing gait parameter 'tail_phase'"):
        gait.GaitParams.from_mapping(p)


def test_cli_gait_writes_contract(tmp_path, capsys):
    out = tmp_path / "g"
    assert main(["gait", "--preset", "authors", "--out", str(out), "--no-figures"]) == 0
    rec = json.loads((out / "gait.json").read_text())
    for key in (
        "speed_m_s",
        "stride_length_mm",
        "stride_width_mm",
        "stride_duration_ms",
        "stride_frequency_hz",
        "duty_factor",
        "hip_height_mm",
        "tiptoe_extent_mm",
        "cost_eq21",
        "cost_per_joint",
        "grm_peak_Nm",
        "toe_slip_mm_max",
        "tracking_rms_deg",
        "fwd_inv_max_rel_err",
        "mujoco_warnings",
        "timestep_s",
        "wall_s",
    ):
        assert key in rec, key
    assert set(rec["tiptoe_extent_mm"]) == {"x", "y", "z"}
    # One hind foot down 37.2 % of the period, both up 25.7 % (the paper's "duty factor").
    assert rec["duty_factor"] == pytest.approx(0.3717, abs=1e-3)
    assert rec["flight_share"] == pytest.approx(0.2567, abs=1e-3)
    t5 = {r["key"]: r for r in rec["table5"]}
    assert t5["duty_factor"]["ours"] == pytest.approx(100 * rec["duty_factor"])
    assert t5["speed_m_s"]["within_2sd"] is False  # 4.44 m/s: the stride over T = 30 ms
    assert rec["config"]["period_s"] == 0.03 and "period_s" not in rec["params"]
    assert rec["morphology"]["name"] == "paper"
    assert rec["versions"]["mujoco"] == mujoco.__version__
    s = np.load(out / "series.npz")
    assert s["q_rad"].shape[1] == 33 and s["tau_Nm"].shape == s["q_rad"].shape
    text = capsys.readouterr().out
    assert "Stride length" in text and "135.2" in text


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--preset", "fastest"], "unknown preset 'fastest'"),
        (["--preset", "authors", "--morphology", "gecko"], "unknown morphology"),
        (["--params", "/nonexistent.json"], "parameter file not found"),
        (["--preset", "authors", "--timestep", "7e-6"], "whole steps"),
        (["--preset", "authors", "--periods", "1"], "periods must be"),
        (["--preset", "authors", "--integrator", "Euler"], "the simulation diverged"),
        (["--preset", "authors", "--integrator", "leapfrog"], "unknown integrator"),
    ],
)
def test_cli_gait_bad_input_is_one_line(tmp_path, capfd, argv, match):
    assert main(["gait", *argv, "--out", str(tmp_path / "x")]) == 2
    out = capfd.readouterr()  # file-descriptor level: MuJoCo's C library prints there
    err = out.err.strip()
    assert match in err and len(err.splitlines()) == 1 and "Traceback" not in err
    assert "WARNING" not in out.out + out.err  # MuJoCo's own warning prints are routed away


def test_file_gains_are_the_derived_ones():
    # mjcf/lizard.xml holds the gains make_spec derives for Table 2 (4 significant digits), so
    # the file loaded on its own (e.g. in MuJoCo's viewer) runs with the same servos.
    raw = mujoco.MjModel.from_xml_path(str(paths.mjcf_path("scene.xml")))
    derived = model.compile_model()
    np.testing.assert_allclose(
        raw.actuator_gainprm[:, 0], derived.actuator_gainprm[:, 0], rtol=1e-3
    )
    np.testing.assert_allclose(
        raw.actuator_biasprm[:, :3], derived.actuator_biasprm[:, :3], rtol=1e-3
    )


@pytest.mark.slow
def test_random_gaits_run_or_fail_cleanly():
    # Any parameter vector either runs to finite metrics or stops with one clear error.
    rng = np.random.default_rng(3)
    s = sim.GaitSim()
    ran = 0
    for _ in range(12):
        x = gait.preset("authors").vector() * (1 + rng.uniform(-1.0, 1.0, 9))
        try:
            met = study.measure(s, s.run(gait.GaitParams.from_vector(x)))
        except LizardInputError as e:
            assert "\n" not in str(e)
            continue
        ran += 1
        assert all(math.isfinite(v) for v in met.values() if isinstance(v, float))
        assert met["mujoco_warnings"] == {}
    assert ran >= 3


def test_a_motionless_leg_is_not_a_gait():
    p = gait.preset("authors").as_dict()
    p.update(hip_z_amplitude=0.0, hip_x_amplitude=0.0, hip_y_amplitude=0.0, knee_amplitude=0.0)
    with pytest.raises(LizardInputError, match="never leave the ground"):
        sim.GaitSim().run(gait.GaitParams.from_mapping(p))


def test_yaw_budget_closes(sim_and_run):
    """Where the yaw goes: the segments' angular momenta about the centre of mass add up to
    MuJoCo's whole-body one, and their rate of change is the external moment (to 1e-6)."""
    s, run = sim_and_run
    b = momentum.yaw_budget(s, run)
    summ = b["summary"]
    total = np.abs(b["L_z"]["total"]).max()
    assert summ["sum_matches_total_max_abs"] < 1e-12 * total
    assert summ["closure_max_rel_err"] < 1e-6
    assert set(summ["L_z_amplitude_kg_m2_s"]) == {*momentum.SEGMENTS, "total"}
    # The authors' gait turns its segments together; the tail carries most of the yaw.
    amp = summ["L_z_amplitude_kg_m2_s"]
    assert summ["total_over_sum"] > 0.5
    assert amp["tail"] == max(amp[k] for k in momentum.SEGMENTS)
