"""report.md and its publication as docs/results.md."""

import json
from pathlib import Path

import numpy as np

from lizard_mj import report

DOCS = Path(__file__).resolve().parent.parent / "docs"


def test_publish_copies_every_figure_and_rewrites_its_link(tmp_path):
    out, docs = tmp_path / "run", tmp_path / "docs"
    (out / "gait").mkdir(parents=True)
    png = np.random.default_rng(0).bytes(64)
    (out / "gait" / "fig12_tiptoe.png").write_bytes(png)
    (out / "report.md").write_text("# r\n\n![Fig 12](gait/fig12_tiptoe.png)\n\ntext (a) [b](c)\n")
    path = report.publish(out, docs)
    text = path.read_text()
    assert path == docs / "results.md"
    assert "![Fig 12](results/gait_fig12_tiptoe.png)" in text and "[b](c)" in text
    assert (docs / "results" / "gait_fig12_tiptoe.png").read_bytes() == png
    assert not list(docs.glob("*.tmp"))


def test_envs_section_reads_the_undulate_table(tmp_path):
    (tmp_path / "envs").mkdir()
    rows = {
        "the optimum's own sines": {
            "return": 460.3,
            "steps": 600,
            "speed_m_s": 3.905,
            "mean_sq_torque": 0.009343,
        }
    }
    (tmp_path / "envs" / "undulate.json").write_text(json.dumps({"seed": 0, "rows": rows}))
    lines = report._envs_section(tmp_path)
    assert "| the optimum's own sines | 460.3 | 3.905 | 0.009343 |" in lines
    assert report._envs_section(tmp_path / "nowhere") == []


def _crosscheck_doc() -> dict:
    stride = {
        "authors_code": 120.0104,
        "our_sliding_pin_reference": 120.0104,
        "our_no_slip_reference": 130.48,
        "our_forward_model": 134.0,
    }
    return {
        "authors_commit": "ae0d83a",
        "gaits": [
            {
                "gait": "authors",
                "metrics": {"stride_length_mm": stride},
                "toe_slide": {"authors_code": {"max_mm": 2.88}},
                "inertia_box": {"A_max_scaled_diff": 0.40},
                "inertia_box_their_femur_axis": {"A_max_scaled_diff": 0.14},
                "torques_box": {"stance_worst": {"projection": {"rank_tol_1e-9": 27}}},
            }
        ],
    }


def test_crosscheck_table_in_the_report(tmp_path):
    (tmp_path / "crosscheck").mkdir()
    (tmp_path / "crosscheck" / "crosscheck.json").write_text(json.dumps(_crosscheck_doc()))
    text = "\n".join(report._crosscheck_section(tmp_path))
    assert "| authors | 120.01 | 120.01 | 130.48 | 134.00 | 2.88 | 0.40 / 0.14 | 27 of 33 |" in text
    assert report._crosscheck_section(tmp_path / "nowhere") == []


def test_reproduce_refuses_a_bad_crosscheck_file(tmp_path, capfd):
    from lizard_mj.cli import main

    bad = tmp_path / "x.json"
    bad.write_text(json.dumps({"gaits": []}))
    for path, match in (
        (tmp_path / "none.json", "cross-check file not found"),
        (bad, "is not a crosscheck.json"),
    ):
        assert main(["reproduce", "--out", str(tmp_path / "o"), "--crosscheck", str(path)]) == 2
        err = capfd.readouterr().err.strip()
        assert match in err and len(err.splitlines()) == 1
    assert not (tmp_path / "o").exists()


def _t5(ours: dict) -> list[dict]:
    from lizard_mj.biomech.study import table5_rows

    return table5_rows(ours)


def test_table5_section_counts_rows_within_two_sd(tmp_path):
    near = {
        "speed_m_s": 4.05,
        "stride_length_mm": 300.0,
        "stride_width_mm": 50.0,
        "stride_duration_ms": 77.0,
        "duty_factor": 0.2,
        "hip_height_mm": 28.5,
    }
    far = {**near, "stride_length_mm": 120.0, "stride_duration_ms": 30.0}
    for folder, t5 in (("optimize-free-period", near), ("optimize", far)):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "optimum.json").write_text(json.dumps({"table5": _t5(t5)}))
    lines = report._table5_section(tmp_path, "")
    text = "\n".join(lines)
    # within 2 SD: speed, width, hip height (near: also duration); stride 300 is 1.7 SD off
    assert "| Stride length (mm) | **300.0** | 120.0 | 135.2 | 319 ± 11 |" in text
    assert "| Duty factor (%) | 20.0 | 20.0 | 25.7 | 24 ± 1 |" in text
    assert "| rows within 2 SD | 5 | 3 | 2 | |" in text
    assert report._table5_section(tmp_path / "nowhere", "") == []


