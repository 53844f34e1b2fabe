"""Physics checks of the three-link model (paper section 2, appendix A1)."""

from __future__ import annotations

import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest

from lizard_mj import reference
from lizard_mj.errors import LizardInputError
from lizard_mj.three_link import appendix_a1, grf, model, optimize, study
from lizard_mj.three_link.sim import TheoryConfig, ThreeLinkSim, Undulation

# Near the optimum of variant (a) (lizard-mj theory --variant a) and a generic gait.
X_NEAR_OPT = np.array([math.radians(28), -3.12, math.radians(28), 3.12])
X_GENERIC = np.array([0.45, -2.5, 0.3, 2.0])


@pytest.fixture(scope="module")
def sim() -> ThreeLinkSim:
    return ThreeLinkSim()


def world_yaw_inertia(m: mujoco.MjModel, body: int) -> float:
    """Inertia about the world z axis through the body's COM, from the principal frame."""
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, m.body_iquat[body])
    R = R.reshape(3, 3)
    return float((R @ np.diag(m.body_inertia[body]) @ R.T)[2, 2])


# ------------------------------------------------------------------------------ model
def test_model_dimensions_and_names():
    m = model.compile_model()
    assert (m.nq, m.nv, m.nu, m.nbody) == (5, 5, 3, 4)
    joints = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(m.njnt)]
    acts = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(m.nu)]
    assert tuple(joints) == model.JOINTS
    assert tuple(acts) == model.ACTUATORS
    # Each actuator is named like the joint it drives.
    for i, name in enumerate(acts):
        assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, m.actuator_trnid[i, 0]) == name
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert m.key("home").qvel[0] == pytest.approx(4.0)


@pytest.mark.parametrize("name", list(model.VARIANTS))
def test_masses_and_inertia_are_homogeneous_cylinders(name):
    morph = model.variant(name)
    m = model.compile_model(morph)
    for link, mass, inertia in zip(
        model.LINKS, morph.masses, morph.cylinder_yaw_inertia(), strict=True
    ):
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, link)
        assert m.body_mass[b] == pytest.approx(mass, rel=1e-12)
        assert world_yaw_inertia(m, b) == pytest.approx(inertia, rel=1e-9)
    assert m.body_subtreemass[1] == pytest.approx(sum(morph.masses), rel=1e-12)


@pytest.mark.parametrize("name", list(model.VARIANTS))
def test_servo_gains_follow_the_morphology(name):
    """kp = w^2 M_ii and kv = 2 zeta w M_ii for each variant's own inertia (mjcf/README.md)."""
    m = model.compile_model(model.variant(name))
    inertia = model.servo_inertia(m)
    w = model.SERVO_BANDWIDTH
    for i, act in enumerate(model.ACTUATORS):
        assert m.actuator_gainprm[i, 0] == pytest.approx(w**2 * inertia[act], rel=1e-9)
        assert -m.actuator_biasprm[i, 2] == pytest.approx(2 * w * inertia[act], rel=1e-9)


FIG5 = {  # caption of Fig 5: l1, l2, l3 (mm), m1, m2, m3 (g)
    "a": (66, 42, 84, 4.0, 4.0, 2.0),
    "b": (60, 40, 92, 4.0, 4.0, 2.0),
    "c": (72, 42, 78, 4.0, 4.0, 2.0),
    "d": (66, 42, 84, 4.2, 4.0, 1.8),
    "e": (66, 42, 84, 3.8, 4.0, 2.2),
}


@pytest.mark.parametrize("name", list(FIG5))
def test_variant_geometry_is_fig5(name):
    l1, l2, l3, m1, m2, m3 = FIG5[name]
    m = model.compile_model(model.variant(name))
    for link, length, mass in (("anterior", l1, m1), ("posterior", l2, m2), ("tail", l3, m3)):
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, link)
        assert 2e3 * m.geom_size[g, 1] == pytest.approx(length, abs=1e-9)  # half-length
        b = m.geom_bodyid[g]
        assert 1e3 * m.body_mass[b] == pytest.approx(mass, abs=1e-12)
    # Joints sit at the posterior body's ends; each link's COM at its middle.
    for link, sign, length in (("anterior", 1, l1), ("tail", -1, l3)):
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, link)
        assert 1e3 * m.body_pos[b, 0] == pytest.approx(sign * l2 / 2, abs=1e-9)
        assert 1e3 * m.body_ipos[b, 0] == pytest.approx(sign * length / 2, abs=1e-9)


