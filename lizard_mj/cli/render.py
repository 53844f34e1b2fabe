"""``lizard-mj render``: offscreen MP4 of the 33-DOF lizard (and the theory ``--video`` flag)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lizard_mj import defaults, paper
from lizard_mj.cli.argtypes import integer, number
from lizard_mj.cli.common import add_gait_source, gait_params

HELP_RENDER = """\
Render a gait of the 33-DOF model offscreen (mujoco.Renderer on EGL: MUJOCO_GL=egl by
default; Mesa's software EGL works without a GPU) and write an MP4 with the ffmpeg that the
imageio-ffmpeg package installs. A stance hind foot is drawn red, and the ground reaction
force on it as an orange arrow from the toe (2 mm per N). The first simulated period (the
start transient) is not shown. A stride lasts 30 ms, so the video is slowed down: --slowdown
seconds of video per simulated second.

examples:
  lizard-mj render --preset authors --out run.mp4
  lizard-mj render --preset optimum --out quad.mp4 --camera quad --width 1280 --height 720
  lizard-mj render --params results/optimize/optimum.json --out opt.mp4 --camera side
  lizard-mj render --policy results/ppo-0 --out ppo.mp4       (a policy of lizard-mj train)"""


def add_video_options(p: argparse.ArgumentParser, slowdown: float, camera: str) -> None:
    """Camera, frame rate, slow-down and size options shared by render and theory --video."""
    p.add_argument(
        "--camera",
        choices=defaults.CAMERAS,
        default=camera,
        help=f"view: top, side, track (following, oblique) or quad (front, side, "
        f"top and perspective in a 2 x 2 layout); default {camera}",
    )
    p.add_argument(
        "--fps",
        type=number("--fps"),
        default=defaults.VIDEO["fps"],
        help="video frames per second (default %(default)g)",
    )
    p.add_argument(
        "--slowdown",
        type=number("--slowdown"),
        default=slowdown,
        help=f"seconds of video per simulated second (default {slowdown:g})",
    )
    p.add_argument(
        "--width",
        type=integer("--width"),
        default=defaults.VIDEO["width"],
        help="frame width in pixels (default %(default)s; the whole quad for --camera quad)",
    )
    p.add_argument(
        "--height",
        type=integer("--height"),
        default=defaults.VIDEO["height"],
        help="frame height in pixels (default %(default)s)",
    )


def add_parsers(sub) -> None:
    """Add ``render`` to the ``lizard-mj`` subparsers."""
    r = sub.add_parser(
        "render",
        help="offscreen MP4 of a gait on the 33-DOF model",
        description=HELP_RENDER,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    src = add_gait_source(
        r,
        "JSON with the nine Table 4 parameters by name (rad), flat or under "
        "'params' (gait.json and optimum.json work)",
    )
    src.add_argument(
        "--policy",
        type=Path,
        metavar="DIR",
        help="a trained policy (the --out folder of lizard-mj train): one episode of its "
        "task (seed --seed), the first stride not shown",
    )
    r.add_argument("--out", type=Path, required=True, help="output .mp4 file")
    r.add_argument(
        "--periods",
        type=integer("--periods", 1, 100),
        default=defaults.GAIT_VIDEO["periods"],
        help=f"stride periods shown (T = {1e3 * paper.GAIT_PERIOD:g} ms each; default %(default)s)",
    )
    add_video_options(
        r, slowdown=defaults.GAIT_VIDEO["slowdown"], camera=defaults.GAIT_VIDEO["camera"]
    )
    r.add_argument(
        "--seed",
        type=integer("--seed", 0, 2**31 - 1),
        default=0,
        help="episode seed of --policy (default %(default)s)",
    )
    r.add_argument("--quiet", action="store_true", help="no progress bar")


def cmd_render(args) -> int:
    """Run ``lizard-mj render``."""
    from lizard_mj.render import gait_video, policy_video

    video = {
        "camera": args.camera,
        "fps": args.fps,
        "slowdown": args.slowdown,
        "width": args.width,
        "height": args.height,
        "progress": not args.quiet,
    }
    if args.policy is not None:
        info = policy_video(args.policy, args.out, seed=args.seed, **video)
        if not args.quiet:
            print(
                f"wrote {info['path']}: {info['frames']} frames of the {info['task']} policy "
                f"(episode return {info['return']:.1f}), {info['width']}x{info['height']}"
            )
        return 0
    info = gait_video(gait_params(args), args.out, periods=args.periods, **video)
    if not args.quiet:
        print(
            f"wrote {info['path']}: {info['frames']} frames, {info['width']}x"
            f"{info['height']}, {info['fps']:g} fps ({info['sim_seconds'] * 1e3:.0f} ms "
            f"simulated, {info['slowdown']:g}x slower)",
            file=sys.stdout,
        )
    return 0


COMMANDS = {"render": cmd_render}
