"""The cross-check against the authors' code, without Octave (CI has none).

The numbers pinned here were derived by running the authors' RunLizard.m and gMat/A*Mat
under GNU Octave 7 (``lizard-mj crosscheck``) for their published x; none of their files is
used.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from lizard_mj.biomech.gait import GaitConfig, preset
from lizard_mj.biomech.model import MORPHOLOGIES, compile_model
from lizard_mj.crosscheck import authors_run, compare, dynamics, slips, study
from lizard_mj.errors import LizardInputError

CFG = GaitConfig()
MORPH = MORPHOLOGIES["authors-code"]


@pytest.fixture(scope="module")
def model():
    return compile_model(MORPH)


@pytest.fixture(scope="module")
def replica(model):
    plan = compare.their_plan(preset("authors"), CFG, 1000)
    return compare.sliding_pin(model, plan, MORPH.link("hind_foot")[0], CFG.hind_ankle_angle, 4)


def test_sliding_replica_reproduces_their_stride(replica):
    """Their code, published x: 120.0104 mm per period, each hind foot down 37.1 %, both up
    25.8 %, stride width 39.882 mm, hip height 30.8333 mm, the drawn toe sliding 2.88 mm."""
    m = compare.gait_metrics(
        replica["points"],
        replica["cont"],
        replica["com"],
        replica["ground"],
        1000,
        CFG.period / 1000,
    )
    assert m["stride_length_mm"] == pytest.approx(120.01036762632705, rel=1e-9)
    assert m["duty_factor"] == pytest.approx(0.371, abs=1e-12)
    assert m["both_feet_up"] == pytest.approx(0.258, abs=1e-12)
    assert m["stride_width_mm"] == pytest.approx(39.88224061010064, rel=1e-9)
    assert m["hip_height_mm"] == pytest.approx(30.833303838235533, rel=1e-9)
    slide = compare.toe_slide(replica["points"], replica["cont"], CFG.period / 1000)
    assert 2.8 < slide["max_mm"] < 2.95 and slide["end_mm"] < 0.35


def test_slide_is_the_swing_ankle_pin(model, replica):
    """The slide comes from the pin holding the toe drawn with the swing ankle angle: in a
    stance, the drawn toe minus the touch-down point is L_foot (cos 135 deg - cos theta) along
    the foot (theta the stance ankle angle), plus the one-step yaw lag."""
    cont = replica["cont"]
    on = cont == 1
    a = int(np.flatnonzero(on & ~np.roll(on, 1))[2])
    b = a + int(np.argmin(on[a:]))
    theta = replica["q"][a:b, 25]
    L = MORPH.link("hind_foot")[0]
    along = L * (np.cos(theta) - math.cos(CFG.hind_ankle_angle))  # their x: the foot's axis
    drawn = replica["points"][a:b, 15, 0] - replica["points"][a, 15, 0]
    # The yaw lag adds a small term; the slide itself is the ankle term.
    assert np.abs(drawn - along).max() < 0.1 * np.abs(along).max()
    assert np.abs(along).max() > 2.5e-3


def test_their_coordinates_map_onto_our_model(model, replica):
    """Their joint points from our model through the coordinate map equal MuJoCo's own
    kinematics of the mapped pose (root slides, ankles made relative)."""
    qpos = compare.their_to_ours(model, replica["q"][[500, 1700, 3300]])
    pts = compare.our_points(model, qpos)
    d = mujoco.MjData(model)
    for k in range(3):
        d.qpos[:] = qpos[k]
        mujoco.mj_kinematics(model, d)
        z0 = model.body("anterior").pos[2]
        toe = compare.HEADING @ (d.site("hind_left_toe").xpos - [0, 0, z0])
        assert np.allclose(pts[k, 15], toe, atol=1e-12)
    # And the foot keeps the world orientation their angles give.
    d.qpos[:] = qpos[0]
    mujoco.mj_kinematics(model, d)
    q = replica["q"][500]
    R = compare.HEADING @ compare._rzxy(q[[23]], q[[24]], q[[25]])[0]
    assert np.allclose(d.body("hind_left_foot").xmat.reshape(3, 3), R, atol=1e-12)


def test_gravity_and_body_inertia_match_their_matrices(replica):
    """gMat and A1Mat..A15Mat (their code) at step 500 of the published gait, box segments."""
    m = compile_model(dataclasses.replace(MORPH, segment_shape="box"))
    m.dof_armature[:] = 0.0
    dyn = dynamics.dynamics_in_their_coordinates(m, replica["q"][499], np.zeros(33))
    d = mujoco.MjData(m)
    d.qpos[:] = dyn["qpos"]
    mujoco.mj_forward(m, d)
    g = dyn["Jm"].T @ d.qfrc_bias
    theirs = {20: -1.0960907620958851e-04, 22: -2.7597476209588507e-05, 27: 7.8834609702615040e-05}
    for k, v in theirs.items():
        assert g[k] == pytest.approx(v, rel=1e-8)
    diag = np.diag(dyn["A"])
    for k, v in {
        2: 6.6464296149552045e-05,
        3: 1.7876198784590916e-05,
        4: 4.2700416666666665e-06,
    }.items():
        assert diag[k] == pytest.approx(v, rel=1e-3)


def test_flight_rule_frees_the_virtual_joints(model, replica):
    """Their flight rule: the virtual joints' torques vanish and the others follow A qdd + b."""
    dq = np.gradient(replica["q"], CFG.period / 1000, axis=0)
    i = 3200
    dyn = dynamics.dynamics_in_their_coordinates(model, replica["q"][i], dq[i])
    tau, acc = dynamics.flight_torques(dyn, np.zeros(33))
    assert np.abs(tau[:3]).max() < 1e-12 * max(1.0, np.abs(tau).max())
    assert np.all(np.isfinite(acc))


