"""Read and validate the source LeRobot v3.0 dataset of pose actions, without writing to it.

Every file the conversion will read or rewrite is opened here first (info, data, meta/episodes,
stats), so a corrupt one is a :class:`DatasetConversionError` naming it before anything is copied.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from lerobot_ff.contracts import POSE_KEYS
from lerobot_ff.datasets.errors import DatasetConversionError

INFO_PATH = "meta/info.json"
STATS_PATH = "meta/stats.json"
EPISODES_DIR = "meta/episodes"
DATA_COLUMNS = ("episode_index", "frame_index", "timestamp", "action")
STATE_COLUMN = "observation.state"
TIMESTAMP_TOLERANCE_S = 1e-4
"""Largest deviation of a frame timestamp from the uniform grid ``k / fps`` (LeRobot's default)."""
MAX_REPORTED_PROBLEMS = 20


@dataclass(frozen=True)
class SourceEpisode:
    """The actions of one episode.

    Attributes:
        index: episode index.
        actions: ``(N, D)`` action vectors, columns named by the dataset's action ``names``.
        states: ``(N, S)`` ``observation.state`` vectors, or None if the dataset has none (they
            identify the episode's telemetry log).
    """

    index: int
    actions: np.ndarray
    states: np.ndarray | None = None

    @property
    def num_frames(self) -> int:
        return len(self.actions)


@dataclass(frozen=True)
class SourceDataset:
    """What the conversion needs to know about the source.

    Attributes:
        root: dataset root.
        info: the parsed ``meta/info.json``.
        action_names: names of the action vector's entries.
        episodes: episodes in index order.
        data_files: the data parquet files, relative to ``root``.
    """

    root: Path
    info: dict
    action_names: list[str]
    episodes: list[SourceEpisode]
    data_files: list[Path]

    @property
    def fps(self) -> float:
        return float(self.info["fps"])


def read_info(root: Path) -> dict:
    """Parse ``meta/info.json`` of a LeRobot v3.0 dataset at ``root``."""
    path = root / INFO_PATH
    if not path.is_file():
        raise DatasetConversionError(f"no LeRobot dataset at {root}: {INFO_PATH} is missing")
    info = read_json(path)
    if not str(info.get("codebase_version", "")).startswith("v3."):
        raise DatasetConversionError(
            f"{path} has codebase_version {info.get('codebase_version')!r}; expected a v3.x dataset "
            "(convert older datasets with lerobot's convert_dataset_v21_to_v30 first)"
        )
    if "fps" not in info:
        raise DatasetConversionError(f"{path} has no 'fps' (the frame rate, Hz, that sets the knot spacing)")
    fps = info["fps"]
    if isinstance(fps, bool) or not isinstance(fps, int | float) or not (math.isfinite(fps) and fps > 0):
        raise DatasetConversionError(f"{path}: fps is {fps!r}; expected a positive finite number (Hz)")
    return info


def read_json(path: Path) -> dict:
    """The JSON object in ``path``; DatasetConversionError naming the file if it is not one."""
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise DatasetConversionError(f"{path} is not valid JSON ({error})") from None
    if not isinstance(data, dict):
        raise DatasetConversionError(f"{path} holds a JSON {type(data).__name__}; expected an object")
    return data


def read_parquet(path: Path, columns: tuple[str, ...]) -> pa.Table:
    """``columns`` of the parquet file ``path``; DatasetConversionError naming the file if it is not
    readable or lacks one of them."""
    try:
        names = pq.read_schema(path).names
        missing = [column for column in columns if column not in names]
        if missing:
            raise DatasetConversionError(f"{path} lacks the column(s) {missing} (it has {names})")
        return pq.read_table(path, columns=list(columns))
    except (pa.ArrowException, OSError) as error:
        raise DatasetConversionError(f"{path} is not a readable parquet file ({error})") from None


def action_names_of(info: dict) -> list[str]:
    """Validated names of the ``action`` feature: a flat float vector naming the six pose keys."""
    feature = info.get("features", {}).get("action")
    if feature is None:
        raise DatasetConversionError(
            f"the dataset has no 'action' feature (features: {sorted(info.get('features', {}))}); "
            f"expected a float vector named with {list(POSE_KEYS)}"
        )
    shape = tuple(feature.get("shape", ()))
    if feature.get("dtype") not in ("float32", "float64") or len(shape) != 1:
        raise DatasetConversionError(
            f"the 'action' feature is dtype {feature.get('dtype')!r} with shape {shape}; "
            "expected a float32/float64 vector of shape (D,)"
        )
    names = feature.get("names")
    if not isinstance(names, list) or len(names) != shape[0]:
        raise DatasetConversionError(
            f"the 'action' feature's names are {names!r}; expected a list of {shape[0]} names "
            f"including {list(POSE_KEYS)}"
        )
    missing = [key for key in POSE_KEYS if key not in names]
    if missing:
        raise DatasetConversionError(
            f"the 'action' feature names {names} lack the pose keys {missing}; "
            f"expected {list(POSE_KEYS)} (TCP pose, rotation vector)"
        )
    return list(names)


def _episode_problems(
    episode_index: int, frame_index: np.ndarray, timestamps: np.ndarray, actions: np.ndarray, fps: float
) -> list[str]:
    problems = []
    if not np.array_equal(frame_index, np.arange(len(frame_index))):
        problems.append(f"episode {episode_index}: frame_index is not 0, 1, ..., {len(frame_index) - 1}")
    deviation = np.abs((timestamps - timestamps[0]) - np.arange(len(timestamps)) / fps)
    if len(deviation) and deviation.max() > TIMESTAMP_TOLERANCE_S:
        frame = int(np.argmax(deviation > TIMESTAMP_TOLERANCE_S))
        problems.append(
            f"episode {episode_index}: non-uniform timestamps, frame {frame} is at "
            f"{timestamps[frame] - timestamps[0]:.6f} s after the first frame instead of {frame / fps:.6f} s "
            f"(expected a uniform {fps} fps grid within {TIMESTAMP_TOLERANCE_S} s)"
        )
    bad_frames = np.flatnonzero(~np.isfinite(actions).all(axis=1))
    if len(bad_frames):
        frame = int(bad_frames[0])
        problems.append(
            f"episode {episode_index}: {len(bad_frames)} frame(s) with NaN/inf actions, the first is "
            f"frame {frame}: {actions[frame].tolist()}"
        )
    return problems


def _vector_column(table: pa.Table, name: str, path: Path, declared_width: int | None) -> np.ndarray:
    """The fixed-size list column ``name`` as a ``(rows, width)`` float64 array."""
    column = table.column(name).combine_chunks()
    values = column.flatten().to_numpy().astype(np.float64)
    width = len(values) // max(len(column), 1)
    if (declared_width is not None and width != declared_width) or width * len(column) != len(values):
        raise DatasetConversionError(
            f"{path}: the {name} column has {width} entries per frame; {INFO_PATH} declares "
            f"shape ({declared_width},)"
        )
    return values.reshape(len(column), width)


def load_source(root: Path, min_frames: int) -> SourceDataset:
    """Read the actions of every episode at ``root`` and validate them.

    Raises:
        DatasetConversionError: listing every problem found (missing or unnamed action feature,
            NaN/inf actions, non-uniform timestamps, episodes shorter than ``min_frames``).
    """
    root = Path(root)
    info = read_info(root)
    action_names = action_names_of(info)
    fps = float(info["fps"])
    declared_width = int(info["features"]["action"]["shape"][0])
    data_files = sorted(path.relative_to(root) for path in (root / "data").glob("*/*.parquet"))
    if not data_files:
        raise DatasetConversionError(
            f"no data files under {root / 'data'} (expected data/chunk-*/file-*.parquet)"
        )

    episodes: list[SourceEpisode] = []
    problems: list[str] = []
    for relative in data_files:
        table = read_parquet(root / relative, DATA_COLUMNS)
        episode_index = table.column("episode_index").to_numpy()
        frame_index = table.column("frame_index").to_numpy()
        timestamps = table.column("timestamp").to_numpy().astype(np.float64)
        actions = _vector_column(table, "action", root / relative, declared_width)
        states = None
        if STATE_COLUMN in pq.read_schema(root / relative).names:
            state_table = read_parquet(root / relative, (STATE_COLUMN,))
            states = _vector_column(state_table, STATE_COLUMN, root / relative, None)
        starts = np.flatnonzero(np.diff(episode_index, prepend=-1))
        for start, stop in zip(starts, np.append(starts[1:], len(episode_index)), strict=True):
            index = int(episode_index[start])
            problems += _episode_problems(
                index, frame_index[start:stop], timestamps[start:stop], actions[start:stop], fps
            )
            if stop - start < min_frames:
                problems.append(
                    f"episode {index}: {stop - start} frames, the spline fit needs at least {min_frames}"
                )
            episodes.append(
                SourceEpisode(
                    index=index,
                    actions=actions[start:stop],
                    states=None if states is None else states[start:stop],
                )
            )

    indices = [episode.index for episode in episodes]
    if len(set(indices)) != len(indices):
        problems.append(f"episode indices are not unique across data files: {indices}")
    problems += _episode_index_problems(root, set(indices))
    if (root / STATS_PATH).exists():
        read_json(root / STATS_PATH)  # the writer rewrites it
    if problems:
        shown = problems[:MAX_REPORTED_PROBLEMS]
        more = len(problems) - len(shown)
        raise DatasetConversionError(
            f"cannot convert the dataset at {root}:\n  "
            + "\n  ".join(shown)
            + (f"\n  ... and {more} more" if more else "")
        )
    episodes.sort(key=lambda episode: episode.index)
    return SourceDataset(
        root=root, info=info, action_names=action_names, episodes=episodes, data_files=data_files
    )


def _episode_index_problems(root: Path, in_data: set[int]) -> list[str]:
    """The episodes ``meta/episodes`` lists must be the ones ``data/`` holds (the writer rewrites
    both): a problem per direction that differs."""
    listed: set[int] = set()
    for path in sorted((root / EPISODES_DIR).glob("*/*.parquet")):
        listed.update(read_parquet(path, ("episode_index",)).column("episode_index").to_pylist())
    problems = []
    if listed - in_data:
        problems.append(
            f"{EPISODES_DIR} lists episode(s) {sorted(listed - in_data)} that data/ does not hold"
        )
    if in_data - listed:
        problems.append(
            f"data/ holds episode(s) {sorted(in_data - listed)} that {EPISODES_DIR} does not list"
        )
    return problems
