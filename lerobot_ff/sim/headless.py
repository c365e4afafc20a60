"""MuJoCo for the simulation's modules, imported headless: offscreen rendering through EGL unless
``MUJOCO_GL`` already says otherwise (MuJoCo picks its GL backend when it is first imported)."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402

__all__ = ["mujoco"]
