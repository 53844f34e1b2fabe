"""The command line: outputs of ``lizard-mj theory`` and one clear line for bad input."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import pytest

from lizard_mj.cli import main

FAST = ["--no-integrator-check", "--quiet"]
NEAR_OPT = ["--evaluate", "28", "-3.12", "28", "3.12"]

THEORY_KEYS = {
    "variant",
    "waist_amplitude_deg",
    "waist_phase_rad",
    "tail_amplitude_deg",
    "tail_phase_rad",
    "cost",
    "grm_peak_Nm",
    "phase_error_waist_T",
    "phase_error_tail_T",
    "s_shape",
    "converged",
    "mujoco_warnings",
}


def run_cli(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "lizard_mj.cli", *args],
        capture_output=True,
        text=True,
        env={**os.environ, **(env or {})},
        timeout=300,
    )


def test_theory_evaluate_writes_json_and_figures(tmp_path):
    assert main(["theory", "--variant", "a", "--out", str(tmp_path), *NEAR_OPT, *FAST]) == 0
    rec = json.loads((tmp_path / "theory.json").read_text())
    assert THEORY_KEYS <= rec.keys()
    assert rec["variant"] == "a"
    assert rec["s_shape"] is True
    assert rec["mujoco_warnings"] == {}
    assert rec["waist_amplitude_deg"] == pytest.approx(28.0)
    assert rec["versions"]["mujoco"]
    for name in ("fig5_snapshots.png", "fig6_phases.png", "torques.png"):
        assert (tmp_path / name).stat().st_size > 10_000
    assert (tmp_path / "series.npz").is_file()


def test_theory_optimises_from_given_start(tmp_path):
    assert (
        main(
            [
                "theory",
                "--out",
                str(tmp_path),
                "--start",
                "15",
                "0",
                "15",
                "3.1416",
                "--grm-max",
                "rigid",  # the unbent body's GRM bound, which never binds: one fast search
                "--no-figures",
                *FAST,
            ]
        )
        == 0
    )
    rec = json.loads((tmp_path / "theory.json").read_text())
    assert rec["converged"] is True and rec["s_shape"] is True
    assert rec["grm_bound"]["mode"] == "rigid"
    assert rec["cost"] < 0.01 * rec["cost_rigid"]
    if rec["reference_available"]:
        assert 0 <= rec["phase_error_waist_T"] <= 0.5 and 0 <= rec["phase_error_tail_T"] <= 0.5


def test_theory_without_reference_data(tmp_path):
    r = run_cli(
        "theory",
        "--out",
        str(tmp_path),
        *NEAR_OPT,
        *FAST,
        env={"LIZARD_MJ_REFERENCE": str(tmp_path / "nowhere")},
    )
    assert r.returncode == 0, r.stderr
    rec = json.loads((tmp_path / "theory.json").read_text())
    assert rec["reference_available"] is False
    assert "not found" in rec["reference_message"]
    assert rec["phase_error_waist_T"] is None and rec["phase_error_tail_T"] is None


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--variant", "z"], "unknown variant 'z'"),
        (["--lengths", "-66", "42", "84"], "anterior length must be a finite positive"),
        (["--lengths", "66", "0", "84"], "posterior length must be a finite positive"),
        (["--masses", "4", "4", "-2"], "tail mass must be a finite positive"),
        (["--masses", "4", "nan", "2"], "mass must be a finite number, got 'nan'"),
        (["--evaluate", "nan", "0", "10", "0"], "undulation value must be a finite number"),
        (["--evaluate", "10", "0", "inf", "0"], "undulation value must be a finite number"),
        (["--evaluate", "120", "0", "10", "0"], "waist_amplitude must be within"),
        (["--grm-max", "-1"], "--grm-max must be a positive"),
        (["--integrator", "leapfrog"], "unknown integrator"),
        (["--timestep", "3e-5"], "must divide the period"),
        (["--lengths", "abc", "42", "84"], "length must be a number, got 'abc'"),
        (["--first-stance", "middle"], "invalid choice: 'middle'"),
        (["--no-such-option"], "unrecognized arguments"),
    ],
)
def test_bad_input_is_one_clear_line(tmp_path, args, needle):
    r = run_cli("theory", "--out", str(tmp_path / "o"), *NEAR_OPT[:0], *args, *FAST)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("lizard-mj: error:")
    assert needle in lines[0]
    assert "Traceback" not in r.stderr


def test_unwritable_output_folder(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    r = run_cli("theory", "--out", str(blocker / "sub"), *NEAR_OPT, *FAST)
    assert r.returncode == 2
    assert r.stderr.strip().startswith("lizard-mj: error: cannot write to output folder")
    assert len(r.stderr.strip().splitlines()) == 1


def test_help_explains_units():
    r = run_cli("theory", "--help")
    assert r.returncode == 0
    for unit in ("(mm)", "(g)", "(deg)", "(rad)", "N m", "(s)"):
        assert unit in r.stdout, unit


def test_all_variants_table(tmp_path, monkeypatch):
    """--variant all writes one folder per variant and a summary (evaluation only: fast)."""
    assert (
        main(
            ["theory", "--variant", "all", "--out", str(tmp_path), *NEAR_OPT, "--no-figures", *FAST]
        )
        == 0
    )
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert [r["variant"] for r in summary] == ["a", "b", "c", "d", "e"]
    assert all(math.isfinite(r["cost"]) for r in summary)
    assert (tmp_path / "summary.md").read_text().startswith("| variant |")
    for v in "abcde":
        assert (tmp_path / v / "theory.json").is_file()


@pytest.mark.slow
def test_theory_default_is_the_papers_grm_setting(tmp_path):
    """Section 2C: "the GRM (M_z) is set to a minimum value". The default bound is 5 % above
    the smallest reachable peak; the optimum is the S-shape of Fig 5 with the waist swinging
    twice the tail, and its tail-minus-waist phase is within the paper's 0.050 T of the real
    lizard's (measured: waist 39.8 deg, tail 20.1 deg, 0.034 T)."""
    assert main(["theory", "--out", str(tmp_path), "--no-figures", *FAST]) == 0
    rec = json.loads((tmp_path / "theory.json").read_text())
    assert rec["grm_bound"]["mode"] == "min" and rec["grm_bound_active"] is True
    assert rec["grm_peak_Nm"] < 0.01 * rec["grm_peak_rigid_Nm"]
    assert rec["converged"] is True and rec["s_shape"] is True
    assert rec["waist_amplitude_deg"] == pytest.approx(39.8, abs=1.0)
    assert rec["tail_amplitude_deg"] == pytest.approx(20.1, abs=1.0)
    if rec["reference_available"]:
        assert rec["relative_phase_error_T"] < 0.05
