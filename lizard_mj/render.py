"""Offscreen video of the running lizard (``lizard-mj render``, ``lizard-mj theory --video``).

Frames come from :class:`mujoco.Renderer` on an offscreen OpenGL context: EGL by default
(``MUJOCO_GL=egl``; Mesa's software EGL on a machine without a GPU, the GPU's EGL where there
is one), and are written to MP4 by mediapy with the ffmpeg binary that the ``imageio-ffmpeg``
package installs (no system ffmpeg needed).

The lizard's run lasts a fraction of a second (T = 30 ms a stride), so videos are slowed
down: ``slowdown`` seconds of video per second of simulated time. On the 33-DOF model a
stance foot is drawn red and the ground reaction force on it as an arrow from the toe
(``arrow_m_per_N`` metres per newton).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from lizard_mj import defaults, paper
from lizard_mj.errors import LizardInputError
from lizard_mj.mjutil import check_fits
from lizard_mj.outputs import atomic_path

CAMERAS = defaults.CAMERAS
#: Free cameras of the quad view (front and perspective have no fixed camera in the scene).
_FREE_VIEWS = {
    "front": {"azimuth": 180.0, "elevation": -12.0, "distance": 0.4},
    "perspective": {"azimuth": 135.0, "elevation": -25.0, "distance": 0.28},
}
STANCE_RGBA = np.array([0.85, 0.1, 0.1, 1.0])
ARROW_RGBA = np.array([0.95, 0.55, 0.05, 1.0])


def gl_help(exc: BaseException) -> LizardInputError:
    """The error to show when no OpenGL backend opens: which packages to install."""
    backend = os.environ.get("MUJOCO_GL", "(unset)")
    return LizardInputError(
        f"offscreen rendering failed with MUJOCO_GL={backend} ({type(exc).__name__}: {exc}). "
        "Install an OpenGL backend: EGL (Debian/Ubuntu: apt-get install libegl1 "
        "libgl1-mesa-dri) and keep MUJOCO_GL=egl, or OSMesa (apt-get install libosmesa6) "
        "with MUJOCO_GL=osmesa"
    )


def make_renderer(model, width: int, height: int):
    """A :class:`mujoco.Renderer` of ``width`` x ``height`` pixels, or one clear error.

    The model's offscreen buffer is enlarged to fit. Raises :class:`LizardInputError`
    naming the fix when no OpenGL backend can be opened.
    """
    import mujoco

    import lizard_mj

    lizard_mj.triton_before_egl()  # a renderer opens EGL
    model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), width)
    model.vis.global_.offheight = max(int(model.vis.global_.offheight), height)
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except Exception as exc:
        raise gl_help(exc) from None


def _ffmpeg() -> None:
    import mediapy

    try:
        import imageio_ffmpeg
    except ImportError:
        raise LizardInputError(
            "writing MP4 needs imageio-ffmpeg: pip install imageio-ffmpeg"
        ) from None
    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())


def write_mp4(path: Path, frames: Sequence[np.ndarray], fps: float) -> Path:
    """Write RGB frames (h, w, 3 uint8) to an H.264 MP4 with the bundled ffmpeg."""
    import mediapy

    _ffmpeg()
    path = Path(path)
    if path.suffix.lower() != ".mp4":
        raise LizardInputError(f"`out` must name an .mp4 file, got {path}")
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:  # a kill or a full disk leaves the old video
        mediapy.write_video(tmp, list(frames), fps=fps)
    return path


def read_mp4(path: Path) -> np.ndarray:
    """Decode an MP4 to (frames, h, w, 3) uint8 with the bundled ffmpeg (imageio-ffmpeg).

    (mediapy's reader passes ``-vsync``, which ffmpeg 9 no longer takes.)
    """
    import imageio_ffmpeg

    gen = imageio_ffmpeg.read_frames(str(path))
    meta = next(gen)
    w, h = meta["size"]
    return np.stack([np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in gen])


def check_video(
    path: Path,
    camera: str,
    fps: float,
    slowdown: float,
    width: int,
    height: int,
    duration: float = 0.0,
    name: str = "out",
) -> None:
    """Raise :class:`LizardInputError` on a video that cannot be rendered, before any work.

    ``path`` must name an .mp4 file (``name`` is its parameter in the message); ``duration``
    (simulated s, an upper bound) also checks that the frames fit in memory.
    """
    if Path(path).suffix.lower() != ".mp4":
        raise LizardInputError(f"`{name}` must name an .mp4 file, got {path}")
    _check_frame(camera, width, height)
    _check_fits(len(frame_times(duration, fps, slowdown)), width, height)


def _check_fits(frames: int, width: int, height: int) -> None:
    check_fits(
        frames,
        2 * width * height * 3,  # the frames, and the list handed to the encoder
        "a video",
        "fewer `periods`, a smaller `slowdown` or `fps`, or a smaller frame",
        "frames",
    )


def _check_frame(camera: str, width: int, height: int) -> None:
    if camera not in CAMERAS:
        raise LizardInputError(f"unknown camera {camera!r}: choose one of {', '.join(CAMERAS)}")
    for name, v in (("`width`", width), ("`height`", height)):
        if not (isinstance(v, int) and 16 <= v <= 4096):
            raise LizardInputError(f"{name} must be an integer in [16, 4096] pixels, got {v}")
    if camera == "quad" and (width < 32 or height < 32):
        raise LizardInputError("`width` and `height` must be >= 32 pixels for `camera` quad")


def frame_times(duration: float, fps: float, slowdown: float) -> np.ndarray:
    """Simulated times (s) of the frames of a video of ``duration`` simulated seconds."""
    if not (math.isfinite(fps) and 1.0 <= fps <= 240.0):
        raise LizardInputError(f"`fps` must be in [1, 240] frames/s, got {fps:g}")
    if not (math.isfinite(slowdown) and 1.0 <= slowdown <= 1000.0):
        raise LizardInputError(f"`slowdown` must be in [1, 1000], got {slowdown:g}")
    n = max(1, int(duration * slowdown * fps))
    return np.arange(n) / (fps * slowdown)


def _camera(model, data, name: str, track_body: int):
    """A camera argument for ``Renderer.update_scene``: a scene camera or a free one.

    ``track`` is the scene's ``tracking`` camera, or the free perspective view in a scene
    without one (the three-link model's).
    """
    import mujoco

    if name == "track":
        has = any(model.camera(i).name == "tracking" for i in range(model.ncam))
        name = "tracking" if has else "perspective"
    if name in _FREE_VIEWS:
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        v = _FREE_VIEWS[name]
        cam.azimuth, cam.elevation, cam.distance = v["azimuth"], v["elevation"], v["distance"]
        cam.lookat[:] = data.xpos[track_body]
        return cam
    return name


def _add_arrow(scene, start: np.ndarray, force: np.ndarray, m_per_n: float) -> None:
    import mujoco

    if scene.ngeom >= scene.maxgeom or np.linalg.norm(force) < 1e-9:
        return
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(
        g,
        int(mujoco.mjtGeom.mjGEOM_ARROW),
        np.zeros(3),
        np.zeros(3),
        np.zeros(9),
        ARROW_RGBA.astype(np.float32),
    )
    mujoco.mjv_connector(
        g, int(mujoco.mjtGeom.mjGEOM_ARROW), 0.0025, start, start + m_per_n * force
    )
    scene.ngeom += 1


def render_frames(
    model,
    qpos: np.ndarray,
    t: np.ndarray,
    times: np.ndarray,
    *,
    camera: str = "track",
    width: int = 640,
    height: int = 480,
    track_body: int | None = None,
    decorate: Callable | None = None,
    progress: Callable[[int], None] | None = None,
) -> list[np.ndarray]:
    """Render the poses ``qpos`` (n, nq) sampled at ``t`` (s), at the frame ``times``.

    Args:
        model: The model (its offscreen buffer is enlarged to fit).
        qpos: Poses, (n, nq).
        t: Their times (s), increasing.
        times: Frame times (s); each frame shows the last pose at or before it.
        camera: ``top``, ``side``, ``track`` (the scene's cameras) or ``quad``: front, side,
            top and perspective in a 2 x 2 layout of the same total size.
        width: Frame width (pixels).
        height: Frame height (pixels).
        track_body: Body the free cameras look at (default: the heaviest body).
        decorate: ``decorate(k, model, data, scene)`` adds or recolours things for the pose
            index ``k``: called with ``scene=None`` before ``mj_forward`` (recolour the model
            there) and with the scene after each ``update_scene`` (add geoms there).
        progress: Called with 1 per frame.
    """
    import mujoco

    _check_frame(camera, width, height)
    views = ["front", "side", "top", "perspective"] if camera == "quad" else [camera]
    w, h = (width // 2, height // 2) if camera == "quad" else (width, height)
    _check_fits(len(times), width, height)
    if track_body is None:
        track_body = int(np.argmax(model.body_mass))
    renderer = make_renderer(model, w, h)
    data = mujoco.MjData(model)
    idx = np.clip(np.searchsorted(t, times, side="right") - 1, 0, len(t) - 1)
    frames = []
    opt = mujoco.MjvOption()
    try:
        for k in idx:
            data.qpos[:] = qpos[k]
            if decorate is not None:
                decorate(int(k), model, data, None)
            mujoco.mj_forward(model, data)
            tiles = []
            for v in views:
                renderer.update_scene(
                    data, camera=_camera(model, data, v, track_body), scene_option=opt
                )
                if decorate is not None:
                    decorate(int(k), model, data, renderer.scene)
                tiles.append(renderer.render().copy())
            if camera == "quad":
                frame = np.vstack([np.hstack(tiles[:2]), np.hstack(tiles[2:])])
            else:
                frame = tiles[0]
            frames.append(frame)
            if progress:
                progress(1)
    finally:
        renderer.close()
    return frames


def _stance_feet(m, stance: np.ndarray, arrows=None) -> tuple[Callable, Callable[[], None]]:
    """A ``decorate`` that draws the stance feet red, and the call that restores their colour.

    ``arrows``: ``(toe, grf, m_per_N)`` to draw each stance foot's reaction force from its toe.
    """
    from lizard_mj.biomech.model import SIDES

    feet = [m.geom(f"hind_{s}_foot").id for s in SIDES]
    base = m.geom_rgba[feet].copy()

    def decorate(k: int, model, data, scene) -> None:
        if scene is None:  # before mj_forward: colours
            for i, g in enumerate(feet):
                model.geom_rgba[g] = STANCE_RGBA if stance[k, i] else base[i]
        elif arrows is not None:
            toe, grf, m_per_n = arrows
            for i in range(len(feet)):
                if stance[k, i]:
                    _add_arrow(scene, toe[k, i], grf[k, i], m_per_n)

    def restore() -> None:
        m.geom_rgba[feet] = base

    return decorate, restore


def gait_video(
    params,
    out: Path,
    *,
    camera: str = defaults.GAIT_VIDEO["camera"],
    periods: int = defaults.GAIT_VIDEO["periods"],
    fps: float = defaults.VIDEO["fps"],
    slowdown: float = defaults.GAIT_VIDEO["slowdown"],
    width: int = defaults.VIDEO["width"],
    height: int = defaults.VIDEO["height"],
    morph=None,
    arrow_m_per_N: float = 0.003,
    progress: bool = True,
) -> dict:
    """Run a gait on the 33-DOF model and render it to ``out`` (MP4).

    Returns ``{"path", "frames", "width", "height", "fps", "sim_seconds"}``.
    """
    from lizard_mj.biomech.gait import GaitConfig
    from lizard_mj.biomech.model import MORPHOLOGIES
    from lizard_mj.biomech.sim import GaitSim

    if not (isinstance(periods, int) and 1 <= periods <= 50):
        raise LizardInputError(f"`periods` must be an integer in [1, 50], got {periods}")
    shown_s = periods * (params.period_s or paper.GAIT_PERIOD)
    check_video(out, camera, fps, slowdown, width, height, shown_s)
    sim = GaitSim(morph or MORPHOLOGIES["paper"], GaitConfig(periods=periods + 1))
    run = sim.run(params, inverse=True, inverse_window="all")
    m = sim.model
    k0 = sim.n_period  # skip the first period: the start transient
    t = run.t[k0:] - run.t[k0]
    qpos = run.qpos[k0:]
    arrows = (run.toe[k0:], run.grf[k0:], arrow_m_per_N)
    decorate, restore = _stance_feet(m, run.stance[k0:], arrows)
    try:
        return _render_to(out, m, qpos, t, camera, fps, slowdown, width, height, progress, decorate)
    finally:
        restore()


def policy_video(
    folder: Path,
    out: Path,
    *,
    seed: int = 0,
    camera: str = defaults.GAIT_VIDEO["camera"],
    fps: float = defaults.VIDEO["fps"],
    slowdown: float = defaults.GAIT_VIDEO["slowdown"],
    width: int = defaults.VIDEO["width"],
    height: int = defaults.VIDEO["height"],
    progress: bool = True,
) -> dict:
    """One episode of a trained policy (``lizard-mj train``'s folder) rendered to ``out``.

    The first stride (the start transient) is not shown; stance feet are drawn red.
    Returns what :func:`gait_video` does, with the episode's ``return``.
    """
    from lizard_mj.envs.gym_face import make_env
    from lizard_mj.learn.policy import episode, load

    pol = load(folder)
    shown_s = paper.GAIT_PERIOD * 9  # 600 steps of 0.5 ms less the first stride
    check_video(out, camera, fps, slowdown, width, height, shown_s)
    ep = episode(lambda obs, t: pol.act(obs), pol.task, seed, record=True)
    s, k0 = ep["series"], ep["skip"]
    env = make_env(pol.task)
    m = env.unwrapped._env.physics.model.ptr
    decorate, _ = _stance_feet(m, s["stance"][k0:])
    try:
        t = s["t"][k0:] - s["t"][k0]
        info = _render_to(
            out, m, s["qpos"][k0:], t, camera, fps, slowdown, width, height, progress, decorate
        )
    finally:
        env.close()
    return {**info, "return": ep["return"], "task": pol.task}


def theory_video(
    sim,
    x: np.ndarray,
    out: Path,
    *,
    camera: str = defaults.THEORY_VIDEO["camera"],
    fps: float = defaults.VIDEO["fps"],
    slowdown: float = defaults.THEORY_VIDEO["slowdown"],
    width: int = defaults.VIDEO["width"],
    height: int = defaults.VIDEO["height"],
    progress: bool = True,
) -> dict:
    """Render a three-link run (design vector ``x``, rad) of ``sim`` to ``out`` (MP4).

    The three-link scene has ``top`` and ``side`` cameras; ``track`` and the quad view's
    front and perspective tiles are free cameras that follow the posterior body.
    """
    check_video(out, camera, fps, slowdown, width, height, sim.nstep * sim.dt, "video")
    x = np.asarray(x, dtype=float)
    state, _, _ = sim.rollout(x[None])
    qpos, _ = sim.trajectory(x, state[0])
    t = sim.dt * np.arange(len(qpos))
    return _render_to(out, sim.model, qpos, t, camera, fps, slowdown, width, height, progress)


def _render_to(
    out: Path,
    m,
    qpos: np.ndarray,
    t: np.ndarray,
    camera: str,
    fps: float,
    slowdown: float,
    width: int,
    height: int,
    progress: bool,
    decorate: Callable | None = None,
) -> dict:
    """Render poses ``qpos`` at times ``t`` (s), following the posterior body, to ``out``."""
    from tqdm import tqdm

    times = frame_times(float(t[-1]), fps, slowdown)
    with tqdm(total=len(times), desc="render", unit="frame", disable=not progress) as bar:
        frames = render_frames(
            m,
            qpos,
            t,
            times,
            camera=camera,
            width=width,
            height=height,
            track_body=m.body("posterior").id,
            decorate=decorate,
            progress=bar.update,
        )
    write_mp4(Path(out), frames, fps)
    h, w = frames[0].shape[:2]
    return {
        "path": str(out),
        "frames": len(frames),
        "width": w,
        "height": h,
        "fps": fps,
        "sim_seconds": float(t[-1]),
        "slowdown": slowdown,
    }