def test_box_segments_take_the_cuboid_inertia():
    m = compile_model(dataclasses.replace(MORPH, segment_shape="box"))
    L, W, M = MORPH.link("body2")
    b = m.body("posterior").id
    assert sorted(m.body_inertia[b]) == pytest.approx(
        sorted([M * (L**2 + W**2) / 12] * 2 + [M * W**2 / 6]), rel=1e-9
    )
    with pytest.raises(LizardInputError, match="segment shape"):
        dataclasses.replace(MORPH, segment_shape="sphere").validate()


SYNTHETIC = """x = [1;2;3];
PeriodTime = 0.03;
RunNum = PeriodNum*4;
for i=1:RunNum
    Tor(:,i) = DynEquAndVirJ(a, b);
    TorFor(:,i) = ConDynEquAndVirJForHind(1, a);
    TorFor(:,i) = ConDynEquAndVirJForHind(-1, a);
end
%% Animation
plot(1)
"""


def test_derived_script_replaces_x_and_wraps_the_torque_calls():
    s = authors_run.derived_script(
        SYNTHETIC, np.arange(9.0), periods=2, window=(10, 20), out_mat="/tmp/o.mat"
    )
    assert "x = [0.0; 1.0; 2.0; 3.0; 4.0; 5.0; 6.0; 7.0; 8.0];" in s
    assert "RunNum = PeriodNum*2;" in s and "plot(1)" not in s
    assert s.count("if (i >= XC_W0) && (i <= XC_W1)") == 3
    assert "XC_W0 = 10; XC_W1 = 20;" in s and "save('-v7', '/tmp/o.mat'" in s
    with pytest.raises(LizardInputError, match=r"not the published version|no single"):
        authors_run.derived_script(
            SYNTHETIC.replace("x = [1;2;3];", ""),
            np.zeros(9),
            periods=4,
            window=(0, -1),
            out_mat="o",
        )


def test_torque_window_is_checked():
    assert study.parse_window("3170:3200") == (3170, 3199)
    for bad in ("5:2", "0:10", "a:b", "3:4002", "3:1000"):
        with pytest.raises(LizardInputError, match="`torque_window`"):
            study.parse_window(bad)


def test_default_gaits_run_in_our_model():
    names = [n for n, _ in study.default_gaits()]
    assert len(names) == 5 and names[0] == "authors"


