"""Per-episode control-rate telemetry of ``ur_ff``, delimited by the dataset being recorded.

File layout: docs/ARCHITECTURE.md, "Telemetry log". The dataset tells the robot where its episodes
are (:mod:`lerobot_ff.robots.ur_ff.dataset_hooks`):

- its first ``add_frame`` of an episode opens that episode's log at ``t0``, the driver time of the
  robot's latest observation (the frame's); every ``add_frame`` moves the episode's last frame;
- ``save_episode`` writes the rows from ``t0`` to the last frame plus one frame period (the reset
  period lerobot-record runs before saving is not the episode's) as ``episode_XXXXXX.npz``, with
  the index the dataset gave the episode, into ``telemetry_dir`` or else
  ``<dataset root>/meta/ff_telemetry``;
- ``clear_episode_buffer`` (re-record) discards the open log;
- a saved episode also joins the ``recording`` entry of the dataset's provenance sidecar
  (:func:`lerobot_ff.robots.ur_ff.recording.record_episode`).

Scripts that know their episodes call :meth:`EpisodeTelemetry.start` / :meth:`EpisodeTelemetry.end`.
A failure of the control loop or a disconnect saves the open episode as it stands. With
``telemetry_dir`` set, a connection that never records an episode (lerobot-teleoperate,
lerobot-rollout without a dataset) is saved whole at the end as ``run_<connect time>.npz``.

Threading: dataset events and script calls come from the caller's thread, a failure from the
control thread; one lock orders them. The control thread only ever appends to the log the loop
holds (:meth:`ControlLoop.swap_telemetry` exchanges it).
"""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

import numpy as np

from lerobot_ff.contracts import telemetry_file_name, telemetry_path
from lerobot_ff.control import ControlLoop, TelemetryLog
from lerobot_ff.control.telemetry import save_rows

from .recording import record_episode

logger = logging.getLogger(__name__)

IDLE_LOG_ROWS = 8192  # ticks kept outside episodes (a ring), ~16 s at 500 Hz
EPISODE_LOG_MAX_S = 900.0  # longest episode (or run) log kept, s: older rows are dropped


def idle_log() -> TelemetryLog:
    """The ring of recent ticks the loop logs into outside episodes."""
    return TelemetryLog(max_rows=IDLE_LOG_ROWS)


def rows_between(
    rows: dict[str, np.ndarray], start: float, end: float | None = None
) -> dict[str, np.ndarray]:
    """The rows with ``start <= t < end`` (s; ``end`` None: no upper bound)."""
    t = rows["t"]
    keep = t >= start if end is None else (t >= start) & (t < end)
    return {name: values[keep] for name, values in rows.items()}


@dataclass
class Episode:
    """An open episode log; times in s on the driver clock."""

    t0: float  # the first frame
    index: int
    dataset: object | None = None  # the LeRobotDataset whose frames these are (None: a script's)
    last_frame: float | None = None
    earlier: dict[str, np.ndarray] | None = None  # rows since t0 logged before the episode's own log