def test_a_fresh_reproduce_sweeps_beside_a_finished_sweep_and_swaps_it_in(tmp_path):
    """A run that does not resume never deletes a finished sweep before its own is done, and
    a kill in the middle of the swap is finished by the next run."""
    from lizard_mj.reproduce import Context

    def ctx(resume: bool) -> Context:
        return Context(tmp_path, True, resume, 1, "serial", None, None, True, {}, [])

    c = ctx(False)
    assert c.sweep_folder("fig10") == tmp_path / "fig10-quick"  # nothing there yet
    old = tmp_path / "fig10-quick"
    old.mkdir()
    (old / "fig10_summary.json").write_text("old")
    nxt = c.sweep_folder("fig10")
    assert nxt == tmp_path / "fig10-quick.next" and (old / "fig10_summary.json").exists()
    nxt.mkdir()
    (nxt / "fig10.parts").mkdir()  # cut short: a resumed run continues it
    assert ctx(True).sweep_folder("fig10") == nxt
    assert ctx(False).sweep_folder("fig10") == nxt and not nxt.exists()  # started over
    nxt.mkdir()
    (nxt / "fig10_summary.json").write_text("new")
    old.rename(tmp_path / "fig10-quick.old")  # killed between the swap's two renames
    assert c.sweep_folder("fig10") == nxt  # the swap finished first, then a fresh start
    assert (old / "fig10_summary.json").read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig10-quick"]
    nxt.mkdir()
    (nxt / "fig10_summary.json").write_text("newer")
    c.swap_in("fig10", nxt)
    assert (old / "fig10_summary.json").read_text() == "newer"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig10-quick"]


def test_a_fig13_trend_is_stated_only_where_each_pass_alone_agrees():
    """The stride-trend verdict of the full study's numbers, of the default sweep's (200
    evaluations: passes apart) and of one pass; fig13_verdict says "Not settled" only there."""
    from lizard_mj.biomech.sweep_summary import trend_settled
    from lizard_mj.report_sections import fig13_verdict

    L = {"rho": 0.96, "p": 1e-9, "first": 319.8, "last": 386.4}
    full = trend_settled(
        {"stride_length_mm": L}, {"stride_length_rho_by_pass": {"1": 0.86, "2": 0.90}}
    )
    assert full["settled"] is True and full["kept"] == "rises"
    assert fig13_verdict(L, full, 400).startswith("Yes: it lengthens")
    apart = trend_settled(
        {"stride_length_mm": L}, {"stride_length_rho_by_pass": {"1": 0.71, "2": 0.41}}
    )
    assert apart["settled"] is False
    text = fig13_verdict(L, apart, 200)
    assert (
        text.startswith("Not settled") and "+0.41 in pass 2" in text and "200 evaluations" in text
    )
    # 60 evaluations a search (fig13 --amplitudes 2 10 20 30 40 --budget 60): kept points
    # fall, the passes alone rise and fall
    falls = {"rho": -0.6, "p": 0.28, "first": 211.0, "last": 173.8}
    quick = trend_settled(
        {"stride_length_mm": falls}, {"stride_length_rho_by_pass": {"1": 0.70, "2": -0.60}}
    )
    assert quick["settled"] is False and fig13_verdict(falls, quick, 60).startswith("Not settled")
    one = trend_settled({"stride_length_mm": L}, {})
    assert one["settled"] is None and fig13_verdict(L, one, 200).startswith("Yes")


