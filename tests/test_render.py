"""Offscreen video of both models: frames, cameras, MP4 files and GL errors."""

from __future__ import annotations

import itertools
import os
import subprocess
import sys

import numpy as np
import pytest

from lizard_mj import render
from lizard_mj.biomech import gait
from lizard_mj.cli import main


# ----------------------------------------------------------------------------- video
@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    path = tmp_path_factory.mktemp("video") / "run.mp4"
    info = render.gait_video(
        gait.preset("authors"),
        path,
        camera="track",
        periods=1,
        fps=20,
        slowdown=20,
        width=96,
        height=64,
        progress=False,
    )
    return path, info


def test_video_decodes_with_the_expected_frames_and_size(clip):
    path, info = clip
    frames = render.read_mp4(path)
    assert info["frames"] == len(render.frame_times(info["sim_seconds"], 20, 20))
    assert frames.shape == (info["frames"], 64, 96, 3)


def test_frames_are_not_blank_and_move(clip):
    frames = render.read_mp4(clip[0]).astype(float)
    assert all(f.std() > 5.0 for f in frames)  # a scene, not a flat colour
    diffs = [np.abs(a - b).mean() for a, b in itertools.pairwise(frames)]
    assert np.mean(np.array(diffs) > 0.5) > 0.8  # the lizard moves between frames


def test_stance_foot_and_force_arrow_are_drawn():
    """A stance frame differs from the same pose drawn without its stance marks."""
    import mujoco

    from lizard_mj.biomech.sim import GaitSim

    sim = GaitSim()
    run = sim.run(gait.preset("authors"), inverse_window="all")
    k = int(np.flatnonzero(run.stance[:, 0])[len(np.flatnonzero(run.stance[:, 0])) // 2])
    m = sim.model
    t = run.t[[k]]
    plain = render.render_frames(m, run.qpos[[k]], t, t, camera="track", width=320, height=240)
    foot = m.geom("hind_left_foot").id
    rgba = m.geom_rgba[foot].copy()

    def mark(_, model, data, scene):
        if scene is None:
            model.geom_rgba[foot] = render.STANCE_RGBA
        else:
            render._add_arrow(scene, run.toe[k, 0], run.grf[k, 0], 0.003)

    marked = render.render_frames(
        m, run.qpos[[k]], t, t, camera="track", width=320, height=240, decorate=mark
    )
    m.geom_rgba[foot] = rgba
    assert np.linalg.norm(run.grf[k, 0]) > 0.1
    diff = np.abs(marked[0].astype(float) - plain[0].astype(float)).sum(axis=2)
    assert (diff > 60).sum() > 20
    red = marked[0][..., 0].astype(float) - marked[0][..., 1:].mean(axis=2)
    assert (red > 80).sum() > 5
    del mujoco


def test_quad_view_tiles_four_cameras(tmp_path):
    info = render.gait_video(
        gait.preset("authors"),
        tmp_path / "q.mp4",
        camera="quad",
        periods=1,
        fps=10,
        slowdown=10,
        width=128,
        height=96,
        progress=False,
    )
    frames = render.read_mp4(tmp_path / "q.mp4")
    assert frames.shape[1:] == (96, 128, 3) and info["frames"] == len(frames)
    f = frames[len(frames) // 2].astype(float)
    tiles = [f[:48, :64], f[:48, 64:], f[48:, :64], f[48:, 64:]]
    for a in range(4):
        for b in range(a + 1, 4):
            assert np.abs(tiles[a] - tiles[b]).mean() > 2.0  # four different views


def test_render_cli_and_errors(tmp_path, capsys):
    out = tmp_path / "r.mp4"
    rc = main(
        [
            "render",
            "--preset",
            "authors",
            "--out",
            str(out),
            "--periods",
            "1",
            "--fps",
            "10",
            "--slowdown",
            "10",
            "--width",
            "64",
            "--height",
            "48",
        ]
    )
    assert rc == 0 and out.stat().st_size > 1000
    assert "frames" in capsys.readouterr().out
    for argv, msg in (
        (["--out", str(tmp_path / "x.avi")], ".mp4"),
        (["--out", str(out), "--width", "8"], "--width"),
        (["--out", str(out), "--fps", "0"], "--fps"),
        (["--out", str(out), "--camera", "quad", "--width", "20", "--height", "20"], "quad"),
    ):
        assert main(["render", "--preset", "authors", "--periods", "1", *argv]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and msg in err[0], err


def test_theory_video(tmp_path):
    out = tmp_path / "theory.mp4"
    rc = main(
        [
            "theory",
            "--variant",
            "a",
            "--evaluate",
            "28",
            "-3.12",
            "28",
            "3.12",
            "--no-integrator-check",
            "--no-figures",
            "--quiet",
            "--out",
            str(tmp_path),
            "--video",
            str(out),
            "--fps",
            "10",
            "--slowdown",
            "10",
            "--width",
            "64",
            "--height",
            "48",
        ]
    )
    assert rc == 0
    frames = render.read_mp4(out)
    assert frames.shape[1:] == (48, 64, 3) and len(frames) > 5
    assert np.abs(frames[0].astype(float) - frames[-1].astype(float)).mean() > 0.2


def test_no_gl_backend_is_one_clear_line(tmp_path):
    env = {**os.environ, "MUJOCO_GL": "osmesa", "PYOPENGL_PLATFORM": "osmesa"}
    code = (
        "import sys; from lizard_mj.cli import main; sys.exit(main(['render', '--preset', "
        f"'authors', '--periods', '1', '--out', r'{tmp_path / 'x.mp4'}']))"
    )
    p = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300
    )
    if p.returncode == 0:
        pytest.skip("OSMesa works on this machine: nothing to report")
    err = p.stderr.strip().splitlines()
    assert p.returncode == 2 and err[-1].startswith("lizard-mj: error:")
    assert "MUJOCO_GL" in err[-1] and "apt-get install" in err[-1]
