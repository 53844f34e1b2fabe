"""Bad input, every command: exit status 2 and one line, never a traceback or a half-written
folder (experiments/bad_input_table.py writes the table of docs/bad_inputs.md)."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lizard_mj.records import to_json

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_every_bad_input_is_one_line_and_exit_2(tmp_path):
    doc = tmp_path / "bad_inputs.md"
    script = ROOT / "experiments" / "bad_input_table.py"
    r = subprocess.run(
        [sys.executable, str(script), "--doc", str(doc)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    rows = [ln for ln in doc.read_text().splitlines() if ln.startswith("| ") and "---" not in ln]
    assert len(rows) - 1 >= 40  # the header row is not a case
    assert all(" | 2 | lizard-mj: error: " in ln for ln in rows[1:])


def test_help_needs_no_gl_backend():
    env = {**os.environ, "MUJOCO_GL": "no-such-backend"}
    r = subprocess.run(
        [sys.executable, "-m", "lizard_mj.cli", "gait", "--help"],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0 and "--preset" in r.stdout


def test_json_is_rfc_8259_and_says_where_numbers_were_not_finite():
    text = to_json({"a": 1.5, "b": [np.float64("nan"), 2], "c": {"d": math.inf}})
    assert "NaN" not in text and "Infinity" not in text
    rec = json.loads(text)
    assert rec["b"] == [None, 2] and rec["c"]["d"] is None
    assert rec["non_finite_values"] == ["b[0]", "c.d"]
