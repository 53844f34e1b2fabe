"""The free trunk (lizard_mj.biomech.free): weight on the feet, a ground that only pushes."""

from __future__ import annotations

import json
import signal
import time
from pathlib import Path

import faults_helpers
import free_helpers
import numpy as np
import pytest

from lizard_mj.biomech import free_study, gait, standing
from lizard_mj.biomech.free import FreeSim
from lizard_mj.biomech.model import COST_JOINTS
from lizard_mj.cli import main
from lizard_mj.errors import LizardInputError

STEP = 3e-5  # T / 1000, the authors' step: a quick free run


@pytest.fixture(scope="module")
def free():
    return FreeSim(timestep=STEP)


@pytest.fixture(scope="module")
def authors_run(free):
    return free.run(gait.preset("authors"), residual_scale=1.0, periods=2)


def test_a_standing_lizard_puts_its_weight_on_its_feet():
    """Servos hold a standing posture; nothing else acts: the feet carry m g, the body is still."""
    s = FreeSim()  # the model's own step
    r = standing.stand(s, 0.2)
    assert r["vertical_force_N"] == pytest.approx(r["body_weight_N"], rel=1e-4)
    assert r["least_normal_force_N"] >= 0.0
    assert r["tilt_max_rad"] < 1e-3
    assert r["warnings"] == {}


def test_the_ground_only_pushes_within_the_cone(free, authors_run):
    r = authors_run
    assert r.stance.any(), "the feet never touched"
    fz = r.grf[..., 2]
    assert fz.min() >= 0.0  # a flat floor: the vertical force is the normal force
    horizontal = np.linalg.norm(r.grf[..., :2], axis=-1)
    assert (horizontal <= free.mu * fz * (1 + 1e-9) + 1e-15).all()
    assert r.warnings == {}
    assert r.fell_at is None


def test_inverse_dynamics_reproduce_the_forward_servo_forces(free, authors_run):
    """mj_inverse (discrete-time) on the recorded motion gives the servos' forces, contacts on."""
    assert authors_run.gain_scale is None  # the braced stance: the model's gains throughout
    free_helpers.assert_inverse_reproduces_servo_forces(free, authors_run)


def test_the_free_eq21_cost_does_not_depend_on_the_step():
    """The acting servo forces are the motion's: Eq 21 at T/1500 and T/3000 within 2 %.

    The braced hind ankles' start forces swing from step to step (their mean square falls
    with the step); the force that acts over a step, the one recorded, does not.
    """
    costs = []
    for step in (2e-5, 1e-5):
        s = FreeSim(timestep=step)
        run = s.run(gait.preset("authors"), residual_scale=1.0, periods=3)
        met = free_study.measure(s, run)
        start = run.act_force + s.implicit_share(run.qvel, np.roll(run.qvel, -1, axis=0))
        cost_act = [s.model.actuator(n).id for n in COST_JOINTS]
        w = slice(run.window.start, run.window.stop - 1)
        start_cost = float((start[w][:, cost_act] ** 2).sum(axis=1).mean())
        costs.append((met["cost_eq21"], start_cost))
    (a, a_start), (b, b_start) = costs
    assert b == pytest.approx(a, rel=0.02)
    assert a_start > 3 * a and b_start < 0.7 * a_start  # what the start forces would give


def test_free_runs_are_bit_identical(free, authors_run):
    again = free.run(gait.preset("authors"), residual_scale=1.0, periods=2)
    for name in ("qpos", "qvel", "act_force", "grf"):
        np.testing.assert_array_equal(getattr(again, name), getattr(authors_run, name))


