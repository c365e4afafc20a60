"""split_environment_state: the cube's pose out of observation.state into observation.environment_state."""

from __future__ import annotations

import json

import numpy as np
import pytest
from lerobot.datasets import LeRobotDataset

from lerobot_ff.contracts import ACTION_KEYS, ENVIRONMENT_STATE_FEATURE, ENVIRONMENT_STATE_KEYS
from lerobot_ff.datasets.environment_state import split_environment_state

STATE_NAMES = [*ACTION_KEYS, *ENVIRONMENT_STATE_KEYS]  # what record() stores for sim_environment_state


@pytest.fixture
def recorded(tmp_path):
    """Two episodes whose observation.state holds the robot's 7 entries and the cube's 6."""
    features = {
        "action": {"dtype": "float32", "shape": (7,), "names": list(ACTION_KEYS)},
        "observation.state": {"dtype": "float32", "shape": (13,), "names": STATE_NAMES},
    }
    dataset = LeRobotDataset.create("test/env_state", fps=15, features=features, root=tmp_path / "src")
    rng = np.random.default_rng(1)
    states = rng.normal(size=(2, 12, 13)).astype(np.float32)
    for episode in states:
        for state in episode:
            dataset.add_frame({"action": state[:7], "observation.state": state, "task": "insert"})
        dataset.save_episode()
    dataset.finalize()
    return tmp_path / "src", states.reshape(-1, 13)


def test_the_cubes_entries_move_into_the_environment_state_with_their_statistics(recorded, tmp_path):
    root, states = recorded
    out = split_environment_state(root, tmp_path / "out")
    dataset = LeRobotDataset("test/env_state", root=out)
    assert dataset.features["observation.state"]["names"] == list(ACTION_KEYS)
    assert dataset.features[ENVIRONMENT_STATE_FEATURE]["names"] == list(ENVIRONMENT_STATE_KEYS)
    frame = dataset[13]
    np.testing.assert_allclose(frame["observation.state"].numpy(), states[13, :7])
    np.testing.assert_allclose(frame[ENVIRONMENT_STATE_FEATURE].numpy(), states[13, 7:])
    stats = json.loads((out / "meta" / "stats.json").read_text())
    np.testing.assert_allclose(
        stats[ENVIRONMENT_STATE_FEATURE]["mean"], states[:, 7:].mean(axis=0), rtol=1e-5
    )
    np.testing.assert_allclose(stats["observation.state"]["max"], states[:, :7].max(axis=0), rtol=1e-6)


def test_a_state_without_the_cube_or_already_split_is_refused(recorded, tmp_path):
    root, _ = recorded
    with pytest.raises(ValueError, match="no entries"):
        split_environment_state(root, tmp_path / "a", keys=["cube.x", "nope"])
    out = split_environment_state(root, tmp_path / "b")
    with pytest.raises(ValueError, match="already has"):
        split_environment_state(out, tmp_path / "c")
