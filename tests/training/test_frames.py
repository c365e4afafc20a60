"""lerobot_ff.training: LeRobotDataset's frames served from memory are the stock reader's items, and
``python -m lerobot_ff.training`` trains the weights stock lerobot-train trains, bit for bit."""

from __future__ import annotations

import hashlib
import inspect

import pytest
import torch
from lerobot.datasets.dataset_reader import DatasetReader
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_ff import compat
from lerobot_ff.training import FramesInMemory, frames_in_memory
from lerobot_ff.training.frames import GET_ITEM_PARAMETERS, READER_ATTRIBUTES
from tests.helpers.cli import start_cli
from tests.helpers.pose_datasets import FPS, build_dataset, episode_actions
from tests.helpers.tiny_act_cli import TINY_ACT

REPO_ID = "test/ur_ff_pose"
EPISODE_FRAMES = (40, 25, 33)


@pytest.fixture(scope="module")
def state_dataset(tmp_path_factory):
    """Three episodes of different lengths and two tasks, no camera: what the policy study trains on."""
    episodes = [episode_actions(n, phase) for phase, n in enumerate(EPISODE_FRAMES)]
    root = tmp_path_factory.mktemp("frames") / "dataset"
    return build_dataset(
        root, episodes, camera=None, tasks=["insert", "lift", "insert"], environment_state=True
    )


def assert_same_item(stock: dict, served: dict, where: str) -> None:
    assert list(served) == list(stock), where
    for key, value in stock.items():
        if isinstance(value, torch.Tensor):
            assert served[key].dtype == value.dtype and served[key].shape == value.shape, (where, key)
            assert torch.equal(served[key], value), (where, key)
        else:
            assert served[key] == value, (where, key)


@pytest.mark.parametrize("episodes", [None, [0, 2]], ids=["all", "episodes 0 and 2"])
def test_frames_from_memory_are_the_stock_readers_items_on_every_frame(state_dataset, episodes):
    # ACT's action chunk (padded past the end) and a state window padded before the start
    deltas = {"action": [k / FPS for k in range(10)], "observation.state": [-2 / FPS, -1 / FPS, 0.0]}
    dataset = LeRobotDataset(REPO_ID, root=state_dataset, episodes=episodes, delta_timestamps=deltas)
    stock = [dataset[i] for i in range(len(dataset))]
    assert sum(bool(item["action_is_pad"].any()) for item in stock) > 0  # the padding is exercised
    assert sum(bool(item["observation.state_is_pad"].any()) for item in stock) > 0
    assert {item["task"] for item in stock} == ({"insert", "lift"} if episodes is None else {"insert"})
    with frames_in_memory():
        served = [dataset[i] for i in range(len(dataset))]
        frames = dataset._ensure_reader()._lerobot_ff_frames
        dataset._ensure_reader().load_and_activate()  # loaded anew: served from a new conversion
        assert_same_item(stock[-1], dataset[len(dataset) - 1], "after a reload")
        assert dataset._ensure_reader()._lerobot_ff_frames is not frames
    assert len(served) == len(dataset) == (sum(EPISODE_FRAMES) if episodes is None else 40 + 33)
    for i, (expected, item) in enumerate(zip(stock, served, strict=True)):
        assert_same_item(expected, item, f"frame {i}")
    served[0]["action"] += 1.0  # an item is the caller's: the served frames stay as they were
    with frames_in_memory():
        assert_same_item(stock[0], dataset[0], "after the caller changed an item")


def test_a_dataset_with_a_camera_keeps_the_stock_reader(tmp_path):
    root = build_dataset(tmp_path / "camera", [episode_actions(12, 0.0)], camera="image")
    dataset = LeRobotDataset(REPO_ID, root=root, delta_timestamps={"action": [0.0, 1 / FPS]})
    stock = dataset[5]
    with frames_in_memory():
        assert_same_item(stock, dataset[5], "camera frame")
    assert not hasattr(dataset._ensure_reader(), "_lerobot_ff_frames")
    with pytest.raises(ValueError, match="observation.images.wrist"):
        FramesInMemory(dataset._ensure_reader())


def test_the_wrapped_reader_is_pinned_restored_and_refused_on_another_lerobot(state_dataset, monkeypatch):
    stock = DatasetReader.get_item
    assert tuple(inspect.signature(stock).parameters) == GET_ITEM_PARAMETERS
    dataset = LeRobotDataset(REPO_ID, root=state_dataset)
    dataset[0]
    reader = dataset._ensure_reader()
    assert all(hasattr(reader, name) for name in READER_ATTRIBUTES)
    with frames_in_memory():
        assert DatasetReader.get_item is not stock
    assert DatasetReader.get_item is stock
    monkeypatch.setattr(compat, "installed_lerobot_version", lambda: "0.7.0")
    with pytest.raises(compat.UnsupportedLeRobotVersion, match="0.7.0"), frames_in_memory():
        pass
    assert DatasetReader.get_item is stock


@pytest.mark.slow
def test_training_from_memory_ends_with_the_weights_of_stock_lerobot_train(state_dataset, tmp_path):
    arguments = [
        f"--dataset.repo_id={REPO_ID}",
        f"--dataset.root={state_dataset}",
        "--policy.type=act",
        "--policy.push_to_hub=false",
        "--policy.use_vae=false",
        "--steps=30",
        "--save_freq=30",
        "--seed=7",
        "--wandb.enable=false",
        *TINY_ACT,
    ]
    runs = {
        name: start_cli(name, *arguments, f"--output_dir={tmp_path / name}", cwd=tmp_path, threads=1, **kind)
        for name, kind in (("lerobot-train", {}), ("lerobot_ff.training", {"python_module": True}))
    }
    weights, files = {}, {}
    for name, run in runs.items():
        assert "step:30 " in run.output()
        model = tmp_path / name / "checkpoints" / "last" / "pretrained_model"
        weights[name] = hashlib.sha256((model / "model.safetensors").read_bytes()).hexdigest()
        files[name] = sorted(path.name for path in model.iterdir())
    assert files["lerobot_ff.training"] == files["lerobot-train"]  # the same checkpoint, stock-loadable
    assert weights["lerobot_ff.training"] == weights["lerobot-train"]
