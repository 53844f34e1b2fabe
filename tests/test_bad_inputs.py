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


def test_gait_params_take_numpy_numbers_and_refuse_what_is_not_a_number():
    from lizard_mj.biomech.gait import GaitParams, preset

    ref = preset("authors").as_dict()
    for kind in (np.float32, np.float64, np.int64):
        got = GaitParams.from_mapping(
            {k: kind(round(v) if kind is np.int64 else v) for k, v in ref.items()}
        )
        assert isinstance(got.waist_amplitude, float)
    assert GaitParams.from_mapping({k: np.float64(v) for k, v in ref.items()}).as_dict() == ref
    from lizard_mj.errors import LizardInputError

    for bad in (np.bool_(True), True, "0.3", None, [0.3]):
        with pytest.raises(LizardInputError, match="'waist_amplitude' must be a number"):
            GaitParams.from_mapping({**ref, "waist_amplitude": bad})


def test_strict_json_refuses_a_key_twice_at_any_depth():
    from lizard_mj import jsonfile

    with pytest.raises(ValueError):
        jsonfile.loads('{"params": {"a": 1, "a": 2}}')
    assert jsonfile.loads('{"a": {"b": 1}, "b": 2}') == {"a": {"b": 1}, "b": 2}


def test_the_environments_name_a_bad_argument():
    from lizard_mj import envs

    cases = [
        ({"task_kwargs": {"bogus": 1}}, "unknown key"),
        ({"task_kwargs": {"random": "x"}}, "random must be"),
        ({"task_kwargs": {"time_limit": math.nan}}, "time_limit must be"),
        ({"environment_kwargs": {"time_limit": 1.0}}, "may not set time_limit"),
    ]
    for kwargs, message in cases:
        with pytest.raises(ValueError, match=message):
            envs.load("run", **kwargs)
    env = envs.load("undulate")
    env.reset()
    state = env.physics.get_state()
    with pytest.raises(ValueError, match="finite"):
        env.physics.set_state(np.full_like(state, np.nan))
    for action, message in (
        (np.full(env.action_spec().shape, np.nan), "finite"),
        (np.zeros(99), "shape"),
    ):
        with pytest.raises(ValueError, match=message):
            env.step(action)
