"""split_environment_state: the cube's pose out of observation.state into observation.environment_state."""

from __future__ import annotations

import json

import numpy as np
import pytest
from lerobot.datasets import LeRobotDataset

from lerobot_ff.contracts import (
    ACTION_KEYS,
    ENVIRONMENT_STATE_FEATURE,
    ENVIRONMENT_STATE_KEYS,
    telemetry_path,
)
from lerobot_ff.control.telemetry import save_rows
from lerobot_ff.datasets.environment_state import split_environment_state
from lerobot_ff.datasets.telemetry import episode_mismatch, load_reference_log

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


def test_the_telemetry_logs_frame_states_are_split_too_so_a_log_still_matches_its_episode(recorded, tmp_path):
    """The converter takes a log for its episode only if its frames' actions and observation.state
    are the episode's bit for bit: after the split the logged 13-entry states must be the 7 kept."""
    root, states = recorded
    per_episode = states.reshape(2, 12, 13)
    for index, episode in enumerate(per_episode):
        save_rows(
            telemetry_path(root, index),
            {
                "t": np.arange(3) * 0.002,
                "x_d": np.zeros((3, 6)),
                "frame_t": np.arange(12) / 15,
                "frame_action": episode[:, :7],
                "frame_state": episode,
            },
        )
    out = split_environment_state(root, tmp_path / "out")
    dataset = LeRobotDataset("test/env_state", root=out)
    for index in range(len(per_episode)):
        log = load_reference_log(telemetry_path(out, index))
        assert log.frame_state.shape == (12, 7)
        frames = [dataset[index * 12 + k] for k in range(12)]
        stored_actions = np.stack([f["action"].numpy() for f in frames])
        stored_states = np.stack([f["observation.state"].numpy() for f in frames])
        assert episode_mismatch(log, stored_actions, stored_states, 15, list(range(6))) is None
        with np.load(telemetry_path(root, index)) as source:  # the source's logs are untouched
            assert source["frame_state"].shape == (12, 13)
