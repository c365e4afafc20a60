"""The policy study's observation options (issue 23, "what the policy sees"): the conditioned wrench,
the reference pose and the cube's pose in the hole's frame reach the demonstrations' robot, the
recorded dataset and the rollouts' robot when set, and leave every committed cache key as it was."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from lerobot_ff import contracts
from lerobot_ff.experiments.policy_study.config import PolicyStudyConfig, stage_key

COMMITTED = Path(__file__).resolve().parents[2] / "docs" / "policy_study" / "results.json"
SEEN = {"observe_wrench": True, "observe_reference": True, "sim_environment_frame": "hole"}


def frames(root: Path) -> dict[str, np.ndarray]:
    """A recorded dataset's ``action`` and ``observation.state`` columns, (frames, entries)."""
    import pyarrow.parquet as pq

    tables = [pq.read_table(path) for path in sorted((root / "data").glob("*/*.parquet"))]
    return {
        name: np.concatenate(
            [np.stack(table.column(name).to_numpy(zero_copy_only=False)) for table in tables]
        )
        for name in ("action", "observation.state")
    }


def test_the_committed_study_keeps_its_settings_and_cache_keys():
    """The committed study's settings make the same config, datasets' and checkpoints' keys as when
    it ran (its results name the cache folders): the options are absent where they are defaults."""
    document = json.loads(COMMITTED.read_text())
    settings, run = document["settings"], document["run"]
    config = PolicyStudyConfig(**settings)
    assert config.settings() == settings
    assert config.observation() == {}
    assert Path(run["datasets"]["spline"]).parent.name == stage_key(config.demo_settings())
    for dataset, model in run["policies"].items():
        folder = Path(model).parents[3].name  # <dataset>_<key>/run/checkpoints/last/pretrained_model
        assert folder == f"{dataset}_{stage_key(config.train_settings(dataset))}"


def test_the_options_key_the_datasets_checkpoints_and_results_when_set():
    default, seen = PolicyStudyConfig(), PolicyStudyConfig(**SEEN)
    assert seen.observation() == SEEN
    assert seen.demo_settings()["observation"] == SEEN and seen.settings()["observation"] == SEEN
    assert stage_key(seen.demo_settings()) != stage_key(default.demo_settings())
    assert stage_key(seen.train_settings("spline")) != stage_key(default.train_settings("spline"))
    assert seen.environment_keys() == contracts.HOLE_FRAME_STATE_KEYS
    only_wrench = PolicyStudyConfig(observe_wrench=True)
    assert only_wrench.observation() == {"observe_wrench": True}  # defaults stay out of the key
    with pytest.raises(ValueError, match="sim_environment_frame must be one of base, hole"):
        PolicyStudyConfig(sim_environment_frame="table")


def test_a_short_recording_and_the_rollout_robot_carry_the_new_entries(tmp_path):
    """One demonstration of 1 s through LeRobot's record() with the study's recording config, then
    the study's split of the environment state: observation.state holds the pose, the gripper, the
    wrench and the reference; observation.environment_state the cube in the hole's frame. Recorded
    without the options, the actions and the pose and gripper are the same numbers: the options
    change what is observed, not what the robot does. The rollouts' robot observes the same entries."""
    from lerobot_ff.datasets.environment_state import split_environment_state
    from lerobot_ff.experiments.policy_demos import Demonstration, demonstration_config
    from lerobot_ff.experiments.policy_study.rollout import RolloutJob, study_robot
    from lerobot_ff.experiments.recording import record_exactly

    config = PolicyStudyConfig(**SEEN)
    recording = demonstration_config(
        tmp_path / "raw", "local/raw", "position", Demonstration(seed=3, duration_s=1.0),
        config.rate_hz, config.stiffness_n_per_m, config.mass_kg, False, None, config.observation(),
    )  # fmt: skip
    dataset = record_exactly(recording, log=tmp_path / "record.log")
    assert dataset.meta.total_frames == 15
    split = split_environment_state(tmp_path / "raw", tmp_path / "split", config.environment_keys())
    features = json.loads((split / "meta" / "info.json").read_text())["features"]
    state = [*contracts.POSE_KEYS, contracts.GRIPPER_KEY, *contracts.WRENCH_KEYS, *contracts.REFERENCE_KEYS]
    assert features["observation.state"]["names"] == state
    assert features[contracts.ENVIRONMENT_STATE_FEATURE]["names"] == list(contracts.HOLE_FRAME_STATE_KEYS)

    # the same demonstration recorded with today's observation: the same actions and robot state
    plain = demonstration_config(
        tmp_path / "plain", "local/plain", "position", Demonstration(seed=3, duration_s=1.0),
        config.rate_hz, config.stiffness_n_per_m, config.mass_kg, False,
    )  # fmt: skip
    record_exactly(plain, log=tmp_path / "record_plain.log")
    seen_frames, plain_frames = (frames(tmp_path / name) for name in ("raw", "plain"))
    np.testing.assert_array_equal(seen_frames["action"], plain_frames["action"])
    np.testing.assert_array_equal(
        seen_frames["observation.state"][:, :7], plain_frames["observation.state"][:, :7]
    )
    assert plain_frames["observation.state"].shape[1] == 7 + len(
        contracts.ENVIRONMENT_STATE_KEYS
    )  # cube.x .. cube.rz

    job = RolloutJob(
        row="position", model="", dataset_root=str(split), seeds=(3,), rate_hz=config.rate_hz,
        stiffness_n_per_m=config.stiffness_n_per_m, mass_kg=config.mass_kg, timeout_s=1.0,
        torch_threads=1, observation=config.observation(),
    )  # fmt: skip
    robot = study_robot(job, 3)
    assert list(robot.observation_features) == [*state, *contracts.HOLE_FRAME_STATE_KEYS]
