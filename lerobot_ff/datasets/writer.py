"""Write the converted dataset: copy the source, rewrite only the action column and its statistics.

Videos, images, observations, tasks and telemetry are copied byte for byte (no re-encoding). The
output is assembled in a staging folder beside ``output_root`` and moved into place at the end,
so a failure leaves neither a half-written output nor a changed source.
"""

from __future__ import annotations

import json
import shutil
import uuid
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from lerobot.datasets.compute_stats import aggregate_stats, compute_episode_stats
from lerobot.datasets.io_utils import write_table_one_row_group_per_episode
from lerobot.datasets.utils import serialize_dict
from tqdm import tqdm

from lerobot_ff.contracts import PROVENANCE_PATH
from lerobot_ff.datasets.source import EPISODES_DIR, STATS_PATH, SourceDataset


def episode_action_stats(labels: np.ndarray, feature: dict) -> dict[str, np.ndarray]:
    """LeRobot 0.6.1's per-episode statistics (min, max, mean, std, count, q01 ... q99) of ``labels``."""
    stored = labels.astype(feature["dtype"])
    return compute_episode_stats({"action": stored}, {"action": feature})["action"]


def aggregate_action_stats(episode_stats: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Dataset statistics from per-episode ones, as LeRobot 0.6.1 aggregates them (count-weighted)."""
    return aggregate_stats([{"action": stats} for stats in episode_stats])["action"]


def _action_column(table: pa.Table, labels: Mapping[int, np.ndarray]) -> pa.Array:
    episode_index = table.column("episode_index").to_numpy()
    starts = np.flatnonzero(np.diff(episode_index, prepend=-1))
    rows = np.concatenate([labels[int(episode_index[start])] for start in starts])
    action_type = table.schema.field("action").type
    values = pa.array(
        rows.astype(action_type.value_type.to_pandas_dtype()).reshape(-1), action_type.value_type
    )
    if pa.types.is_fixed_size_list(action_type):  # as record() writes it
        return pa.FixedSizeListArray.from_arrays(values, rows.shape[1])
    offsets = pa.array(np.arange(0, rows.size + 1, rows.shape[1]), pa.int32())  # aggregate_datasets' lists
    return pa.ListArray.from_arrays(offsets, values, type=action_type)


def _rewrite_data_file(source: Path, target: Path, labels: Mapping[int, np.ndarray]) -> None:
    table = pq.read_table(source)
    column = table.schema.get_field_index("action")
    table = table.set_column(column, table.schema.field("action"), _action_column(table, labels))
    write_table_one_row_group_per_episode(table, target)


def _rewrite_episode_stats(path: Path, stats: Mapping[int, dict[str, np.ndarray]]) -> None:
    table = pq.read_table(path)
    episode_index = table.column("episode_index").to_pylist()
    for key in next(iter(stats.values())):
        name = f"stats/action/{key}"
        rows = [stats[index][key].tolist() for index in episode_index]
        if name in table.column_names:
            column = table.schema.get_field_index(name)
            table = table.set_column(
                column, table.schema.field(name), pa.array(rows, table.schema.field(name).type)
            )
        else:
            table = table.append_column(name, pa.array(rows))
    pq.write_table(table, path)


def _write_json(data: dict, path: Path) -> None:
    path.write_text(json.dumps(data, indent=4, ensure_ascii=False))


def _move_into_place(staging: Path, output_root: Path) -> None:
    if not output_root.exists():
        staging.rename(output_root)
        return
    retired = output_root.with_name(f".{output_root.name}.replaced-{uuid.uuid4().hex[:8]}")
    output_root.rename(retired)
    staging.rename(output_root)
    shutil.rmtree(retired)


def write_converted(
    source: SourceDataset, output_root: Path, labels: Mapping[int, np.ndarray], provenance: dict
) -> None:
    """Write ``source`` with its actions replaced by ``labels`` (episode index -> ``(N, D)``) to ``output_root``.

    Recomputes the action statistics (``meta/stats.json`` and the per-episode ``stats/action/*``
    columns of ``meta/episodes``) and stores ``provenance`` in ``meta/lerobot_ff.json``
    (a sidecar: LeRobot drops unknown ``info.json`` keys whenever it rewrites that file). An existing ``output_root`` is replaced only once the new one is complete.
    """
    output_root = Path(output_root)
    output_root.parent.mkdir(parents=True, exist_ok=True)
    staging = output_root.with_name(f".{output_root.name}.partial-{uuid.uuid4().hex[:8]}")
    feature = source.info["features"]["action"]
    try:
        shutil.copytree(source.root, staging)
        for relative in tqdm(source.data_files, desc="Writing spline actions", unit="file"):
            _rewrite_data_file(source.root / relative, staging / relative, labels)

        episode_stats = {index: episode_action_stats(values, feature) for index, values in labels.items()}
        for path in sorted((staging / EPISODES_DIR).glob("*/*.parquet")):
            _rewrite_episode_stats(path, episode_stats)
        stats_path = staging / STATS_PATH
        stats = json.loads(stats_path.read_text()) if stats_path.exists() else {}
        stats["action"] = serialize_dict(aggregate_action_stats(list(episode_stats.values())))
        _write_json(stats, stats_path)

        _write_json(provenance, staging / PROVENANCE_PATH)
        _move_into_place(staging, output_root)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