def test_cli_needs_octave_and_their_repository(tmp_path, monkeypatch):
    from lizard_mj.cli import main

    fake = tmp_path / "repo"
    fake.mkdir()
    for f in authors_run.REQUIRED_FILES:
        (fake / f).write_text("% not theirs\n")
    out = tmp_path / "out"
    monkeypatch.setenv("PATH", str(tmp_path / "nowhere"))
    monkeypatch.delenv("LIZARD_MJ_OCTAVE", raising=False)
    assert main(["crosscheck", "--authors-repo", str(fake), "--out", str(out)]) == 2
    assert main(["crosscheck", "--authors-repo", str(tmp_path / "none"), "--out", str(out)]) == 2
    (fake / "PosJ.m").unlink()
    assert main(["crosscheck", "--authors-repo", str(fake), "--out", str(out)]) == 2
    assert not out.exists()


@pytest.mark.parametrize("name", ["authors", "optimum"])
def test_sliding_pin_reference_is_their_stride(name):
    """Our own plan and kinematics with the authors' sliding pin, at their step T/1000, give
    their stride (the published gait's 120.0104 mm pinned above, to 1e-9) and their stance
    flags exactly; the paper's fixed tiptoe strides 8.7 % longer."""
    from lizard_mj.biomech.kinematic_stance import kinematic_stride, sliding_pin
    from lizard_mj.biomech.sim import GaitSim

    p = preset(name)
    cfg = GaitConfig(periods=4)
    s = GaitSim(MORPHOLOGIES["authors-code"], cfg, timestep=cfg.period / 1000)
    plan = s.plan(p)
    rep = compare.sliding_pin(
        s.model, compare.their_plan(p, cfg, 1000), s.hind_foot_len, cfg.hind_ankle_angle, 4
    )
    slid = kinematic_stride(s, plan, pin="sliding")["stride_length_mm"]
    n = s.n_period
    assert slid == pytest.approx(
        np.linalg.norm(rep["com"][-1, :2] - rep["com"][-1 - n, :2]) * 1e3, rel=1e-9
    )
    assert np.array_equal(sliding_pin(s, plan, 4)["cont"], rep["cont"])
    if name == "authors":
        assert slid == pytest.approx(120.01036762632705, rel=1e-9)
        fixed = kinematic_stride(s, plan)["stride_length_mm"]
        assert fixed == pytest.approx(130.48, rel=1e-3)
    with pytest.raises(LizardInputError, match="pin must be"):
        kinematic_stride(s, plan, pin="glued")


def test_leg_inertia_difference_is_traced():
    """Their joint-space inertia at the published plan's first step (numbers read from their
    A1Mat..A15Mat under Octave): the femora's axial moment is a cuboid's across-the-length
    one (slips.their_femur_inertia), and the fore leg joints also carry the fore foot's own
    moment m (L^2 + W^2) / 12 although their foot angles are world-fixed."""
    theirs = {
        "hind_left_hip_y": 7.1062004714e-08,
        "hind_right_hip_y": 3.7295992017e-08,
        "fore_left_shoulder_y": 1.0323333333e-08,
        "fore_left_knee": 7.83e-09,
    }
    morph = MORPHOLOGIES["authors-code"]
    q = compare.their_plan(preset("authors"), GaitConfig(), 1000)[0]

    def diag(m):
        m.dof_armature[:] = 0.0
        A = dynamics.dynamics_in_their_coordinates(m, q, np.zeros(33))["A"]
        return {n: A[compare.THEIR_JOINTS.index(n)][compare.THEIR_JOINTS.index(n)] for n in theirs}

    box = dataclasses.replace(morph, segment_shape="box")
    plain = diag(compile_model(box))
    femur = diag(slips.their_femur_inertia(compile_model(box), morph))
    for n in ("hind_right_hip_y", "fore_left_shoulder_y"):
        assert plain[n] < 0.8 * theirs[n]  # the untraced difference: over 20 %
    for n in ("hind_left_hip_y", "hind_right_hip_y"):
        assert femur[n] == pytest.approx(theirs[n], rel=0.03)  # the hind foot is pitched
    length, width, mass = morph.link("fore_foot")
    own = mass * (length**2 + width**2) / 12
    for n in ("fore_left_shoulder_y", "fore_left_knee"):
        assert femur[n] + own == pytest.approx(theirs[n], rel=1e-6)


