"""Find each episode's control-rate log, and refuse any log that is another episode's.

An episode's own place is ``<root>/meta/ff_telemetry/episode_XXXXXX.npz``; ``--telemetry-from``
names more folders (a dataset's ``meta/ff_telemetry`` or a ``telemetry_dir``) whose logs are matched
by content, which is how a log finds its episode again after ``lerobot-edit-dataset`` renumbered,
split or merged the episodes. What makes a log an episode's: :func:`~lerobot_ff.datasets.telemetry.episode_mismatch`.
"""

from __future__ import annotations

import hashlib
import shutil
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_ff.contracts import POSE_KEYS, TELEMETRY_DIR, telemetry_path
from lerobot_ff.datasets.errors import DatasetConversionError
from lerobot_ff.datasets.source import SourceDataset, SourceEpisode
from lerobot_ff.datasets.telemetry import (
    DURATION_TOLERANCE_FRAMES,
    ReferenceLog,
    check_coverage,
    episode_mismatch,
    load_reference_log,
)

UR_FF_ROBOT_TYPE = "ur_ff"  # a dataset's info.json robot_type recorded by lerobot-ff's robot
IN_PLACE_BACKUP_SUFFIX = "_old"  # lerobot-edit-dataset's get_output_path: the edited dataset's backup


@dataclass(frozen=True)
class LogMatch:
    """The outcome for one episode: the log to fit on (None: fit on the actions) and why."""

    log: ReferenceLog | None = None
    path: Path | None = None
    refused: str | None = None  # why the episode has no usable log, when it should have one

    def provenance(self) -> dict:
        """What the converted dataset's provenance records of it."""
        if self.log is not None:
            identity = "frames" if self.log.frame_action is not None else "reference"
            return {"telemetry_log": str(self.path), "telemetry_identity": identity}
        return {} if self.refused is None else {"telemetry_refused": self.refused}


def _identity_key(frame_action: np.ndarray) -> str:
    stored = np.ascontiguousarray(frame_action, dtype=np.float32)
    return hashlib.sha256(repr(stored.shape).encode() + stored.tobytes()).hexdigest()


def _content_key(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def in_place_backup(root: Path) -> Path | None:
    """``<root>_old``, where an in-place ``lerobot-edit-dataset`` moved the dataset it edited, if it
    holds telemetry logs (then searched without being named)."""
    backup = root.with_name(root.name + IN_PLACE_BACKUP_SUFFIX)
    return backup if any((backup / TELEMETRY_DIR).glob("*.npz")) else None


class EpisodeLogs:
    """The candidate logs of one source dataset's episodes (its own, and those of ``folders``)."""

    def __init__(self, source: SourceDataset, folders: list[Path], required: bool = False):
        self.root, self.fps = source.root, source.fps
        self.pose_columns = [source.action_names.index(key) for key in POSE_KEYS]
        # every episode must have its log: asked for, a ur_ff recording, or folders to search
        recorded_by_ur_ff = source.info.get("robot_type") == UR_FF_ROBOT_TYPE
        self.required = required or recorded_by_ur_ff or bool(folders)
        self._missing = (
            "and the dataset was recorded by ur_ff" if recorded_by_ur_ff else "and one was asked for"
        )
        backup = in_place_backup(source.root)
        self.folders = folders + ([backup] if backup is not None and backup not in folders else [])
        self._by_identity: dict[str, list[Path]] = {}  # identity key -> logs with frame_action
        self._older: list[tuple[Path, float]] = []  # (log, span s) without frame_action
        for folder in self.folders:
            self._index(folder)

    def _index(self, folder: Path) -> None:
        logs_folder = folder / TELEMETRY_DIR if (folder / TELEMETRY_DIR).is_dir() else folder
        paths = sorted(logs_folder.glob("*.npz"))
        if not paths:
            raise DatasetConversionError(
                f"--telemetry-from {folder}: no telemetry logs in {logs_folder} (expected a dataset with "
                f"{TELEMETRY_DIR}/episode_*.npz or a folder of them)"
            )
        for path in paths:
            log = load_reference_log(path)
            if log.frame_action is not None:
                self._by_identity.setdefault(_identity_key(log.frame_action), []).append(path)
            else:
                self._older.append((path, float(log.t[-1])))

    def _mismatch(self, log: ReferenceLog, episode: SourceEpisode) -> str | None:
        return episode_mismatch(log, episode.actions, episode.states, self.fps, self.pose_columns)

    def _candidates(self, episode: SourceEpisode) -> list[Path]:
        """Logs of ``folders`` that are ``episode``'s; one per distinct content."""
        paths = list(self._by_identity.get(_identity_key(episode.actions.astype(np.float32)), []))
        span, tolerance = episode.num_frames / self.fps, DURATION_TOLERANCE_FRAMES / self.fps
        paths += [path for path, end in self._older if abs(end - span) <= tolerance]
        matching = {}
        for path in paths:
            if self._mismatch(load_reference_log(path), episode) is None:
                matching.setdefault(_content_key(path) if len(paths) > 1 else path, path)
        return list(matching.values())

    def find(self, episode: SourceEpisode) -> LogMatch:
        """The log of ``episode``, or why it has none.

        Raises:
            DatasetConversionError: a log is corrupt or does not cover the episode's frames.
        """
        h = 1.0 / self.fps
        duration, tolerance = (episode.num_frames - 1) * h, h / 2
        own = telemetry_path(self.root, episode.index)
        refused = None
        if own.exists():
            log = load_reference_log(own)
            mismatch = self._mismatch(log, episode)
            if mismatch is None:
                check_coverage(log, own, duration, tolerance)
                return LogMatch(log, own)
            refused = f"{own} is not this episode's control-rate log: {mismatch}"
        elif not self.required:
            return LogMatch()
        found = self._candidates(episode) if self.folders else []
        if len(found) == 1:
            log = load_reference_log(found[0])
            check_coverage(log, found[0], duration, tolerance)
            return LogMatch(log, found[0])
        searched = ", ".join(str(folder) for folder in self.folders)
        if len(found) > 1:
            return LogMatch(
                refused=f"{len(found)} different logs in {searched} match it: "
                + ", ".join(str(path) for path in found)
            )
        refused = refused or f"no control-rate log ({own} is missing, {self._missing})"
        return LogMatch(refused=refused + (f"; none in {searched} matches it" if self.folders else ""))


def place_logs(root: Path, logs: Mapping[int, Path]) -> None:
    """``root/meta/ff_telemetry`` := copies of ``logs`` (episode index -> file) under their indices and
    nothing else. The copies are staged first, so ``logs`` may be files of that very folder."""
    folder = root / TELEMETRY_DIR
    staging = folder.with_name(f".{folder.name}.partial")
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    for index, path in logs.items():
        shutil.copyfile(path, staging / telemetry_path(root, index).name)
    shutil.rmtree(folder, ignore_errors=True)
    if logs:
        staging.rename(folder)
    else:
        staging.rmdir()
