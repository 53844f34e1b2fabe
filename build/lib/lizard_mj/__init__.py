"""lizard-mj: a MuJoCo testbed for the biomechanics of bipedal running lizards.

Reimplements Kim, Kim, Park & Seo, "Effects of body movement on yaw motion in bipedal running
lizard by dynamic simulation", PLOS ONE 15(12): e0243798 (2020).

Importing the package makes offscreen rendering headless by default (``MUJOCO_GL=egl``,
unless already set): MuJoCo picks its OpenGL backend when it is first imported, so import
``lizard_mj`` before ``mujoco``, or set ``MUJOCO_GL`` yourself.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
