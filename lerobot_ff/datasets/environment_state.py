"""Split the simulation's environment state out of ``observation.state`` of a recorded dataset.

``lerobot-record`` stores every scalar of a robot's observation in ``observation.state``; a
``ur_ff`` with ``sim_environment_state`` thus records the cube's pose (``contracts.
ENVIRONMENT_STATE_KEYS``) beside the robot's own state. State-based policies (ACT, diffusion) take
such privileged state as ``observation.environment_state``: :func:`split_environment_state`
writes a copy of the dataset where ``observation.state`` keeps the robot's entries and
``observation.environment_state`` holds the named ones. Per-dimension statistics (min, max, mean,
std, quantiles) are per entry, so both features' statistics are the source's, sliced: nothing is
recomputed. The telemetry logs' frame identity (``frame_state``: each frame's ``observation.state``
as recorded) is split the same way, so a log still matches its episode (the converter compares
them bit for bit); tasks and everything else are copied byte for byte.
"""

from __future__ import annotations

import json
import shutil
import uuid
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from lerobot_ff.contracts import ENVIRONMENT_STATE_FEATURE, ENVIRONMENT_STATE_KEYS, TELEMETRY_DIR
from lerobot_ff.datasets.source import EPISODES_DIR, INFO_PATH, STATS_PATH
from lerobot_ff.datasets.writer import _move_into_place

STATE_FEATURE = "observation.state"


def _split_indices(names: list[str], keys: Sequence[str]) -> tuple[list[int], list[int]]:
    missing = [key for key in keys if key not in names]
    if missing:
        raise ValueError(f"{STATE_FEATURE} has no entries {missing} (its names: {names})")
    moved = [names.index(key) for key in keys]
    kept = [i for i in range(len(names)) if i not in moved]
    if not kept:
        raise ValueError(f"{STATE_FEATURE} would be empty: every entry is environment state")
    return kept, moved


def _columns(column: pa.ChunkedArray, indices: list[int]) -> pa.Array:
    rows = np.stack(column.to_numpy(zero_copy_only=False)) if len(column) else np.zeros((0, 1))
    values = rows[:, indices].astype(np.float32)
    return pa.FixedSizeListArray.from_arrays(pa.array(values.reshape(-1), pa.float32()), len(indices))


def _split_logged_states(folder: Path, width: int, kept: list[int]) -> None:
    """Keep the ``kept`` entries of every telemetry log's ``frame_state`` (F, ``width``) in ``folder``."""
    for path in sorted(folder.glob("*.npz")):
        with np.load(path, allow_pickle=False) as data:
            rows = {name: data[name] for name in data.files}
        states = rows.get("frame_state")
        if states is None:
            continue
        if states.ndim != 2 or states.shape[1] != width:
            raise ValueError(
                f"{path}: frame_state has shape {states.shape}, the dataset's {STATE_FEATURE} has {width} entries"
            )
        rows["frame_state"] = states[:, kept]
        with path.open("wb") as f:  # the staging copy's file, written as the control loop writes logs
            np.savez(f, **rows)


def split_environment_state(
    root: str | Path, output_root: str | Path, keys: Sequence[str] = ENVIRONMENT_STATE_KEYS
) -> Path:
    """Copy the dataset at ``root`` to ``output_root`` with the entries ``keys`` of
    ``observation.state`` moved into ``observation.environment_state`` (in that order). An existing
    ``output_root`` is replaced once the new copy is complete. ValueError when the state lacks
    one of ``keys``, would be left empty, or the dataset already has an environment state."""
    from datasets import Features
    from lerobot.datasets.feature_utils import get_hf_features_from_features
    from lerobot.datasets.io_utils import write_table_one_row_group_per_episode

    root, output_root = Path(root), Path(output_root)
    info = json.loads((root / INFO_PATH).read_text())
    features = info["features"]
    if ENVIRONMENT_STATE_FEATURE in features:
        raise ValueError(f"{root} already has {ENVIRONMENT_STATE_FEATURE}")
    state = features[STATE_FEATURE]
    kept, moved = _split_indices(list(state["names"]), list(keys))
    features[STATE_FEATURE] = {**state, "shape": [len(kept)], "names": [state["names"][i] for i in kept]}
    features[ENVIRONMENT_STATE_FEATURE] = {"dtype": "float32", "shape": [len(moved)], "names": list(keys)}
    metadata = Features(get_hf_features_from_features(features)).arrow_schema.metadata  # HF datasets' copy

    output_root.parent.mkdir(parents=True, exist_ok=True)
    staging = output_root.with_name(f".{output_root.name}.partial-{uuid.uuid4().hex[:8]}")
    try:
        shutil.copytree(root, staging)
        for path in sorted((staging / "data").glob("*/*.parquet")):
            table = pq.read_table(path)
            column = table.column(STATE_FEATURE)
            table = table.set_column(
                table.schema.get_field_index(STATE_FEATURE), STATE_FEATURE, _columns(column, kept)
            )
            table = table.append_column(ENVIRONMENT_STATE_FEATURE, _columns(column, moved))
            write_table_one_row_group_per_episode(table.replace_schema_metadata(metadata), path)
        for path in sorted((staging / EPISODES_DIR).glob("*/*.parquet")):
            table = pq.read_table(path)
            for name in [n for n in table.column_names if n.startswith(f"stats/{STATE_FEATURE}/")]:
                statistic = name.rsplit("/", 1)[1]
                rows = table.column(name).to_pylist()
                pick = (
                    (lambda row, idx: row)
                    if statistic == "count"
                    else (lambda row, idx: [row[i] for i in idx])
                )
                table = table.set_column(
                    table.schema.get_field_index(name), name, pa.array([pick(r, kept) for r in rows])
                )
                table = table.append_column(
                    f"stats/{ENVIRONMENT_STATE_FEATURE}/{statistic}", pa.array([pick(r, moved) for r in rows])
                )
            pq.write_table(table, path)
        _split_logged_states(staging / TELEMETRY_DIR, len(state["names"]), kept)
        stats_path = staging / STATS_PATH
        stats = json.loads(stats_path.read_text())
        source = stats.pop(STATE_FEATURE)
        for name, indices in ((STATE_FEATURE, kept), (ENVIRONMENT_STATE_FEATURE, moved)):
            stats[name] = {
                key: value if key == "count" else [value[i] for i in indices] for key, value in source.items()
            }
        stats_path.write_text(json.dumps(stats, indent=4))
        (staging / INFO_PATH).write_text(json.dumps(info, indent=4))
        _move_into_place(staging, output_root)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return output_root
