"""``control_process=True``: the ``ur_ff`` robot's control loop in its own process.

:class:`ProcessStack` forks a child (:class:`lerobot_ff.control.process.ControlProcess`) that
opens the same :class:`~lerobot_ff.robots.ur_ff.stack.ControlStack` the robot opens in-process:
it connects the ur_rtde driver (and arms the controller's watchdog there, where the RTDE calls
are), the gripper, builds the :class:`~lerobot_ff.control.ControlLoop`, estimates the F/T bias,
opens the telemetry episodes (:class:`~lerobot_ff.robots.ur_ff.episodes.EpisodeTelemetry`, which
writes the same ``.npz`` files from there) and starts the
:class:`~lerobot_ff.control.RealTimeRunner`. The robot object in the LeRobot process keeps its
cameras and talks to the child through the clients: ``loop``, ``runner`` and ``driver`` from
:mod:`lerobot_ff.control.process`, ``episodes`` from here (:class:`EpisodesClient`, a dataset-hook
listener that sends the child what the episodes read of a dataset: :class:`DatasetRef`).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

from lerobot_ff.contracts import FRAME_ACTION_KEY, FRAME_STATE_KEY
from lerobot_ff.control.process import ControlProcess, DriverClient, Hosted, LoopClient, RunnerClient

from .episodes import EpisodeTelemetry
from .stack import ControlStack, come_to_rest

logger = logging.getLogger(__name__)


@dataclass
class DatasetMeta:
    total_episodes: int


@dataclass
class DatasetRef:
    """What :class:`EpisodeTelemetry` reads of a ``LeRobotDataset`` (``root``, ``fps``,
    ``meta.total_episodes``), sent to the control process; ``key`` tells the datasets apart (the
    dataset's ``id`` in the LeRobot process)."""

    key: int
    root: str
    fps: float
    meta: DatasetMeta

    @classmethod
    def of(cls, dataset) -> DatasetRef:
        return cls(
            id(dataset), str(dataset.root), float(dataset.fps), DatasetMeta(dataset.meta.total_episodes)
        )


class ChildEpisodes:
    """In the control process: the robot's :class:`EpisodeTelemetry`, with each :class:`DatasetRef`
    key standing for one object (the episodes tell datasets apart by identity)."""

    def __init__(self, episodes: EpisodeTelemetry):
        self.episodes = episodes
        self._datasets: dict[int, DatasetRef] = {}

    def _dataset(self, ref: DatasetRef) -> DatasetRef:
        kept = self._datasets.setdefault(ref.key, ref)
        kept.meta.total_episodes = ref.meta.total_episodes
        return kept

    def frame_added(self, ref: DatasetRef, frame: dict) -> None:
        self.episodes.frame_added(self._dataset(ref), frame)

    def episode_saved(self, ref: DatasetRef, index: int) -> None:
        self.episodes.episode_saved(self._dataset(ref), index)

    def episode_cleared(self, ref: DatasetRef) -> None:
        self.episodes.episode_cleared(self._dataset(ref))

    def observed(self, t: float) -> None:
        self.episodes.observed(t)

    def start(self, index: int, t0: float | None) -> None:
        self.episodes.start(index, t0)

    def end(self, path: str | None) -> Path | None:
        return self.episodes.end(path)

    def stop(self) -> Path | None:
        return self.episodes.stop()


class EpisodesClient:
    """The LeRobot process's side of the child's episode telemetry: what ``ur_ff`` and the dataset
    hooks call on ``robot.episodes``."""

    def __init__(self, process: ControlProcess):
        self._process = process

    def _call(self, method: str, *args):
        return self._process.call("episodes", method, *args)

    def observed(self, t: float) -> None:
        self._call("observed", t)

    def start(self, index: int, t0: float | None = None) -> None:
        self._call("start", index, t0)

    def end(self, path: str | Path | None = None) -> Path | None:
        return self._call("end", None if path is None else str(path))

    def stop(self) -> Path | None:
        """Save the open episode (else the run log) in the child; None, logged, if the child is gone."""
        if not self._process.alive:
            logger.error("ur_ff: the control process is gone: its open telemetry episode was not saved")
            return None
        return self._call("stop")

    def frame_added(self, dataset, frame: dict) -> None:
        identity = {key: frame[key] for key in (FRAME_ACTION_KEY, FRAME_STATE_KEY) if key in frame}
        self._call("frame_added", DatasetRef.of(dataset), identity)

    def episode_saved(self, dataset, index: int) -> None:
        self._call("episode_saved", DatasetRef.of(dataset), index)

    def episode_cleared(self, dataset) -> None:
        self._call("episode_cleared", DatasetRef.of(dataset))


class ProcessStack:
    """A :class:`~.stack.ControlStack` in a forked child process; here, its clients (``driver``,
    ``loop``, ``runner``, ``episodes``), called as the robot calls the stack in its own process.
    ``process`` is the child while open. With ``control_thread_priority`` the child's thread that
    answers the robot runs at SCHED_FIFO one below the control thread."""

    def __init__(self, config, limits, backend, name: str = "ur_ff-control"):
        self.config = config
        self.limits = limits
        self.backend = backend
        self.name = name
        self.process: ControlProcess | None = None
        self.driver = self.loop = self.runner = self.episodes = None
        self.gripper = None  # the child's

    def open(self) -> None:
        """Fork the child, which opens a :class:`~.stack.ControlStack` (what ``ControlStack.open``
        does, there) and hosts it until :meth:`close`."""
        config, limits, backend = self.config, self.limits, self.backend

        def build() -> Hosted:
            stack = ControlStack(config, limits, backend)
            stack.open()
            targets = {
                "stack": stack,
                "loop": stack.loop,
                "runner": stack.runner,
                "driver": stack.driver,
                "episodes": ChildEpisodes(stack.episodes),
            }
            return Hosted(targets, close=stack.close)

        priority = config.control_thread_priority
        serve_priority = None if priority is None else max(priority - 1, 1)  # below the control thread
        process = self.process = ControlProcess(build, name=self.name, serve_priority=serve_priority)
        self.driver = DriverClient(process, clock=backend.clock)  # ur_rtde's clock: read here
        self.runner = RunnerClient(process)
        self.episodes = EpisodesClient(process)
        self.loop = LoopClient(process)

    def configure(self) -> None:
        self.process.call("stack", "configure")

    def check(self) -> None:
        self.runner.check()

    def step(self, periods_per_step: float) -> None:
        raise RuntimeError("a control process runs in real time: nothing to step")

    def come_to_rest(self) -> None:
        come_to_rest(self.runner, self.loop, self.driver)

    def close(self) -> None:
        """Close the child: it stops its thread, saves the open episode, stops the robot and closes
        the driver and gripper."""
        self.process.close()
