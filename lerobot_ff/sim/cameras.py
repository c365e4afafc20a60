"""Camera images of the simulated scene: MuJoCo offscreen renderers, one per camera and image size.

Shadows and reflections are off: with software EGL they cost most of a frame. Each renderer's
offscreen buffer is the size of its images, not the scene's largest (``offwidth`` x
``offheight``). Round geoms are tessellated coarsely (:data:`TESSELLATION`: 12 slices, 6 stacks,
one quad per face instead of MuJoCo's 28 / 16 / 4): a frame of this scene then costs half the CPU
time (320 x 240: 1.4 instead of 2.8 ms under software EGL) and the cube, the hole and the arm stay
as readable.

The cameras of one observation render in parallel (:meth:`SceneCameras.render_all`): their scenes
are copied together under the driver's lock (one instant for all; ``update_scene`` is CPU work
only), then each camera's renderer draws and reads back on a thread of its own. A GL context is
current in one thread at a time, so each renderer lives on its thread from creation to release;
MuJoCo releases the GIL while it renders, so two cameras take about the time of one where two
cores are free, and the control thread keeps stepping the physics meanwhile. Any thread may ask
for images; requests are served one at a time.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping
from concurrent.futures import Future, ThreadPoolExecutor

import numpy as np

from lerobot_ff.control.driver import DriverError
from lerobot_ff.sim.headless import mujoco
from lerobot_ff.sim.scene import CAMERAS

TESSELLATION = {
    "numslices": 12,
    "numstacks": 6,
    "numquads": 1,
}  # model.vis.quality, set before the first renderer

Size = tuple[int, int]  # (width, height) px


class CameraRenderer:
    """One camera's offscreen renderer at one size, owned by a thread of its own (its GL context's).

    ``buffer_size`` (width, height) px of its offscreen buffer, at least ``size``; None: ``size``."""

    def __init__(self, model: mujoco.MjModel, camera: str, size: Size, buffer_size: Size | None = None):
        self.camera, self.size = camera, size
        buffer_size = buffer_size or size
        if buffer_size[0] < size[0] or buffer_size[1] < size[1]:
            raise ValueError(f"buffer {buffer_size} px is smaller than the image {size} px")
        self._thread = ThreadPoolExecutor(max_workers=1, thread_name_prefix=f"render-{camera}")
        try:
            self._renderer: mujoco.Renderer = self._thread.submit(
                self._create, model, size, buffer_size
            ).result()
        except BaseException:
            self._thread.shutdown()
            raise

    @staticmethod
    def _create(model: mujoco.MjModel, size: Size, buffer_size: Size) -> mujoco.Renderer:
        # The context's offscreen buffer takes the model's offwidth x offheight (the scene's 640 x 480)
        # when it is created; one of the image's own size makes a 320 x 240 frame cheaper under
        # software EGL (it no longer clears a buffer of 4x the image's pixels; bench sim measures it).
        vis = model.vis.global_
        shared = vis.offwidth, vis.offheight
        vis.offwidth, vis.offheight = buffer_size
        try:
            renderer = mujoco.Renderer(model, height=size[1], width=size[0])
        finally:
            vis.offwidth, vis.offheight = shared
        for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION):
            renderer.scene.flags[flag] = False
        return renderer

    def update_scene(self, data: mujoco.MjData) -> None:
        """Copy what the camera sees from ``data`` (no GL; call it under the driver's lock)."""
        self._renderer.update_scene(data, self.camera)

    def start_render(self) -> Future[np.ndarray]:
        """Draw the copied scene and read it back on the renderer's thread: a (H, W, 3) uint8 image."""
        return self._thread.submit(self._renderer.render)

    def close(self) -> None:
        self._thread.submit(self._renderer.close).result()
        self._thread.shutdown()


class SceneCameras:
    """Renders the model's cameras from ``data``; ``default_size`` (width, height) px, None: no default."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        lock: threading.RLock,
        default_size: Size | None,
    ):
        self.model, self.data, self.lock, self.default_size = model, data, lock, default_size
        self._renderers: dict[tuple[str, int, int], CameraRenderer] = {}
        self._requests = threading.Lock()  # one request at a time: a renderer draws one scene at a time

    def render(self, camera: str, size: Size | None = None) -> np.ndarray:
        """(H, W, 3) uint8 image from ``camera`` at ``size`` (width, height) px (default_size if None)."""
        return self.render_all({camera: size})[camera]

    def render_all(self, sizes: Mapping[str, Size | None]) -> dict[str, np.ndarray]:
        """Images of the same instant from several cameras ({camera: size, None: default_size}),
        rendered in parallel: {camera: (H, W, 3) uint8}."""
        if not sizes:  # a robot without cameras asks at every observation: no locks for nothing
            return {}
        with self._requests:
            renderers = {camera: self._renderer(camera, size) for camera, size in sizes.items()}
            with self.lock:
                for renderer in renderers.values():
                    renderer.update_scene(self.data)
            pending = {camera: renderer.start_render() for camera, renderer in renderers.items()}
            return {camera: image.result() for camera, image in pending.items()}

    def close(self) -> None:
        """Release every renderer (GL context, buffers and thread)."""
        with self._requests:
            for renderer in self._renderers.values():
                renderer.close()
            self._renderers.clear()

    def _renderer(self, camera: str, size: Size | None) -> CameraRenderer:
        if camera not in CAMERAS:
            raise ValueError(f"unknown camera {camera!r}; expected one of {CAMERAS}")
        size = size or self.default_size
        if size is None:
            raise DriverError("rendering is off (camera_size=None); pass a size or build the driver with one")
        width, height = int(size[0]), int(size[1])
        key = (camera, width, height)
        if key not in self._renderers:
            for name, value in TESSELLATION.items():
                setattr(self.model.vis.quality, name, value)
            self._renderers[key] = CameraRenderer(self.model, camera, (width, height))
        return self._renderers[key]
