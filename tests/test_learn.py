"""Learning on the tasks: the Gymnasium ids, train / evaluate / render --policy, the motion fit."""

from __future__ import annotations

import json
import math
import tempfile
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from lizard_mj import envs, paper
from lizard_mj.biomech.gait import preset
from lizard_mj.cli import main
from lizard_mj.envs.policies import sine_policy
from lizard_mj.learn import motion, section

gymnasium = pytest.importorskip("gymnasium", reason="the rl extra (gymnasium) is not installed")
pytest.importorskip("shimmy", reason="the rl extra (shimmy) is not installed")
pytest.importorskip("stable_baselines3", reason="the rl extra (stable-baselines3) is not installed")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from lizard_mj.envs.gym_face import GYM_IDS  # noqa: E402


@pytest.mark.parametrize("gym_id", sorted(GYM_IDS))
def test_every_registered_id_passes_check_env(gym_id):
    env = gymnasium.make(gym_id)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # unbounded observation boxes, wrappers
        check_env(env, skip_render_check=False)
    obs, _ = env.reset(seed=3)
    assert obs.dtype == np.float32 and obs.shape == env.observation_space.shape
    layout = env.get_wrapper_attr("observation_layout")
    assert sum(n for _, n in layout) == obs.shape[0]
    # The flat vector is the dm_control observation, in the task's order.
    dm = envs.load(GYM_IDS[gym_id], task_kwargs={"random": 3}).reset().observation
    flat = np.concatenate([np.asarray(dm[k], np.float32).ravel() for k, _ in layout])
    np.testing.assert_array_equal(obs, flat)
    env.close()


def test_time_limit_is_truncation_and_failure_is_termination():
    env = gymnasium.make("lizard_mj/Undulate-v0", time_limit=0.005)  # 10 control steps
    env.reset(seed=0)
    act = sine_policy(preset("optimum"))
    for k in range(10):
        t = env.unwrapped._env.physics.data.time
        _, _, terminated, truncated, _ = env.step(act(t + 5e-4))
        assert not terminated
        assert truncated == (k == 9)
    # Random targets drive the centre of mass backwards within a stride: a failure.
    dm = envs.load("undulate", task_kwargs={"random": 0})
    spec, rng = dm.action_spec(), np.random.default_rng(0)
    ts, n = dm.reset(), 0
    while not ts.last():
        ts, n = dm.step(rng.uniform(spec.minimum, spec.maximum)), n + 1
    assert n < 600 and ts.discount == 0.0 and dm.physics.forward_speed() < 0.0
    genv = gymnasium.make("lizard_mj/Undulate-v0")
    genv.reset(seed=0)
    rng = np.random.default_rng(0)
    ends = [genv.step(rng.uniform(spec.minimum, spec.maximum))[2:4] for _ in range(n)]
    assert ends[-1] == (True, False) and not any(map(any, ends[:-1]))


def test_s_shape_rule_is_the_bodies_geometry():
    """Waist and tail of opposite signs <=> head and tail tip on opposite sides of the pelvis."""
    env = envs.load("undulate", task_kwargs={"random": 0})
    act = sine_policy(preset("optimum"))
    ph, m = env.physics, env.physics.model
    pb, tb = m.body("posterior").id, m.body("tail").id
    tail_len = 2 * m.geom("tail").size[1]
    ts, geo, rule = env.reset(), [], []
    while not ts.last():
        ts = env.step(act(ph.data.time + env.control_timestep()))
        axis, origin = ph.data.xmat[pb].reshape(3, 3)[:, 0], ph.data.xpos[pb]
        head = ph.data.site_xpos[m.site("head").id]
        tip = ph.data.xpos[tb] + ph.data.xmat[tb].reshape(3, 3)[:, 0] * tail_len
        side = [np.cross(axis, p - origin)[2] for p in (head, tip)]
        geo.append(side[0] * side[1] < 0)
        rule.append(ph.named.data.qpos["waist"][0] * ph.named.data.qpos["tail"][0] < 0)
    assert np.array_equal(geo, rule)
    assert 0.6 < np.mean(geo) < 0.8  # the optimum's body is an S most of the time