def _xlsx(path, a):
    """A minimal spreadsheet: one sheet of numbers (what their Fig 10 files are)."""
    import zipfile

    def ref(r, c):
        s = ""
        c += 1
        while c:
            c, rem = divmod(c - 1, 26)
            s = chr(65 + rem) + s
        return f"{s}{r + 1}"

    rows = "".join(
        f'<row r="{r + 1}">'
        + "".join(f'<c r="{ref(r, c)}"><v>{v!r}</v></c>' for c, v in enumerate(row))
        + "</row>"
        for r, row in enumerate(a.tolist())
    )
    xml = (
        '<worksheet xmlns="http://schemas.openxmlformats.org/spreadsheetml/2006/main">'
        f"<sheetData>{rows}</sheetData></worksheet>"
    )
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("xl/worksheets/sheet1.xml", xml)


def test_fig10_comparison_recovers_a_known_phase_convention(tmp_path):
    """Their panels made from one landscape under a convention: the comparison names it.

    The landscape is f = 3 + A_w^2 cos(b_w - 1) + A_t^2 cos(b_t + 0.5) on their phases;
    ours is the same landscape at our phases read as their b = pi - ours (both joints).
    """
    import json

    import pyarrow as pa
    import pyarrow.parquet as pq

    from lizard_mj.cli import main
    from lizard_mj.crosscheck import fig10

    amps = (0.0, 10.0, 20.0, 30.0)
    repo = tmp_path / "repo"
    repo.mkdir()
    for f in authors_run.REQUIRED_FILES:
        (repo / f).write_text("% not theirs\n")

    def land(aw, at, bw, bt):
        return 3.0 + (aw / 30) ** 2 * np.cos(bw - 1.0) + (at / 30) ** 2 * np.cos(bt + 0.5)

    b = 2 * np.pi * np.arange(40) / 40
    for i, j in fig10.PLACES:
        _xlsx(
            repo / f"Fig.10 {i}_{j}.xlsx",
            land(amps[i - 1], amps[j - 1], *np.meshgrid(b, b, indexing="ij")),
        )
    rows = []
    for aw in amps:
        for at in amps:
            for pw in 2 * np.pi * np.arange(8) / 8:
                for pt in 2 * np.pi * np.arange(8) / 8:
                    rows.append(
                        {
                            "index": len(rows),
                            "waist_amplitude_deg": aw,
                            "tail_amplitude_deg": at,
                            "waist_phase_rad": pw,
                            "tail_phase_rad": pt,
                            "cost_eq21": land(aw, at, np.pi - pw, np.pi - pt),
                            "ok": True,
                        }
                    )
    table = pa.Table.from_pylist(rows).replace_schema_metadata(
        {b"lizard_mj": json.dumps({"sweep": "fig10"}).encode()}
    )
    pq.write_table(table, tmp_path / "fig10.parquet")
    res = fig10.compare(
        fig10.read_our_table(tmp_path / "fig10.parquet"), fig10.read_authors_fig10(repo)
    )
    assert res["best_convention"] == "waist -b + 180 deg, tail -b + 180 deg"
    assert res["conventions"][res["best_convention"]]["mean_rho"] == pytest.approx(1.0)
    assert res["waist_dominance"]["ours"] == pytest.approx(res["waist_dominance"]["theirs"])
    ev = res["axes_evidence"]
    assert ev["1_2"]["down_columns"] == 0.0 and ev["2_1"]["along_rows"] == 0.0
    # the command, with no Octave: the comparison alone
    out = tmp_path / "out"
    argv = ["crosscheck", "--authors-repo", str(repo), "--out", str(out), "--quiet"]
    assert main([*argv, "--no-gaits", "--fig10", str(tmp_path / "fig10.parquet")]) == 0
    doc = json.loads((out / "crosscheck.json").read_text())
    assert doc["gaits"] == [] and doc["fig10"]["best_convention"] == res["best_convention"]
    assert (out / "fig10_vs_authors.png").is_file()
    # bad input: one line, exit 2, nothing written
    bad = tmp_path / "bad"
    assert main([*argv[:3], "--out", str(bad), "--no-gaits"]) == 2
    assert (
        main([*argv[:3], "--out", str(bad), "--no-gaits", "--fig10", str(repo / "RunLizard.m")])
        == 2
    )
    (repo / "Fig.10 4_4.xlsx").write_text("not a zip")
    assert (
        main(
            [*argv[:3], "--out", str(bad), "--no-gaits", "--fig10", str(tmp_path / "fig10.parquet")]
        )
        == 2
    )
    assert not bad.exists()