def test_residuals_and_feet_carry_the_weight_over_a_period(free, authors_run):
    """Vertical momentum: feet + residual servo - m g over the run = the change of m v_z."""
    r = authors_run
    z_act = free.residual_act[0]
    mass = free.morph.total_mass
    n = len(r.t) - 1
    impulse = (r.grf[:n, :, 2].sum(axis=1) + r.act_force[:n, z_act]).sum() * free.dt
    change = mass * (r.com_vel[n, 2] - r.com_vel[0, 2])
    weight_impulse = mass * 9.81 * n * free.dt
    assert impulse - weight_impulse == pytest.approx(change, abs=0.02 * weight_impulse)


def test_gait_trunk_free_writes_the_rail_keys_and_its_own(tmp_path, capsys):
    out = tmp_path / "free"
    argv = ["gait", "--preset", "authors", "--trunk", "free", "--timestep", str(STEP)]
    assert main([*argv, "--periods", "2", "--out", str(out), "--quiet"]) == 0
    rec = json.loads((out / "gait.json").read_text())
    assert rec["trunk"] == "free"
    for key in ("periodicity_error", "residuals", "ground", "table5", "tiptoe_extent_mm"):
        assert key in rec, key
    assert rec["residuals"]["thresholds"]["peak_force_limit_N"] > 0
    assert rec["ground"]["feet"]["left"]["stance_share_pulling"] == 0.0
    # the authors' gait on the floor: its touching toes slide, and the ground brakes it
    assert rec["ground"]["feet"]["left"]["toe_slip_median_m_s"] > 0.05
    assert rec["ground"]["ground_push_m_s"] < 0.0
    assert rec["without_residuals"]["periods_run"] > 0
    assert {p.name for p in out.iterdir()} == {"gait.json", "series.npz", "stance_grf.png"}


