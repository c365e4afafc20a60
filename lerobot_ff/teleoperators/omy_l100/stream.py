"""The leader's sample stream: a thread reading the arm as fast as the bus answers.

Each read cycle (:meth:`LeaderStream.sample_once`) gets the joint angles, the mapped handle pose and
the trigger from the leader's ``read`` function, differentiates the mapped pose (the trajectory
core's ``StreamDifferentiator``), asks the clutch for the robot target and keeps the result as the
latest :class:`LeaderSample`; a robot attached with :meth:`LeaderStream.feed` receives every
(decimated) engaged target through ``feed_stream``. A failed read keeps the last good sample,
flagged stale; ``stale_timeout_s`` without a good read makes the stream stale: the clutch
disengages and ``on_fault`` is told (the leader switches its gravity compensation off).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import threading
import time
from collections.abc import Callable
from typing import Protocol

import numpy as np

from lerobot_ff.teleoperators.omy_l100.clutch import Clutch
from lerobot_ff.teleoperators.omy_l100.config_omy_l100 import OmyL100Config
from lerobot_ff.trajectory.finite_difference import StreamDifferentiator

logger = logging.getLogger(__name__)

# One read cycle: joint angles (6,) rad, mapped handle pose (6,) (m, rotvec rad, robot base frame),
# trigger travel [0, 1]; raises ConnectionError or RuntimeError when the bus read fails.
ReadCycle = Callable[[], tuple[np.ndarray, np.ndarray, float]]


class StreamTarget(Protocol):
    """A robot fed by the leader at the device rate (``ur_ff`` in ``stream`` reference mode)."""

    def feed_stream(self, t: float | None, pose: np.ndarray, gripper: float | None) -> None:
        """One sample: pose (6,) robot base frame (m, rotvec rad) at ``t`` (s, robot clock; None: now)."""


@dataclasses.dataclass(frozen=True)
class LeaderSample:
    """One read cycle of the leader (all poses in the robot base frame)."""

    t: float  # s, clock of the sampling thread (time.perf_counter)
    seq: int  # number of good reads so far
    joints_rad: np.ndarray  # (6,) joint1..joint6
    mapped_pose: np.ndarray  # (6,) calibrated 1:1 map of the handle (m, rotvec rad)
    target: np.ndarray | None  # (6,) robot TCP target, None while not engaged
    twist: np.ndarray  # (6,) filtered FD velocity [m/s; rad/s] of the target (mapped pose, scaled)
    gripper: float  # trigger travel in [0, 1]
    stale: bool = False  # the latest read failed: this is the last good sample


class Decimator:
    """Passes the first sample of each ``1/rate_hz`` time bin (``rate_hz=None``: every sample).

    Bins are counted from the first sample, so the average pass rate is ``rate_hz`` whenever the
    input is faster, without drift (the paper's 5/15/60/500 Hz device-rate study).
    """

    def __init__(self, rate_hz: float | None):
        if rate_hz is not None and not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"rate_hz must be a positive number of Hz or None, got {rate_hz}")
        self.rate_hz = rate_hz
        self.reset()

    def reset(self) -> None:
        self._t0: float | None = None
        self._last_bin = -1

    def __call__(self, t: float) -> bool:
        if self.rate_hz is None:
            return True
        if self._t0 is None:
            self._t0 = t
        current_bin = math.floor((t - self._t0) * self.rate_hz)
        if current_bin > self._last_bin:
            self._last_bin = current_bin
            return True
        return False


class LeaderStream:
    """The sampling thread of one leader, its latest sample and the feed of an attached robot."""

    def __init__(
        self,
        read: ReadCycle,
        clutch: Clutch,
        config: OmyL100Config,
        on_fault: Callable[[str], None],
        name: str,
    ):
        self.read = read
        self.clutch = clutch
        self.on_fault = on_fault  # told why the stream stopped being trustworthy
        self.name = name
        self.stale_timeout_s = config.stale_timeout_s
        self.period_s = 0.0 if config.sample_rate_hz is None else 1.0 / config.sample_rate_hz
        self.translation_scale = config.translation_scale
        self.clock = time.perf_counter
        self.read_errors = 0
        self.error: BaseException | None = None  # what stopped the thread
        self._lock = threading.Lock()
        self._new_sample = threading.Condition(self._lock)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._differentiator = StreamDifferentiator(
            config.velocity_cutoff_hz, dim=6, max_gap_s=config.stale_timeout_s
        )
        self._decimator = Decimator(config.stream_rate_hz)
        self._sample: LeaderSample | None = None
        self._last_good_t: float | None = None
        self._rate_origin: tuple[int, float] | None = None  # (seq, t) of the first good read of this run
        self._stale = False
        self._feed_target: StreamTarget | None = None

    def feed(self, target: StreamTarget | None) -> None:
        """Send every (decimated) engaged target to ``target.feed_stream`` (None: stop feeding)."""
        with self._lock:
            self._feed_target = target
            self._decimator.reset()

    def sample_once(self, t: float | None = None) -> LeaderSample | None:
        """One read cycle at time ``t`` (s, default ``clock()``); returns the latest sample (flagged
        stale when this read failed), or None before the first good read."""
        t = self.clock() if t is None else t
        try:
            joints, mapped, gripper = self.read()
        except (ConnectionError, RuntimeError) as e:
            return self._on_read_error(t, e)
        twist = self._differentiator.update(t, mapped)
        twist[:3] *= self.translation_scale
        target = self.clutch.target(mapped)
        with self._lock:
            seq = 1 if self._sample is None else self._sample.seq + 1
            sample = LeaderSample(t, seq, joints, mapped, target, twist, gripper)
            self._sample = sample
            self._last_good_t = t
            self._rate_origin = (seq, t) if self._rate_origin is None else self._rate_origin
            self._stale = False
            feed_target = self._feed_target
            if target is None:
                self._decimator.reset()  # the first engaged target goes out at once
            self._new_sample.notify_all()
        if target is not None and feed_target is not None and self._decimator(t):
            self._feed(feed_target, target, gripper)
        return sample

    def _feed(self, feed_target: StreamTarget, target: np.ndarray, gripper: float) -> None:
        try:
            feed_target.feed_stream(None, target, gripper)  # None: stamped on the robot's clock
        except Exception as e:
            logger.error(
                f"{self.name}: the robot refused a stream sample ({e}); stopped streaming and disengaged"
            )
            with self._lock:
                self._feed_target = None
            self.clutch.disengage()

    def _on_read_error(self, t: float, error: Exception) -> LeaderSample | None:
        self.read_errors += 1
        logger.debug(f"{self.name}: read failed: {error}")
        with self._lock:
            if self._sample is not None:
                self._sample = dataclasses.replace(self._sample, stale=True)
            became_stale = (
                not self._stale
                and self._last_good_t is not None
                and t - self._last_good_t > self.stale_timeout_s
            )
            self._stale = self._stale or became_stale
            self._new_sample.notify_all()
            sample = self._sample
        if became_stale:
            logger.warning(
                f"{self.name}: no good read for {t - self._last_good_t:.3f} s ({self.read_errors} read errors):"
                " the stream is stale, disengaging (the robot holds its last target)"
            )
            self.clutch.disengage()
            self.on_fault("the stream is stale")
        return sample

    @property
    def is_stale(self) -> bool:
        """True after ``stale_timeout_s`` without a good read."""
        return self._stale

    @property
    def latest(self) -> LeaderSample | None:
        return self._sample

    @property
    def rate_hz(self) -> float:
        """Average rate of good reads since the stream (re)started (Hz)."""
        with self._lock:
            if self._rate_origin is None or self._sample.seq == self._rate_origin[0]:
                return 0.0
            return (self._sample.seq - self._rate_origin[0]) / (self._last_good_t - self._rate_origin[1])

    def wait_for_sample(self, after_seq: int = 0, timeout_s: float = 1.0) -> LeaderSample:
        """Block until a sample with ``seq > after_seq`` exists; raises ``TimeoutError``, or
        ``RuntimeError`` when the sampling thread failed."""
        with self._new_sample:
            if not self._new_sample.wait_for(
                lambda: self.error is not None or (self._sample is not None and self._sample.seq > after_seq),
                timeout=timeout_s,
            ):
                raise TimeoutError(
                    f"{self.name}: no new sample within {timeout_s} s ({self.read_errors} read errors)"
                )
            if self.error is not None:
                raise RuntimeError(f"{self.name}: the sampling thread failed: {self.error!r}") from self.error
            return self._sample

    def start(self) -> None:
        """Start the sampling thread."""
        self.error = None
        self._restart()
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name=f"{self.name} sampler", daemon=True)
        self._thread.start()

    def stop(self) -> bool:
        """Stop the sampling thread (then drive :meth:`sample_once` yourself); True if it was running."""
        if self._thread is None:
            return False
        self._stop.set()
        self._thread.join()
        self._thread = None
        self._restart()
        return True

    def _restart(self) -> None:
        """Forget the velocity history, decimation phase and rate origin: a new clock may follow."""
        with self._lock:
            self._differentiator.reset()
            self._decimator.reset()
            self._rate_origin = None

    def _run(self) -> None:
        next_t = self.clock()
        try:
            while not self._stop.is_set():
                self.sample_once()
                if self.period_s:
                    next_t += self.period_s
                    self._stop.wait(max(0.0, next_t - self.clock()))
        except Exception as e:
            logger.exception(f"{self.name}: the sampling thread failed")
            self.error = e
            self.clutch.disengage()
            self.on_fault("the sampling thread failed")
            with self._lock:
                self._new_sample.notify_all()