class EpisodeTelemetry:
    """The episode logs of one connection of a robot's control ``loop`` (a dataset-hook listener)."""

    def __init__(
        self, loop: ControlLoop, telemetry_dir: str | Path | None = None, recording: dict | None = None
    ):
        self.loop = loop
        self.recording = recording  # the robot's recording settings, for the dataset's provenance
        self.telemetry_dir = None if telemetry_dir is None else Path(telemetry_dir)
        self.episode: Episode | None = None
        self.observed_at: float | None = None  # s, driver clock of the latest observation
        self.stopped = False
        self._lock = threading.Lock()
        self._episode_rows = int(EPISODE_LOG_MAX_S / loop.dt)
        self._run: tuple[float, Path] | None = None  # (start s, file) while the run log is kept
        if self.telemetry_dir is not None:
            name = datetime.now().strftime("run_%Y%m%d-%H%M%S-%f.npz")
            self.loop.swap_telemetry(TelemetryLog(max_rows=self._episode_rows))
            self._run = (self._now(), self.telemetry_dir / name)

    def _now(self) -> float:
        return self.loop.driver.now()

    def observed(self, t: float) -> None:
        """The robot read an observation at driver time t (s)."""
        self.observed_at = t

    # --- dataset events (lerobot_ff.robots.ur_ff.dataset_hooks) -------------------------------

    def frame_added(self, dataset) -> None:
        """A frame (the latest observation's) joined ``dataset``'s episode buffer."""
        with self._lock:
            if self.stopped:
                return
            t = self._now() if self.observed_at is None else self.observed_at
            if self.episode is None:
                # The buffer was created with (and will be saved under) the dataset's episode count.
                self._open(Episode(t0=t, index=dataset.meta.total_episodes, dataset=dataset))
            if self.episode.dataset is dataset:
                self.episode.last_frame = t

    def episode_saved(self, dataset, index: int) -> None:
        """``dataset`` saved its buffered episode as ``index``: write that episode's log."""
        with self._lock:
            episode = self.episode
            if self.stopped or episode is None or episode.dataset is not dataset:
                return
            self._close(self._path(index, dataset), end=episode.last_frame + 1.0 / dataset.fps)
            if self.recording is not None:
                record_episode(dataset.root, self.recording, index)

    def episode_cleared(self, dataset) -> None:
        """``dataset`` discarded its buffered episode (re-record): discard its log."""
        with self._lock:
            if self.stopped or self.episode is None or self.episode.dataset is not dataset:
                return
            self.episode = None
            self.loop.swap_telemetry(idle_log())
            logger.info("ur_ff: discarded the control-rate log of the re-recorded episode")

    # --- scripts, failures, disconnect ---------------------------------------------------------

    def start(self, index: int, t0: float | None = None) -> None:
        """Open episode ``index`` (saving an open one first); ``t0`` s on the driver clock, default now."""
        with self._lock:
            if self.episode is not None:
                self._close(self._open_path())
            self._open(Episode(t0=self._now() if t0 is None else float(t0), index=int(index)))

    def end(self, path: str | Path | None = None) -> Path | None:
        """Save the open episode to ``path`` (default: its place, see the module docstring).

        Returns the file written, or None without an episode or without a place to save it.
        """
        with self._lock:
            if self.episode is None:
                return None
            return self._close(self._open_path() if path is None else Path(path))

    def stop(self) -> Path | None:
        """The loop failed or the robot disconnects: save the open episode (else the run log) as it
        stands and ignore later events. Idempotent; returns the file written, if any."""
        with self._lock:
            self.stopped = True
            if self.episode is not None:
                return self._close(self._open_path())
            if self._run is None:
                return None
            (start, path), self._run = self._run, None
            log = self.loop.swap_telemetry(idle_log())
            saved = save_rows(path, log.arrays(t0=start))
            logger.info("ur_ff: saved %d control ticks of this connection to %s", len(log), saved)
            return saved

    # --- internals (caller holds the lock) ---------------------------------------------------------

    def _open(self, episode: Episode) -> None:
        previous = self.loop.swap_telemetry(TelemetryLog(max_rows=self._episode_rows))
        episode.earlier = rows_between(previous.arrays(), episode.t0)
        self.episode, self._run = episode, None  # the run log is kept only if no episode is recorded

    def _close(self, path: Path | None, end: float | None = None) -> Path | None:
        """Swap the open episode's log out and save its rows from t0 to ``end`` (s, driver clock)."""
        episode, self.episode = self.episode, None
        log = self.loop.swap_telemetry(idle_log())
        if path is None:
            return None
        later = log.arrays()
        rows = rows_between(
            {name: np.concatenate([episode.earlier[name], values]) for name, values in later.items()},
            episode.t0,
            end,
        )
        rows["t"] = rows["t"] - episode.t0
        if log.dropped_rows:
            logger.warning(
                "ur_ff: the episode log lost its first %d ticks (longer than %.0f s)",
                log.dropped_rows,
                EPISODE_LOG_MAX_S,
            )
        saved = save_rows(path, rows)
        logger.info("ur_ff: saved %d control ticks of the episode to %s", len(rows["t"]), saved)
        return saved

    def _open_path(self) -> Path | None:
        """Where the open episode goes."""
        return self._path(self.episode.index, self.episode.dataset)

    def _path(self, index: int, dataset) -> Path | None:
        """``<telemetry_dir>/episode_XXXXXX.npz``, else the dataset's; None with neither."""
        if self.telemetry_dir is not None:
            return self.telemetry_dir / telemetry_file_name(index)
        return None if dataset is None else telemetry_path(Path(dataset.root), index)
