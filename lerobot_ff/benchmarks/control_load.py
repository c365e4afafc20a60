"""What a LeRobot process runs beside the 500 Hz control thread, for ``lerobot-ff bench control --load``.

- ``policy``: an inference thread running LeRobot's ACT (``ACTPolicy.predict_action_chunk``, on the
  CPU, behind its pre-processor pipeline) back to back, as the RTC inference thread of
  ``lerobot-rollout`` does; the full-size ACT (ResNet-18 backbone, 512-d transformer, chunk 100)
  with random weights: the load is the arithmetic and the Python around it, not what it predicts.
- ``cameras``: the front and wrist cameras rendered by the simulation's renderer
  (:meth:`lerobot_ff.sim.driver.MujocoDriver.render`, what ``ur_ff.get_observation`` calls on the
  MuJoCo backend) once per action period in the main thread, each image turned into the
  policy's float tensor as LeRobot's observation processing does.
- ``both``: the two at once, the policy reading the latest images.
- ``both_other_process``: the same two in a child process (its own interpreter and GIL), the
  control thread's process only sending the actions: what the loop would see if the GIL were not
  shared, on the same CPUs. The difference to ``both`` is the GIL's share.
- ``idle_control_process``, ``both_control_process``: the control loop in its own process
  (:class:`lerobot_ff.control.process.ControlProcess`, what ``ur_ff``'s ``control_process=True``
  runs), nothing or the policy and the cameras in the benchmark's process, which sends the actions
  through the loop's client: the realistic setup of a policy beside a ``control_process`` robot.

The other loads run in the process of the control thread and share its GIL: that is what is measured.
"""

from __future__ import annotations

import threading
import time

import numpy as np

ACTION_PERIOD_S = 1 / 30  # s: the benchmark's actions, and the frame period of the camera load
CAMERAS = ("front", "wrist")
STATE_SIZE = 7  # x y z rx ry rz gripper
# quick: the smallest ACT and images (the structure of the report, not its numbers)
QUICK_ACT = {"dim_model": 32, "n_heads": 2, "dim_feedforward": 64, "n_encoder_layers": 1, "chunk_size": 10}


def make_act(camera_size: tuple[int, int], quick: bool, cameras: tuple[str, ...] = CAMERAS):
    """ACT (random weights, no download) and its pre-processor for ``cameras`` of ``camera_size`` (w, h) px."""
    from lerobot.configs.types import FeatureType, NormalizationMode, PolicyFeature
    from lerobot.policies.act.configuration_act import ACTConfig
    from lerobot.policies.act.modeling_act import ACTPolicy
    from lerobot.policies.act.processor_act import make_act_pre_post_processors

    width, height = camera_size
    inputs = {"observation.state": PolicyFeature(type=FeatureType.STATE, shape=(STATE_SIZE,))}
    for name in cameras:
        inputs[f"observation.images.{name}"] = PolicyFeature(
            type=FeatureType.VISUAL, shape=(3, height, width)
        )
    outputs = {"action": PolicyFeature(type=FeatureType.ACTION, shape=(STATE_SIZE,))}
    size = dict(QUICK_ACT, n_action_steps=QUICK_ACT["chunk_size"]) if quick else {}
    config = ACTConfig(
        device="cpu",
        pretrained_backbone_weights=None,  # torchvision weights would be downloaded
        input_features=inputs,
        output_features=outputs,
        normalization_mapping={
            "VISUAL": NormalizationMode.MEAN_STD,
            "STATE": NormalizationMode.MEAN_STD,
            "ACTION": NormalizationMode.MEAN_STD,
        },
        **size,
    )
    policy = ACTPolicy(config).eval()
    preprocessor, _ = make_act_pre_post_processors(config, dataset_stats=act_stats(config))
    return policy, preprocessor


def act_stats(config) -> dict:
    """Normalisation statistics of the random ACT: state and action about 0 with unit spread, images
    about 0.45 with spread 0.25."""
    import torch
    from lerobot.configs.types import FeatureType

    stats = {}
    for key, feature in {**config.input_features, **config.output_features}.items():
        if feature.type is FeatureType.VISUAL:
            stats[key] = {"mean": torch.full((3, 1, 1), 0.45), "std": torch.full((3, 1, 1), 0.25)}
        else:
            stats[key] = {"mean": torch.zeros(feature.shape), "std": torch.ones(feature.shape)}
    return stats


class Observation:
    """The latest observation (numpy, LeRobot's layout), written by the camera load, read by the policy."""

    def __init__(self, camera_size: tuple[int, int]):
        width, height = camera_size
        rng = np.random.default_rng(0)
        self.lock = threading.Lock()
        self.state = np.zeros(STATE_SIZE, dtype=np.float32)
        self.images = {name: rng.integers(0, 256, (height, width, 3), dtype=np.uint8) for name in CAMERAS}

    def batch(self) -> dict:
        """The observation as the policy's pre-processor takes it: float tensors, images (3, H, W) in [0, 1]."""
        import torch

        with self.lock:
            images = dict(self.images)
            state = self.state.copy()
        batch = {"observation.state": torch.from_numpy(state)}
        for name, image in images.items():
            batch[f"observation.images.{name}"] = torch.from_numpy(image).permute(2, 0, 1).float() / 255.0
        return batch


