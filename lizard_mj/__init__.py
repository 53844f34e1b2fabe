"""lizard-mj: a MuJoCo testbed for the biomechanics of bipedal running lizards.

Reimplements Kim, Kim, Park & Seo, "Effects of body movement on yaw motion in bipedal running
lizard by dynamic simulation", PLOS ONE 15(12): e0243798 (2020).

Importing the package makes offscreen rendering headless by default (``MUJOCO_GL=egl``,
unless already set): MuJoCo picks its OpenGL backend when it is first imported, so import
``lizard_mj`` before ``mujoco``, or set ``MUJOCO_GL`` yourself.
"""

import importlib.util
import os

os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"


def triton_before_egl() -> None:
    """Import Triton (PyTorch's, the ``rl`` extra) now if it is installed and the backend is EGL.

    Mesa's EGL loads its own LLVM when a display opens (dm_control's import, a MuJoCo
    renderer), and a Triton imported after that (PyTorch's optimisers import it) crashes the
    process; imported first, both work. The places that open EGL call this first.
    """
    if os.environ.get("MUJOCO_GL") == "egl" and importlib.util.find_spec("triton") is not None:
        import triton  # noqa: F401