@pytest.mark.parametrize(
    ("extra", "says"),
    [
        (["--trunk", "hover"], "--trunk"),
        (["--trunk", "free", "--mu", "0"], "mu"),
        (["--trunk", "free", "--mu", "nan"], "--mu"),
        (["--trunk", "free", "--residuals", "2"], "--residuals"),
        (["--trunk", "free", "--residuals", "0"], "falls over"),
    ],
)
def test_bad_free_trunk_input_is_one_line(extra, says, tmp_path, capsys):
    out = tmp_path / "o"
    argv = ["gait", "--preset", "optimum", "--timestep", str(STEP), "--periods", "3"]
    assert main([*argv, *extra, "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("lizard-mj: error:"), err
    assert says in err[-1]
    assert not out.exists()


def test_optimize_trunk_free_writes_the_optimum_and_its_gait(tmp_path):
    """A short free-trunk search: optimum.json with the rail's keys and the free trunk's."""
    out = tmp_path / "opt"
    argv = ["optimize", "--trunk", "free", "--budget", "12", "--timestep", str(STEP)]
    assert main([*argv, "--workers", "2", "--periods", "3", "--out", str(out), "--quiet"]) == 0
    rec = json.loads((out / "optimum.json").read_text())
    assert rec["trunk"] == "free" and rec["evaluations"] >= 12
    assert rec["periods"] == 3  # each candidate's free run, and the optimum's
    assert rec["settled"]["periods"] == 20  # and the optimum run longer
    if not rec["settled"]["fell"]:
        assert rec["settled"]["feet_impulse_over_mgT"] > 0 and rec["settled"]["speed_m_s"] > 0
    gait_rec = json.loads((out / "gait" / "gait.json").read_text())
    assert gait_rec["config"]["periods"] == 3 and gait_rec["steps_run"] == 3 * 1000
    for key in ("periodicity_error", "residuals", "ground", "table5_within_2sd", "params"):
        assert key in rec, key
    assert rec["objective"] <= rec["authors"]["f"]  # the start is the authors' gait
    assert rec["residual_effort_N2m2"] >= 0
    assert (out / "gait" / "gait.json").is_file()
    assert main([*argv, "--polish", "--out", str(tmp_path / "bad"), "--quiet"]) == 2
    assert not (tmp_path / "bad").exists()


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_stopped_free_search_writes_nothing_and_leaves_no_worker(tmp_path, sig, code):
    """Ctrl-C or SIGTERM mid-search: its exit status, no folder, no process of its pool left."""
    out = tmp_path / "opt"
    argv = ["optimize", "--trunk", "free", "--budget", "400", "--timestep", str(STEP)]
    proc = faults_helpers.start_until(b"eval", *argv, "--workers", "2", "--out", out)
    deadline = time.monotonic() + 30
    while len(kids := _children(proc.pid)) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert len(kids) >= 2, "the search runs no pool"
    time.sleep(0.5)  # into the first generation
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err.decode()
    assert not out.exists()
    deadline = time.monotonic() + 10
    while any(Path(f"/proc/{k}").exists() for k in kids) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not [k for k in kids if Path(f"/proc/{k}").exists()]


def _children(pid: int) -> list[int]:
    """The process ids whose parent is ``pid`` (Linux /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def test_a_free_search_can_hold_the_body_straight(tmp_path):
    out = tmp_path / "straight"
    argv = ["optimize", "--trunk", "free", "--body", "straight", "--budget", "8"]
    assert main([*argv, "--timestep", str(STEP), "--out", str(out), "--quiet"]) == 0
    rec = json.loads((out / "optimum.json").read_text())
    assert rec["body"] == "straight"
    p = rec["params"]
    assert p["waist_amplitude"] == p["tail_amplitude"] == 0.0


def test_sweep_fig10_trunk_free_maps_eq21_and_the_residual_effort(tmp_path):
    """A coarse free-trunk Fig 10: each point is the free trunk's own measurement of that gait,
    a zero-amplitude panel is one gait at every phase, and R gets its own summary."""
    from lizard_mj.biomech import free_study
    from lizard_mj.biomech.sweeps import fig10_vector
    from lizard_mj.store import read_table

    out = tmp_path / "f10"
    argv = ["sweep", "fig10", "--trunk", "free", "--resolution", "2", "--amplitudes", "0", "40"]
    argv += ["--timestep", str(STEP), "--backend", "threads", "--workers", "2"]
    assert main([*argv, "--out", str(out), "--quiet"]) == 0
    rows, meta = read_table(out / "fig10.parquet")
    assert len(rows) == 16 and all(r["ok"] for r in rows)
    assert meta["model"]["trunk"] == "free" and meta["evaluation"]["trunk"] == "free"
    still = [r for r in rows if r["waist_amplitude_deg"] == r["tail_amplitude_deg"] == 0.0]
    assert len({r["cost_eq21"] for r in still}) == 1  # no motion: the phases are one gait
    for r in rows:
        assert r["residual_effort"] >= 0 and 0 <= r["contact_share"] <= 1
        parts = r["cost_waist"] + r["cost_tail"] + r["cost_legs"]
        assert parts == pytest.approx(r["cost_eq21"], rel=1e-12)
    r = rows[-1]
    sim = FreeSim(timestep=STEP)
    run = sim.run(gait.GaitParams.from_vector(fig10_vector(gait.preset("authors").vector(), r)))
    assert free_study.measure(sim, run)["cost_eq21"] == r["cost_eq21"]
    s = json.loads((out / "fig10_summary.json").read_text())
    assert s["residual_effort"]["amplitude_effect"]["waist_over_tail"] > 0
    assert "timestep_check" not in s and "warm_start_check" not in s


@pytest.mark.parametrize(
    ("extra", "says"),
    [
        (["fig13", "--trunk", "free", "--no-warm-start"], "fig10 only"),
        (["fig10", "--mu", "2"], "--trunk free only"),
        (["fig10", "--trunk", "free", "--mu", "0"], "--mu"),
        (["fig10", "--trunk", "free", "--stance", "connect"], "--stance weld"),
        (["fig10", "--trunk", "free", "--no-warm-start"], "--no-warm-start"),
    ],
)
def test_bad_free_trunk_sweep_input_is_one_line(extra, says, tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["sweep", *extra, "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("lizard-mj: error:"), err
    assert says in err[-1]
    assert not out.exists()


def test_sweep_fig13_trunk_free_minimises_eq21_plus_the_residual_cost(tmp_path):
    """Each amplitude's free-trunk search keeps the gait of least Eq 21 + w R + speed penalty,
    and its row carries R and w R beside Eq 21."""
    from lizard_mj.biomech.optimize import SpeedHold, objective
    from lizard_mj.store import read_table

    out = tmp_path / "f13"
    argv = ["sweep", "fig13", "--trunk", "free", "--amplitudes", "10", "20", "--budget", "9"]
    argv += ["--passes", "1", "--timestep", str(STEP), "--workers", "2"]
    assert main([*argv, "--out", str(out), "--quiet"]) == 0
    rows, meta = read_table(out / "fig13.parquet")
    assert meta["model"]["trunk"] == "free" and meta["model"]["residual_weight"] > 0
    assert [r["amplitude_deg"] for r in rows] == [10.0, 20.0]
    for r in rows:
        assert r["ok"] and r["residual_effort"] > 0
        w = meta["model"]["residual_weight"]
        assert r["residual_cost"] == pytest.approx(w * r["residual_effort"], rel=1e-12)
        assert r["objective"] == objective({**r, "ok": True}, SpeedHold())
        assert r["objective"] > r["cost_eq21"]


def test_a_bouncing_foot_s_stride_is_counted_one_period_apart():
    """A foot that touches down twice a period: its stride is a period, not the bounce."""
    from lizard_mj.biomech.free_study import stride_pair

    tds = [{"step": s} for s in (0, 40, 1000, 1040)]
    assert stride_pair(tds, 1000) == (tds[1], tds[3])
    assert stride_pair(tds[:2], 1000) is None  # no touch-down a period before
    assert stride_pair(tds[:1], 1000) is None


def test_the_impulse_term_prices_the_weight_the_feet_leave_to_the_residuals(free, authors_run):
    """f with w_J: the same point's f without it plus w_J J^2, J the residual servo's vertical
    impulse over the period / m g T, which with the feet's is the weight (momentum above)."""
    from lizard_mj.biomech import free_search
    from lizard_mj.biomech.optimize import SpeedHold

    x = gait.preset("authors").vector()
    hold = SpeedHold()
    plain = free_search.evaluate(free, x, hold, 100.0)
    priced = free_search.evaluate(free, x, hold, 100.0, impulse_weight=50.0)
    J = plain["residual_impulse_mgT"]
    assert priced["residual_impulse_mgT"] == J and priced["cost_eq21"] == plain["cost_eq21"]
    assert priced["f"] == pytest.approx(plain["f"] + 50.0 * J**2, rel=1e-12)
    feet = _feet_impulse(free, x)
    assert J + feet == pytest.approx(1.0, abs=0.05)  # a near-periodic period: the two carry m g


def _feet_impulse(free, x) -> float:
    """The feet's vertical impulse over the measured period / m g T (free_study.ground)."""
    from lizard_mj.biomech import free_study

    run = free.run(gait.GaitParams.from_vector(x), residual_scale=1.0)
    return free_study.ground(free, run)["vertical_impulse_over_mgT"]


def test_free_trunk_options_on_the_rail_are_refused(tmp_path, capsys):
    """optimize on the rail would ignore them: one line, exit 2, nothing written."""
    out = tmp_path / "o"
    assert main(["optimize", "--impulse-weight", "10", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["lizard-mj: error: --impulse-weight: for --trunk free only"]
    assert main(["optimize", "--periods", "8", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["lizard-mj: error: --periods: for --trunk free only"]
    assert not out.exists()


@pytest.mark.parametrize("periods", [1, 1001, 2.5, True])
def test_a_free_run_s_periods_are_checked(periods):
    with pytest.raises(LizardInputError, match="periods"):
        FreeSim(timestep=STEP, periods=periods)