def test_bad_morphology_and_variant():
    with pytest.raises(LizardInputError, match="anterior length"):
        model.Morphology(lengths=(-0.066, 0.042, 0.084)).validate()
    with pytest.raises(LizardInputError, match="tail mass"):
        model.Morphology(masses=(0.004, 0.004, 0.0)).validate()
    with pytest.raises(LizardInputError, match="unknown variant"):
        model.variant("z")
    with pytest.raises(LizardInputError, match="finite"):
        Undulation.from_vector(np.array([np.nan, 0, 0.1, 0]))


# ------------------------------------------------------------------------------ inputs
def test_grf_profile_shape():
    cfg = TheoryConfig()
    t = np.linspace(0, cfg.period, 3681)
    fx, fy, side, _ = grf.grf(t, cfg.period)
    assert np.mean(side != 0) == pytest.approx(0.4, abs=1e-3)  # two feet, 20 % each
    assert np.max(fx) == pytest.approx(0.03, rel=1e-3)
    assert np.max(np.abs(fy)) == pytest.approx(0.02, rel=1e-6)
    # Toward the midline: the left foot (+y) pushes toward -y, the right toward +y.
    assert np.all(fy[side == grf.LEFT] <= 0) and np.all(fy[side == grf.RIGHT] >= 0)
    # Net fore-aft impulse over a stance is zero (braking, then propulsion).
    assert abs(np.trapezoid(fx, t)) < 1e-9


def test_grf_matches_fig4_reference():
    try:
        ref = reference.grf_profile()
    except reference.ReferenceDataMissingError as exc:
        pytest.skip(str(exc))
    period = 0.092
    # Fig 4's axis: 0.1 units a stride, a right mid-stance at 0 (see lizard_mj/three_link/grf.py).
    t = ref["time_axis"] * period / 0.1
    fx, fy, _, _ = grf.grf(t, period, first_stance="right")
    assert np.max(np.abs(fx - ref["grf_x_N"])) < 2e-3
    assert np.max(np.abs(fy - ref["grf_y_N"])) < 2e-3


def test_sine_phase_fit_recovers_phase():
    p = np.linspace(0, 4 * np.pi, 500, endpoint=False)
    amp, ph = reference.sine_phase(p, 0.7 * np.sin(p - 1.9) + 0.1)
    assert amp == pytest.approx(0.7) and ph == pytest.approx(-1.9)


# ------------------------------------------------------------------------------ physics
def test_no_mujoco_warning_and_periodic(sim):
    evs = sim.evaluate(np.vstack([X_NEAR_OPT, X_GENERIC, np.zeros(4)]))
    for ev in evs:
        assert ev.warnings == {}
        assert np.all(np.degrees(ev.tracking_rms) < 2.0)  # soft servos: see mjcf/README.md
    longer = ThreeLinkSim(cfg=TheoryConfig(warmup_periods=2))
    ev2 = longer.evaluate(X_GENERIC[None])[0]
    assert ev2.periodicity < 1e-5
    assert ev2.cost == pytest.approx(evs[1].cost, rel=1e-5)


def test_deterministic(sim):
    a = sim.evaluate(X_GENERIC[None])[0]
    b = sim.evaluate(X_GENERIC[None])[0]
    assert a.cost == b.cost
    np.testing.assert_array_equal(a.series["waist_torque"], b.series["waist_torque"])


def test_unstable_timestep_is_reported_not_returned():
    bad = ThreeLinkSim(timestep=4.6e-4)  # 200 steps a period: the servos' fast mode blows up
    with pytest.raises(LizardInputError, match=r"unstable|diverged"):
        bad.evaluate(X_GENERIC[None])


