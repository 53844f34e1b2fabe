"""lizard-mj: a MuJoCo testbed for the biomechanics of bipedal running lizards.

Reimplements Kim, Kim, Park & Seo, "Effects of body movement on yaw motion in bipedal running
lizard by dynamic simulation", PLOS ONE 15(12): e0243798 (2020).

Importing the package makes offscreen rendering headless by default (``MUJOCO_GL=egl``,
unless already set): MuJoCo picks its OpenGL backend when it is first imported, so import
``lizard_mj`` before ``mujoco``, or set ``MUJOCO_GL`` yourself.

Where Triton is installed (it comes with PyTorch, the ``rl`` extra) and the backend is EGL,
Triton is imported here first: Mesa's EGL loads its own LLVM when dm_control opens a display,
and a Triton imported after that (PyTorch's optimisers import it) crashes the process.
"""

import importlib.util
import os

os.environ.setdefault("MUJOCO_GL", "egl")
if os.environ["MUJOCO_GL"] == "egl" and importlib.util.find_spec("triton") is not None:
    import triton  # noqa: F401  (before any EGL display: see above)

__version__ = "0.1.0"