def test_sine_fit_recovers_amplitude_and_phase():
    t = np.linspace(0, 0.09, 541)
    w = 2 * math.pi / paper.GAIT_PERIOD
    fit = motion.fit(
        t,
        {"waist": 0.5 * np.sin(w * t - 1.0), "tail": 0.3 * np.sin(w * t + 2.5)},
        paper.GAIT_PERIOD,
    )
    assert fit["waist_amplitude_deg"] == pytest.approx(math.degrees(0.5), rel=1e-9)
    assert fit["waist_phase_rad"] == pytest.approx(-1.0, abs=1e-9)
    assert fit["tail_phase_rad"] == pytest.approx(2.5, abs=1e-9)
    assert fit["waist_fit_rms_deg"] < 1e-9
    # Two sines d = 2 pi - 3.5 rad apart have opposite signs d / pi of the time.
    assert fit["s_shape_fraction"] == pytest.approx((2 * math.pi - 3.5) / math.pi, abs=0.01)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("learn") / "ppo"
    argv = [
        "train",
        "--task",
        "undulate",
        "--out",
        str(out),
        "--steps",
        "2048",
        "--eval-every",
        "1024",
        "--seed",
        "1",
        "--quiet",
    ]
    sb3_logs = set(Path(tempfile.gettempdir()).glob("SB3-*"))
    assert main(argv) == 0
    # Nothing of the trainer's is left outside its folder (Stable-Baselines3's default logger).
    assert set(Path(tempfile.gettempdir()).glob("SB3-*")) == sb3_logs
    return out


def test_train_writes_its_files_and_the_policy_reloads(trained, capsys, tmp_path):
    names = {p.name for p in trained.iterdir()}
    assert names == {
        "policy.zip",
        "obs_normalizer.npz",
        "learning_curve.csv",
        "learning_curve.png",
        "train.json",
    }
    rec = json.loads((trained / "train.json").read_text())
    assert rec["settings"] == {
        "task": "undulate",
        "algo": "ppo",
        "steps": 2048,
        "seed": 1,
        "eval_every": 1024,
        "eval_seed": 1000,
        "threads": 1,
    }
    assert {"torch", "stable-baselines3", "mujoco", "gymnasium"} <= set(rec["versions"])
    header, *rows = (trained / "learning_curve.csv").read_text().splitlines()
    assert header == "steps,wall_s,return,speed_m_s,mean_sq_torque,episode_steps"
    assert [int(r.split(",")[0]) for r in rows] == [0, 1024, 2048]
    assert set(rec["references"]) == {"optimum_sines", "straight_body", "authors_sines"}
    # The reloaded policy on the evaluation seed reproduces the trainer's last evaluation, and
    # evaluates the same twice.
    js = [tmp_path / "a.json", tmp_path / "b.json"]
    for j in js:
        assert (
            main(
                [
                    "evaluate",
                    "--policy",
                    str(trained),
                    "--episodes",
                    "1",
                    "--seed",
                    "1000",
                    "--json",
                    str(j),
                ]
            )
            == 0
        )
    a, b = (json.loads(j.read_text()) for j in js)
    assert a["episodes"] == b["episodes"]
    assert a["episodes"][0]["return"] == pytest.approx(rec["evaluation"]["return"], rel=1e-12)
    assert a["optimum_motion"]["s_shape_fraction"] > 0.5
    out = capsys.readouterr().out
    assert "against the pelvis sine" in out and "S-shaped" in out


def test_render_policy_writes_a_video(trained, tmp_path):
    from lizard_mj.render import read_mp4

    video = tmp_path / "p.mp4"
    argv = [
        "render",
        "--policy",
        str(trained),
        "--out",
        str(video),
        "--width",
        "160",
        "--height",
        "120",
        "--fps",
        "10",
        "--quiet",
    ]
    assert main(argv) == 0
    frames = read_mp4(video)
    assert frames.shape[1:] == (120, 160, 3) and frames.std() > 1.0


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["train", "--task", "fly"], "invalid choice: 'fly'"),
        (["train", "--steps", "0"], "--steps must be >= 1"),
        (["evaluate", "--policy", "{tmp}"], "is not a policy folder"),
        (["render", "--policy", "{tmp}", "--out", "{tmp}/v.mp4"], "is not a policy folder"),
    ],
)
def test_bad_input_is_one_line_and_writes_nothing(argv, says, tmp_path, capsys):
    argv = [a.format(tmp=tmp_path) for a in argv]
    if argv[0] == "train":
        argv += ["--out", str(tmp_path / "out")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0]
    assert list(tmp_path.iterdir()) == []