def test_momentum_conserved_without_external_forces():
    """GRF off and the ground-moment servo off: only internal torques act."""
    cfg = TheoryConfig(fx_peak=0.0, fy_peak=0.0)
    s = ThreeLinkSim(cfg=cfg, nthread=1)
    m = s.model
    i = s.act["root_yaw"]
    m.actuator_gainprm[i, 0] = 0.0
    m.actuator_biasprm[i, :] = 0.0
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, s.initial_state(X_GENERIC), int(mujoco.mjtState.mjSTATE_FULLPHYSICS))
    U = s.controls(X_GENERIC)
    mass = m.body_subtreemass[1]
    lin, ang, waist = [], [], []
    for k in range(0, 4000):
        d.ctrl[:] = U[k, : m.nu]
        mujoco.mj_step(m, d)
        mujoco.mj_subtreeVel(m, d)
        lin.append(mass * d.subtree_linvel[1, :2].copy())
        ang.append(d.subtree_angmom[1, 2])
        waist.append(d.qpos[3])
    lin, ang = np.array(lin), np.array(ang)
    # The servos really move the body: the waist swings through tens of degrees...
    assert np.degrees(np.ptp(waist)) > 20
    assert np.max(np.abs(lin - lin[0])) < 1e-9 * np.abs(lin[0]).max()
    # ...and the angular momentum about the COM stays put (scale: pelvis I * yaw rate).
    scale = 2e-5 * 0.35 * 2 * np.pi / cfg.period
    assert np.max(np.abs(ang - ang[0])) < 1e-8 * scale


def test_inverse_dynamics_reproduces_forward_forces_rk4(sim):
    """mj_inverse at each step's midpoint state = the servo torque the step integrated."""
    state, sens, _ = sim.rollout(X_GENERIC[None])
    state, sens = state[0], sens[0]
    tau = sim.step_average_torques(X_GENERIC, state, sens)  # waist, tail, root_yaw
    inv = sim.inverse_dynamics(X_GENERIC, state)
    rel = np.abs(inv[:, [3, 4, 2]] - tau).max(0) / np.abs(tau).max(0)
    # Second-order schemes on both sides: 0.2 % of the peak at dt = 2.5e-5 s.
    assert np.all(rel < 5e-3), rel
    # The unactuated root slides carry exactly the applied GRF, nothing else.
    grf_xy = np.column_stack([sim.fx, sim.fy])
    assert np.abs(inv[:, :2] - grf_xy).max() < 1e-3 * 0.03


@pytest.mark.parametrize("x", [X_GENERIC, X_NEAR_OPT, np.zeros(4)])
def test_paper_appendix_a1_equations_reproduce_mujoco(sim, x):
    """The paper's own Newton-Euler equations (Eqs 22-36), solved independently of MuJoCo on
    the trajectory MuJoCo produced, give the same waist and tail torques and the same GRM."""
    err = appendix_a1.compare_with_mujoco(sim, x)
    # Relative to each signal's own peak. Near the optimum the torques are only ~4e-4 N m and
    # the 1e-5 N m discretisation floor (mjcf/README.md) is a few per cent of them.
    tol = 5e-2 if x is X_NEAR_OPT else 5e-3
    assert max(err.values()) < tol, err


def test_inverse_dynamics_exact_with_euler_invdiscrete():
    """With Euler and mjENBL_INVDISCRETE, mj_inverse reproduces the forward pass to roundoff."""
    s = ThreeLinkSim(integrator="Euler", nthread=1)
    m = s.model
    m.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_INVDISCRETE)
    d, di = mujoco.MjData(m), mujoco.MjData(m)
    mujoco.mj_setState(m, d, s.initial_state(X_GENERIC), int(mujoco.mjtState.mjSTATE_FULLPHYSICS))
    U = s.controls(X_GENERIC)
    worst, scale = 0.0, 0.0
    for k in range(2000):
        d.ctrl[:] = U[k, : m.nu]
        d.xfrc_applied[:] = U[k, m.nu :].reshape(-1, 6)
        mujoco.mj_forward(m, d)
        q, v, fwd = d.qpos.copy(), d.qvel.copy(), d.qfrc_actuator.copy()
        mujoco.mj_step(m, d)
        di.qpos[:], di.qvel[:] = q, v
        di.qacc[:] = (d.qvel - v) / m.opt.timestep
        di.xfrc_applied[:] = U[k, m.nu :].reshape(-1, 6)
        mujoco.mj_inverse(m, di)
        worst = max(worst, float(np.abs(di.qfrc_inverse[2:] - fwd[2:]).max()))
        scale = max(scale, float(np.abs(fwd).max()))
    assert worst < 1e-9 * scale


def test_timestep_convergence_at_optimum():
    """Halving the step moves the cost near the optimum by well under 5 %."""
    a = ThreeLinkSim().evaluate(X_NEAR_OPT[None])[0]
    b = ThreeLinkSim(timestep=1.25e-5).evaluate(X_NEAR_OPT[None])[0]
    assert b.cost == pytest.approx(a.cost, rel=0.05)


