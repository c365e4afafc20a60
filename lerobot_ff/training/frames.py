"""LeRobotDataset's frames served from memory: the same items as LeRobot's reader, without its
per-sample Arrow queries.

LeRobot 0.6.1's ``DatasetReader.get_item`` makes, for every sample, three Arrow queries and, for
each delta-timestamp key (ACT's action chunk), builds a ``datasets.Column`` (a deep copy of the
dataset's features) and converts the chunk's rows of every column to torch to keep one: 2.2 CPU ms
of the 3.6 a training sample costs on a state-only dataset here (docs/EXPERIMENTS.md, *Profiling a
training step*). :class:`FramesInMemory` converts the whole table once with LeRobot's own transform
and then indexes tensors; :func:`frames_in_memory` swaps it in for the stock method while a
training runs. The items are equal key for key, value for value and dtype for dtype (tested against
the stock reader on every frame), so a training draws the same batches and ends with the same
weights bit for bit.

Only datasets without cameras are served from memory (a camera frame is decoded from video or
image files per sample, which this does not replace); any other dataset, and a reader with image
transforms, keeps the stock method, and so do DataLoader workers started by spawn
(``--num_workers`` > 0: a fresh interpreter without the swap; the study trains with 0).
"""

from __future__ import annotations

import contextlib
import inspect
from collections.abc import Iterator

import torch

from lerobot_ff.compat import require_supported_lerobot

# DatasetReader.get_item(self, idx) and the reader's state it reads, as LeRobot 0.6.1 has them;
# tests/training/test_frames.py pins them.
GET_ITEM_PARAMETERS = ("self", "idx")
READER_ATTRIBUTES = ("hf_dataset", "delta_indices", "_absolute_to_relative_idx", "_meta", "_image_transforms")


class FramesInMemory:
    """The frames of one loaded ``DatasetReader`` as tensors, served as ``get_item`` serves them."""

    def __init__(self, reader):
        meta = reader._meta
        if meta.camera_keys or meta.video_keys or meta.depth_keys:
            raise ValueError(
                f"{meta.repo_id} has cameras ({meta.camera_keys}): its frames are not served from memory"
            )
        columns = reader.hf_dataset[:]  # the stock transform (hf_transform_to_torch), every row at once
        self.source = reader.hf_dataset
        self.columns: dict[str, torch.Tensor | list] = {}
        for key, values in columns.items():
            tensors = all(isinstance(value, torch.Tensor) for value in values)
            self.columns[key] = torch.stack(values) if tensors and values else list(values)
        self.delta_indices = (
            None
            if reader.delta_indices is None
            else {key: torch.tensor(deltas, dtype=torch.long) for key, deltas in reader.delta_indices.items()}
        )
        self.relative_index = None
        if reader._absolute_to_relative_idx is not None:
            mapping = reader._absolute_to_relative_idx
            self.relative_index = torch.full((max(mapping) + 1,), -1, dtype=torch.long)
            self.relative_index[list(mapping)] = torch.tensor(list(mapping.values()), dtype=torch.long)
        self.episode_bounds: dict[int, tuple[int, int]] = {}
        for episode in self.columns["episode_index"].unique().tolist():
            row = meta.episodes[episode]
            self.episode_bounds[episode] = (row["dataset_from_index"], row["dataset_to_index"])
        self.task_names = list(meta.tasks.index)

    def get_item(self, idx: int) -> dict:
        """Frame ``idx`` (relative, as ``DatasetReader.get_item`` takes it): its row, the delta keys'
        windows and their ``<key>_is_pad`` masks, its task string."""
        item = {
            key: column[idx].clone() if isinstance(column, torch.Tensor) else column[idx]
            for key, column in self.columns.items()
        }
        if self.delta_indices is not None:
            start, end = self.episode_bounds[int(item["episode_index"])]
            wanted = {key: int(item["index"]) + deltas for key, deltas in self.delta_indices.items()}
            item |= {f"{key}_is_pad": (frames < start) | (frames >= end) for key, frames in wanted.items()}
            for key, frames in wanted.items():
                rows = frames.clamp(start, end - 1)
                if self.relative_index is not None:
                    rows = self.relative_index[rows]
                item[key] = self.columns[key][rows]
        item["task"] = self.task_names[int(item["task_index"])]
        return item


def _served_from_memory(stock):
    def get_item(self, idx):
        if self._image_transforms is not None or self._meta.camera_keys:
            return stock(self, idx)
        frames = getattr(self, "_lerobot_ff_frames", None)
        if frames is None or frames.source is not self.hf_dataset:  # loaded anew: convert again
            frames = self._lerobot_ff_frames = FramesInMemory(self)
        return frames.get_item(idx)

    return get_item


@contextlib.contextmanager
def frames_in_memory() -> Iterator[None]:
    """While inside, every ``LeRobotDataset`` without cameras serves its frames from memory."""
    require_supported_lerobot("lerobot_ff.training (LeRobot's dataset frames served from memory)")
    from lerobot.datasets.dataset_reader import DatasetReader

    stock = DatasetReader.get_item
    if tuple(inspect.signature(stock).parameters) != GET_ITEM_PARAMETERS:
        raise RuntimeError(
            f"DatasetReader.get_item{inspect.signature(stock)} is not the one lerobot_ff replaces"
        )
    DatasetReader.get_item = _served_from_memory(stock)
    try:
        yield
    finally:
        DatasetReader.get_item = stock