def test_a_training_stopped_while_writing_keeps_the_previous_policy(trained, tmp_path, monkeypatch):
    import shutil

    from lizard_mj.learn import trainer

    out = tmp_path / "ppo"
    shutil.copytree(trained, out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def fail(*args, **kwargs):
        raise KeyboardInterrupt  # Ctrl-C after the policy and the curve were staged

    monkeypatch.setattr(trainer, "plot_curves", fail)
    with pytest.raises(KeyboardInterrupt):
        trainer.train(trainer.TrainSettings(steps=64, eval_every=64), out, progress=False)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_the_learning_section_survives_a_results_rewrite():
    page = "# Results\n\nold\n\n## Figures\n\nfig\n"
    with_block = section.splice(page, "## Learning\n\nfirst")
    assert section.block_of(with_block).count("first") == 1
    assert with_block.index("## Learning") < with_block.index("## Figures")
    again = section.splice(with_block, "## Learning\n\nsecond")
    assert "first" not in again and again.count(section.BEGIN) == 1
    rewritten = section.carry(again, "# Results\n\nnew\n\n## Figures\n\nfig2\n")
    assert "second" in rewritten and "new" in rewritten and "old" not in rewritten
    assert section.carry(None, page) == page


def test_pytorch_trains_after_an_egl_frame_in_one_process():
    """Mesa's EGL loads its own LLVM; a Triton imported after it crashed the process."""
    import subprocess
    import sys

    code = (
        "from lizard_mj import envs\n"
        "e = envs.load('undulate')\n"
        "assert e.physics.render(height=24, width=32).std() > 0\n"
        "import torch\n"
        "x = torch.zeros(3, requires_grad=True)\n"
        "opt = torch.optim.Adam([x])\n"
        "(x - 1).pow(2).sum().backward()\n"
        "opt.step()\n"
        "import triton\n"
        "print('ok')\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and r.stdout.strip() == "ok", (r.returncode, r.stderr[-500:])


def test_the_study_writes_its_section_and_keeps_a_finished_seed(trained, tmp_path):
    import shutil

    from lizard_mj.learn.study import _trained, run_study
    from lizard_mj.learn.trainer import TrainSettings

    theory = tmp_path / "theory.json"  # a three-link record's motion keys (variant a's numbers)
    theory.write_text(
        json.dumps(
            {
                "waist_amplitude_deg": 39.7,
                "waist_phase_rad": 3.081,
                "tail_amplitude_deg": 20.2,
                "tail_phase_rad": -3.008,
                "s_shape_fraction": 0.93,
            }
        )
    )
    docs = tmp_path / "docs"
    docs.mkdir()
    (docs / "results.md").write_text("# Results\n\nbody\n\n## Figures\n\nfig\n")
    settings = TrainSettings(steps=2048, eval_every=1024)  # the trained fixture's, seed 1
    out = tmp_path / "study"
    shutil.copytree(trained, out / "seed-1")
    stamp = (out / "seed-1" / "policy.zip").stat().st_mtime_ns
    res = run_study(out, docs, (1,), settings, 1, theory, progress=False, noise_stds=(0.01,))
    page = (docs / "results.md").read_text()
    assert section.block_of(page) is not None and page.index("## Learning") < page.index(
        "## Figures"
    )
    assert (docs / "results" / "learning_curves.png").is_file()
    rec = json.loads((out / "learning.json").read_text())
    assert rec["settings"]["steps"] == 2048 and len(rec["runs"]) == 1
    assert rec["three_link"]["waist_phase_rad"] == pytest.approx(3.081 + math.pi - 2 * math.pi)
    assert len(res["verdict"]["torque_share"]) == 1
    # A finished seed of the same settings and trainer is kept; another budget is retrained.
    assert (out / "seed-1" / "policy.zip").stat().st_mtime_ns == stamp
    assert not _trained(out / "seed-1", replace(settings, steps=4096))
