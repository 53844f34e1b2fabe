"""Test set-up: importing lizard_mj (headless MUJOCO_GL=egl by default) before MuJoCo."""

import lizard_mj  # noqa: F401