def test_their_two_inertia_slips_reproduce_their_matrix():
    """Their joint-space inertia at the published plan's first step (entries read from their
    A1Mat..A15Mat under Octave 7) is our model's with both slips built in (slips.py: their
    femur term and each foot's inertia turning with the tibia), to 1e-9 of each entry; without
    them up to 27 % apart."""
    from lizard_mj.crosscheck.slips import TOKEN, their_slips_model

    theirs = {
        ("hind_left_hip_y", "hind_left_hip_y"): 7.106200471419365e-08,
        ("fore_left_shoulder_y", "fore_left_shoulder_y"): 1.0323333333333333e-08,
        ("fore_left_knee", "fore_left_knee"): 7.83e-09,
        ("fore_left_knee", "fore_left_ankle_z"): 3.1688267975901635e-09,
        ("hind_left_knee", "hind_left_ankle_y"): -1.097505574254499e-09,
        ("hind_right_ankle_x", "hind_right_ankle_x"): 2.3758333333333346e-09,
        ("root_yaw", "hind_left_hip_z"): 2.1948022778888457e-07,
    }
    q = compare.their_plan(preset("authors"), GaitConfig(), 1000)[0]
    J = compare.THEIR_JOINTS

    def entries(m):
        A = dynamics.dynamics_in_their_coordinates(m, q, np.zeros(33))["A"]
        return {k: A[J.index(k[0]), J.index(k[1])] for k in theirs}

    slipped = their_slips_model(MORPH)
    for k, v in entries(slipped).items():
        assert v == pytest.approx(theirs[k], rel=1e-9), k
    box = compile_model(dataclasses.replace(MORPH, segment_shape="box"))
    box.dof_armature[:] = 0.0
    off = {k: abs(v / theirs[k] - 1) for k, v in entries(box).items()}
    assert max(off.values()) > 0.25
    # the carriers add no weight and the feet keep theirs
    assert slipped.body_subtreemass[0] == pytest.approx(box.body_subtreemass[0], rel=1e-9)
    assert slipped.body_inertia[slipped.body("hind_left_foot").id].tolist() == [TOKEN] * 3


def test_the_slipped_model_s_bias_is_its_own_lagrangian():
    """With the carriers' token inertia taken out, A qdd + b in their coordinates is the
    slipped model's inverse dynamics (mj_inverse) with the real feet's token share removed:
    A and b belong to one kinetic energy."""
    from lizard_mj.crosscheck.slips import their_slips_model

    m = their_slips_model(MORPH)
    rng = np.random.default_rng(3)
    q = compare.their_plan(preset("authors"), GaitConfig(), 1000)[10] + rng.normal(0, 0.2, 33)
    dq, d2q = rng.normal(0, 5.0, 33), rng.normal(0, 50.0, 33)
    dyn = dynamics.dynamics_in_their_coordinates(m, q, dq)
    tau_theirs = dyn["A"] @ d2q + dyn["bias"]
    # the same by mj_inverse on our coordinates, its token share taken out as above
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = dyn["qpos"], dyn["qvel"]
    d.qacc[:] = dyn["Jm"] @ d2q + dyn["curv"]
    mujoco.mj_inverse(m, d)
    jr, jrd = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    tau = d.qfrc_inverse.copy()
    for limb, side in compare.spin_ankles(m):
        foot = m.body(f"{limb}_{side}_foot").id
        mujoco.mj_jacBody(m, d, None, jr, foot)
        mujoco.mj_jacDot(m, d, None, jrd, d.xpos[foot], foot)
        tau -= m.body_inertia[foot][0] * jr.T @ (jr @ d.qacc + jrd @ d.qvel)
    ours = dyn["Jm"].T @ tau
    assert np.abs(ours - tau_theirs).max() < 1e-9 * np.abs(tau_theirs).max()
