"""Camera images of the simulated scene: MuJoCo offscreen renderers, one per image size.

Shadows and reflections are off: with software EGL they cost most of a frame. Round geoms are
tessellated coarsely (:data:`TESSELLATION`: 12 slices, 6 stacks, one quad per face instead of
MuJoCo's 28 / 16 / 4): a frame of this scene then costs half the CPU time (320 x 240: 1.4 instead
of 2.8 ms under software EGL) and the cube, the hole and the arm stay as readable. Rendering holds the
driver's lock only while it copies the scene (``update_scene``); the GL work runs outside it, so
the control thread keeps stepping the physics meanwhile. Each renderer belongs to the GL context
of the thread that first rendered at its size: render from one thread.
"""

from __future__ import annotations

import threading

import numpy as np

from lerobot_ff.control.driver import DriverError
from lerobot_ff.sim.headless import mujoco
from lerobot_ff.sim.scene import CAMERAS

TESSELLATION = {
    "numslices": 12,
    "numstacks": 6,
    "numquads": 1,
}  # model.vis.quality, set before the first renderer


class SceneCameras:
    """Renders the model's cameras from ``data``; ``default_size`` (width, height) px, None: no default."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        lock: threading.RLock,
        default_size: tuple[int, int] | None,
    ):
        self.model, self.data, self.lock, self.default_size = model, data, lock, default_size
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}

    def render(self, camera: str, size: tuple[int, int] | None = None) -> np.ndarray:
        """(H, W, 3) uint8 image from ``camera`` at ``size`` (width, height) px (default_size if None)."""
        if camera not in CAMERAS:
            raise ValueError(f"unknown camera {camera!r}; expected one of {CAMERAS}")
        size = size or self.default_size
        if size is None:
            raise DriverError("rendering is off (camera_size=None); pass a size or build the driver with one")
        renderer = self._renderer(size)
        with self.lock:
            renderer.update_scene(self.data, camera)
        return renderer.render()

    def close(self) -> None:
        """Release every renderer (GL context and buffers)."""
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()

    def _renderer(self, size: tuple[int, int]) -> mujoco.Renderer:
        width, height = int(size[0]), int(size[1])
        if (width, height) not in self._renderers:
            vis = self.model.vis.global_
            vis.offwidth, vis.offheight = max(vis.offwidth, width), max(vis.offheight, height)
            for name, value in TESSELLATION.items():
                setattr(self.model.vis.quality, name, value)
            renderer = mujoco.Renderer(self.model, height=height, width=width)
            for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION):
                renderer.scene.flags[flag] = False
            self._renderers[(width, height)] = renderer
        return self._renderers[(width, height)]