# ------------------------------------------------------------------------------ optimum
def test_optimizer_finds_s_shape_from_c_start():
    s = ThreeLinkSim()
    c_start = (math.radians(15), 0.0, math.radians(15), math.pi)  # waist and tail opposite: C
    ev0 = s.evaluate(np.array([c_start]))[0]
    assert study.s_shape_fraction(ev0) < 0.5
    res = optimize.optimize(s, starts=(c_start,))
    ev = res.evaluation
    assert res.converged
    assert study.s_shape_fraction(ev) > 0.9
    rigid = s.evaluate(np.zeros((1, 4)))[0]
    assert ev.cost < 0.01 * rigid.cost
    # Both links counter-rotate against the pelvis: phases near +-pi, amplitudes near 28 deg.
    assert abs(math.remainder(res.x[1] - math.pi, 2 * math.pi)) < 0.2
    assert abs(math.remainder(res.x[3] - math.pi, 2 * math.pi)) < 0.2
    assert 20 < math.degrees(res.x[0]) < 35


def test_grm_bound_is_respected():
    s = ThreeLinkSim()
    rigid = s.evaluate(np.zeros((1, 4)))[0]
    bound = 0.001
    res = optimize.optimize(
        s, starts=((math.radians(28), math.pi, math.radians(28), math.pi),), grm_bound=bound
    )
    assert res.converged
    assert res.evaluation.grm_peak <= bound * 1.01  # imposed at 184 instants a period
    assert res.evaluation.grm_peak < rigid.grm_peak


def test_first_stance_flip_changes_little():
    """Swapping which foot is down at t = 0 moves only the small GRF: the cost barely moves."""
    a = ThreeLinkSim(cfg=TheoryConfig()).evaluate(X_GENERIC[None])[0]
    b = ThreeLinkSim(cfg=replace(TheoryConfig(), first_stance="right")).evaluate(X_GENERIC[None])[0]
    assert a.cost == pytest.approx(b.cost, rel=0.05)
    assert a.cost != b.cost


def test_cost_split_agrees_with_the_appendix_a1_torques(sim):
    """Section 2C's split of Eq 2 into the joints' net moment on the pelvis and their uneven
    share, from MuJoCo's servo torques, against the same split of the torques that the
    paper's Newton-Euler equations give on that trajectory (no MuJoCo in that solve)."""
    ev, a1 = appendix_a1.on_mujoco_run(sim, X_GENERIC)
    split = study.cost_split(sim, ev)
    w, n = sim.window, sim.cfg.measure_periods
    tw, tt = a1["waist_torque"][w], a1["tail_torque"][w]
    assert split["sum_part"] == pytest.approx(np.sum((tw + tt) ** 2) / 2 * sim.dt / n, rel=1e-2)
    assert split["difference_part"] == pytest.approx(
        np.sum((tw - tt) ** 2) / 2 * sim.dt / n, rel=1e-2
    )
    # Both parts carry real weight at this gait (the split is not trivially one-sided).
    assert min(split.values()) > 1e-3 * max(split.values())


def test_grm_min_mode_bounds_at_the_smallest_reachable_peak():
    s = ThreeLinkSim()
    gmin, xmin = study.grm_min(s, starts=((math.radians(30), math.pi, math.radians(30), math.pi),))
    rigid = s.evaluate(np.zeros((1, 4)))[0]
    assert gmin < 0.05 * rigid.grm_peak  # the S-shape nearly cancels the ground moment
    assert s.evaluate(xmin[None])[0].grm_peak == pytest.approx(gmin, rel=1e-9)


def test_integrator_check_reports_every_integrator():
    check = study.integrator_check(model.variant("a"), TheoryConfig(), X_NEAR_OPT, None)
    assert set(check) == {*study.INTEGRATORS, "RK4_half_timestep"}
    assert check["RK4_half_timestep"]["timestep_s"] == pytest.approx(1.25e-5)
    for v in check.values():
        assert v["warnings"] == 0 and v["optimum"]["converged"]
        # The integrator does not change the answer (docs/models.md, integrator_check).
        assert abs(v["optimum_shift_vs_RK4"]["waist_phase_T"]) < 0.01
        assert abs(v["optimum_shift_vs_RK4"]["waist_amplitude_deg"]) < 1.0