def test_a_report_s_answers_read_back_from_its_text():
    """verdicts.of_report reads each question's answer from the report's own lines."""
    from lizard_mj import verdicts

    text = "\n".join(
        [
            "| 3-link (a): S-shaped undulation | yes | yes | no |  |",
            "| Eq 21 cost, our CMA-ES optimum (N² m²) | not given | n/a | 0.5 | × 1.020 of the "
            "authors' preset |",
            "| Fig 10: cost change with waist amplitude / with tail amplitude (panel means) | "
            "> 1 (waist dominates) | n/a | 0.80 | disagrees |",
            "| Fig 10: cost spread over waist phase / over tail phase (40°/40° panel) | > 1 "
            "(waist dominates) | n/a | 1.61 | agrees |",
            "**Does the torque-minimising stride lengthen with body undulation at a held 4 m/s?"
            "** Weakly: it tends to lengthen",
        ]
    )
    assert verdicts.of_report(text) == {
        "s_shape": "no",
        "optimum_lowers_cost": "not lower",
        "fig10_waist_amplitude": "disagrees",
        "fig10_waist_phase": "agrees",
        "fig13_stride_lengthens": "weakly",
    }
    full = dict(verdicts.of_report(text), fig13_stride_lengthens="yes")
    quick = dict(full, fig13_stride_lengthens="not settled")
    assert verdicts.disagreements(quick, full) == []
    wrong = verdicts.disagreements(dict(quick, s_shape="yes"), full)
    assert len(wrong) == 1 and wrong[0].startswith("s_shape: the quick run answers 'yes'")
    missing = verdicts.disagreements({k: v for k, v in quick.items() if k != "s_shape"}, full)
    assert missing == ["s_shape: the quick run does not answer it (the full study: no)"]


def test_the_quick_report_answers_as_the_full_study():
    """The quick reproduce (make run) states each answer as the full study (docs/results.md)
    does, or says its budget cannot settle it; its answers are published with the settings
    they were made with (`lizard-mj reproduce --out results --quick --docs docs`), which
    must be today's quick settings."""
    from lizard_mj import reproduce, verdicts

    full_text = (DOCS / "results.md").read_text(encoding="utf-8")
    assert "Mode: full." in full_text
    full = verdicts.of_report(full_text)
    assert set(full) == set(verdicts.QUESTIONS)
    quick = json.loads((DOCS / report.QUICK_VERDICTS).read_text(encoding="utf-8"))
    assert quick["quick"] is True
    assert quick["settings"] == json.loads(json.dumps(reproduce.QUICK))
    assert verdicts.disagreements(quick["verdicts"], full) == []


def test_a_quick_run_publishes_its_answers_not_its_report(tmp_path):
    """reproduce --quick --docs never replaces the full study's page: only verdicts_quick.json."""
    out, docs = tmp_path / "run", tmp_path / "docs"
    out.mkdir()
    (out / "report.md").write_text("# quick\n")
    rec = {"quick": True, "settings": {"budget": 1}, "verdicts": {"s_shape": "yes"}}
    (out / report.VERDICTS).write_text(json.dumps(rec))
    (docs / "results").mkdir(parents=True)
    (docs / "results.md").write_text("# full\n")
    path = report.publish(out, docs)
    assert path == docs / report.QUICK_VERDICTS
    assert json.loads(path.read_text()) == rec
    assert (docs / "results.md").read_text() == "# full\n"


def test_the_free_trunk_section_answers_from_its_own_searches(tmp_path):
    """reproduce's free-trunk stage (two short searches) and the report's section on it: the
    answer to (i) is the searches' objectives compared, the table their numbers."""
    from lizard_mj import report_free, verdicts
    from lizard_mj.reproduce import QUICK, Context, _free_trunk

    mode = {"free_budget": 8, "free_bodies": ("free", "straight"), "free_impulse_weight": 100.0}
    assert QUICK["free_impulse_weight"] == mode["free_impulse_weight"]
    _free_trunk(Context(tmp_path, True, False, 1, "serial", None, None, True, mode, []))
    ops = {
        b: json.loads((tmp_path / report_free.FREE_DIR / b / "optimum.json").read_text())
        for b in mode["free_bodies"]
    }
    text = "\n".join(report_free.free_section(tmp_path))
    lower = ops["free"]["objective"] < ops["straight"]["objective"]
    assert verdicts.of_report(text) == {"free_undulation_lowers_cost": "yes" if lower else "no"}
    eq21 = " | ".join(f"{ops[b]['cost_eq21']:.4g}" for b in mode["free_bodies"])
    assert f"| Eq 21 (N² m²) | {eq21} |  |" in text
    assert "| stance with the ground pulling the foot | 0 % | 0 % | 0 |" in text
    # the weight's impulse is priced in both searches, and the objective is written with it
    assert all(op["impulse_weight"] == 100.0 for op in ops.values())
    assert "f = Eq 21 + w R + 100 J² + the speed penalty" in text
    st = ops["free"]["settled"]  # the optimum run longer, beside its measured period
    assert st["periods"] == 20
    if not st["fell"]:
        assert f"{st['feet_impulse_over_mgT']:.3g} over the 20th period" in text
    assert report_free.free_section(tmp_path / "nowhere") == []