class PolicyLoad:
    """An inference thread: pre-processor + ``predict_action_chunk`` back to back until stopped."""

    def __init__(self, observation: Observation, camera_size: tuple[int, int], quick: bool):
        self.observation = observation
        self.policy, self.preprocessor = make_act(camera_size, quick)
        self.inferences = 0
        self.inference_s: list[float] = []
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._infer()  # warm up: first-call allocations are not part of the load

    def _infer(self) -> None:
        import torch

        with torch.inference_mode():
            self.policy.predict_action_chunk(self.preprocessor(self.observation.batch()))

    def _run(self) -> None:
        while not self._stop.is_set():
            began = time.perf_counter()
            self._infer()
            self.inference_s.append(time.perf_counter() - began)
            self.inferences += 1

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="policy-inference", daemon=True)
        self._thread.start()

    def frame(self) -> None:
        """Nothing in the main thread: the policy has its own thread."""

    def stop(self) -> dict:
        self._stop.set()
        self._thread.join()
        durations = np.asarray(self.inference_s) * 1e3
        return {
            "inferences": self.inferences,
            "inference_median_ms": float(np.median(durations)) if len(durations) else None,
        }


class CameraLoad:
    """Both cameras rendered by the simulation once per ``frame`` (main thread), kept as the observation."""

    def __init__(self, observation: Observation, camera_size: tuple[int, int]):
        from lerobot_ff.sim.driver import MujocoDriver

        self.observation = observation
        self.driver = MujocoDriver(camera_size=camera_size)
        self.driver.connect()
        self.frames = 0
        self.render_s = 0.0

    def start(self) -> None:
        self.frame()  # warm up: the renderer's GL context is made on the first render
        self.frames, self.render_s = 0, 0.0

    def frame(self) -> None:
        began = time.perf_counter()
        images = self.driver.render_all(dict.fromkeys(CAMERAS))
        with self.observation.lock:
            self.observation.images.update(images)
        self.render_s += time.perf_counter() - began
        self.frames += len(images)

    def stop(self) -> dict:
        self.driver.disconnect()
        return {
            "frames": self.frames,
            "render_ms_per_frame": self.render_s / self.frames * 1e3 if self.frames else None,
        }


class Loads:
    """The loads of one condition, started, fed a main-thread ``frame`` per action period, stopped."""

    def __init__(self, name: str, camera_size: tuple[int, int], quick: bool):
        self.name = name
        observation = Observation(camera_size)
        self.parts: dict[str, PolicyLoad | CameraLoad] = {}
        if name in ("cameras", "both"):
            self.parts["cameras"] = CameraLoad(observation, camera_size)
        if name in ("policy", "both"):
            self.parts["policy"] = PolicyLoad(observation, camera_size, quick)

    def start(self) -> None:
        for part in self.parts.values():
            part.start()

    def frame(self) -> None:
        for part in self.parts.values():
            part.frame()

    def stop(self) -> dict:
        return {name: part.stop() for name, part in self.parts.items()}


def _child(name: str, camera_size: tuple[int, int], quick: bool, ready, go, stop, results) -> None:
    """Child process of :class:`OtherProcessLoads`: the loads of ``name``, one frame per action period."""
    loads = Loads(name, camera_size, quick)
    ready.set()
    go.wait()
    loads.start()
    next_frame = time.perf_counter()
    while not stop.is_set():
        loads.frame()
        next_frame += ACTION_PERIOD_S
        stop.wait(max(0.0, next_frame - time.perf_counter()))
    results.put(loads.stop())


class OtherProcessLoads:
    """:class:`Loads` of ``name`` in a child process (spawned: a fresh interpreter with its own GIL)."""

    def __init__(self, name: str, camera_size: tuple[int, int], quick: bool, timeout_s: float = 120.0):
        import multiprocessing

        context = multiprocessing.get_context("spawn")
        self.ready, self.go, self._stop = context.Event(), context.Event(), context.Event()
        self.results = context.Queue()
        self.process = context.Process(
            target=_child,
            args=(name, camera_size, quick, self.ready, self.go, self._stop, self.results),
            daemon=True,
        )
        self.process.start()
        if not self.ready.wait(timeout_s):
            self.process.kill()
            raise RuntimeError(f"the load process did not get ready within {timeout_s:.0f} s")

    def start(self) -> None:
        self.go.set()

    def frame(self) -> None:
        """Nothing in this process."""

    def stop(self) -> dict:
        self._stop.set()
        counts = self.results.get(timeout=120.0)
        self.process.join(10.0)
        return counts


CONTROL_PROCESS_SUFFIX = "_control_process"  # the control loop in its own process, the loads here
CONDITIONS = (
    "idle",
    "policy",
    "cameras",
    "both",
    "both_other_process",
    "idle" + CONTROL_PROCESS_SUFFIX,
    "both" + CONTROL_PROCESS_SUFFIX,
)


def make_loads(name: str, camera_size: tuple[int, int], quick: bool) -> Loads | OtherProcessLoads | None:
    """The loads of condition ``name`` (None for "idle" and "idle_control_process")."""
    name = name.removesuffix(CONTROL_PROCESS_SUFFIX)
    if name == "idle":
        return None
    if name.endswith("_other_process"):
        return OtherProcessLoads(name.removesuffix("_other_process"), camera_size, quick)
    return Loads(name, camera_size, quick)
