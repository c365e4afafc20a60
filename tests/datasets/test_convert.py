"""lerobot-ff convert on real LeRobot datasets: copy, labels, statistics, provenance, training reads."""

import json

import numpy as np
import pyarrow.parquet as pq
import pytest
import torch
from lerobot.datasets.compute_stats import aggregate_stats, compute_episode_stats
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_ff.cli import main
from lerobot_ff.datasets import read_provenance
from lerobot_ff.trajectory import unwrap_rotvec
from tests.helpers.pose_datasets import (
    FPS,
    build_dataset,
    decode_labels,
    episode_actions,
    episode_labels,
    reference_twist,
    tree_digest,
)

EPISODES = [(120, 0.0), (150, 1.0), (95, 2.0)]  # (frames, phase): 3-5 s at 30 Hz
CHUNK = 10


@pytest.fixture(scope="module")
def converted(tmp_path_factory):
    """(source root, output root, source digest before conversion) of one CLI conversion."""
    base = tmp_path_factory.mktemp("convert")
    source = build_dataset(base / "source", [episode_actions(n, phase) for n, phase in EPISODES])
    digest = tree_digest(source)
    code = main(
        ["convert", "--repo-id", "test/ur_ff_pose", "--root", str(source), "--output-root", str(base / "out")]
    )
    assert code == 0
    return source, base / "out", digest


def test_source_is_untouched(converted):
    source, _, digest = converted
    assert tree_digest(source) == digest


def test_videos_and_observations_are_copied_unchanged(converted):
    source, output, _ = converted
    source_digest, output_digest = tree_digest(source), tree_digest(output)
    videos = [path for path in source_digest if path.startswith("videos/")]
    assert videos and all(output_digest[path] == source_digest[path] for path in videos)
    assert set(output_digest) == set(source_digest) | {"meta/lerobot_ff.json"}
    for path in [p for p in source_digest if p.startswith("data/")]:
        before, after = pq.read_table(source / path), pq.read_table(output / path)
        assert before.schema == after.schema
        assert pq.ParquetFile(output / path).metadata.num_row_groups == len(EPISODES)
        for column in before.column_names:
            if column != "action":
                assert before.column(column).equals(after.column(column)), column
        assert not before.column("action").equals(after.column("action"))


def test_provenance(converted):
    source, output, _ = converted
    provenance = read_provenance(output)
    assert read_provenance(source) is None
    assert provenance["action_space"] == "bspline"
    assert provenance["degree"] == 3 and provenance["lookahead"] == 2
    assert provenance["knot_spacing_s"] == pytest.approx(1 / FPS)
    assert provenance["fit_source"] == "actions" and provenance["smoothing"] == 0.1
    assert provenance["source_repo_id"] == "test/ur_ff_pose"
    assert provenance["source_root"] == str(source.resolve())
    assert sorted(provenance["episodes"]) == ["0", "1", "2"]
    for episode in provenance["episodes"].values():
        assert len(episode["rms"]) == len(episode["max_abs"]) == 7
        assert episode["rms"][6] == 0.0  # the gripper is copied, not fitted


def test_decoded_labels_reproduce_the_source_within_the_reported_rms(converted):
    source, output, _ = converted
    provenance = read_provenance(output)
    sources, labels = episode_labels(source), episode_labels(output)
    for (frames, phase), index in zip(EPISODES, sorted(labels), strict=True):
        report = provenance["episodes"][str(index)]
        pose, twist = decode_labels(labels[index], np.array(report["start_pose"]), FPS)
        target = sources[index][:, :6].copy()
        target[:, 3:] = unwrap_rotvec(target[:, 3:])
        decoded_rms = np.sqrt(np.mean((pose - target) ** 2, axis=0))
        # labels are stored as float32, which moves the decoded curve by well under 1e-6 (m, rad)
        np.testing.assert_allclose(decoded_rms, report["rms"][:6], atol=1e-6)
        assert max(report["rms"][:6]) < 1e-4
        assert np.max(np.abs(pose - target)) <= max(report["max_abs"][:6]) + 1e-6
        # the feedforward the robot gets: the true velocity to 1 mm/s and 2 mrad/s, except in the
        # last frames, where the data ends and the curve comes to rest
        error = np.abs(twist - reference_twist(np.arange(frames) / FPS, phase))[:-3]
        assert np.max(error[:, :3]) < 1e-3 and np.max(error[:, 3:]) < 2e-3
        np.testing.assert_array_equal(labels[index][:, 6], sources[index][:, 6])


def test_training_reads_action_chunks_of_control_points(converted):
    _, output, _ = converted
    dataset = LeRobotDataset(
        "test/ur_ff_pose_bspline", root=output, delta_timestamps={"action": [k / FPS for k in range(CHUNK)]}
    )
    labels = episode_labels(output)
    loader = torch.utils.data.DataLoader(
        dataset, batch_size=16, shuffle=True, generator=torch.Generator().manual_seed(0)
    )
    batch = next(iter(loader))
    assert batch["action"].shape == (16, CHUNK, 7)
    assert batch["observation.images.wrist"].shape == (16, 3, 32, 32)
    for action, pad, episode, frame in zip(
        batch["action"], batch["action_is_pad"], batch["episode_index"], batch["frame_index"], strict=True
    ):
        episode_labels_ = labels[int(episode)]
        stop = min(int(frame) + CHUNK, len(episode_labels_))
        expected = episode_labels_[int(frame) : stop]
        np.testing.assert_array_equal(action[: len(expected)].numpy(), expected.astype(np.float32))
        assert pad.tolist() == [False] * len(expected) + [True] * (CHUNK - len(expected))


def test_action_statistics_are_recomputed_like_lerobot(converted):
    source, output, _ = converted
    labels = episode_labels(output)
    feature = json.loads((output / "meta/info.json").read_text())["features"]["action"]
    episode_stats = [
        compute_episode_stats({"action": labels[i].astype(np.float32)}, {"action": feature})
        for i in sorted(labels)
    ]
    expected = aggregate_stats(episode_stats)["action"]
    stats = json.loads((output / "meta/stats.json").read_text())
    for key, value in expected.items():
        np.testing.assert_allclose(stats["action"][key], value, rtol=1e-6, err_msg=key)
    everything = np.vstack(list(labels.values()))
    np.testing.assert_allclose(stats["action"]["min"], everything.min(axis=0), rtol=1e-6)
    np.testing.assert_allclose(stats["action"]["max"], everything.max(axis=0), rtol=1e-6)
    assert {"q01", "q10", "q50", "q90", "q99"} <= set(stats["action"])

    # per-episode quantiles in meta/episodes lie between the neighbouring order statistics (to a histogram bin)
    episodes = pq.read_table(output / "meta/episodes/chunk-000/file-000.parquet").to_pydict()
    for row, index in enumerate(episodes["episode_index"]):
        ordered = np.sort(labels[index], axis=0)
        bin_width = (ordered[-1] - ordered[0]) / 5000 + 1e-9
        for name, q in (("q01", 0.01), ("q10", 0.10), ("q50", 0.5), ("q90", 0.9), ("q99", 0.99)):
            position = q * (len(ordered) - 1)
            low = ordered[max(int(np.floor(position)) - 1, 0)] - bin_width
            high = ordered[min(int(np.ceil(position)) + 1, len(ordered) - 1)] + bin_width
            value = np.array(episodes[f"stats/action/{name}"][row])
            assert np.all((low <= value) & (value <= high)), (index, name)

    # statistics of every other feature are the source's
    source_stats = json.loads((source / "meta/stats.json").read_text())
    assert {k: v for k, v in stats.items() if k != "action"} == {
        k: v for k, v in source_stats.items() if k != "action"
    }
    assert stats["action"] != source_stats["action"]
    loaded = LeRobotDataset("test/ur_ff_pose_bspline", root=output)
    np.testing.assert_allclose(loaded.meta.stats["action"]["q99"], expected["q99"], rtol=1e-6)


def test_image_features_inside_the_data_files_are_kept_byte_for_byte(make_dataset, tmp_path):
    source = make_dataset("images", [episode_actions(40, 0.0), episode_actions(50, 1.0)], camera="image")
    digest = tree_digest(source)
    main(["convert", "--repo-id", "test/img", "--root", str(source), "--output-root", str(tmp_path / "out")])
    assert tree_digest(source) == digest
    path = "data/chunk-000/file-000.parquet"
    before, after = pq.read_table(source / path), pq.read_table(tmp_path / "out" / path)
    assert before.column("observation.images.wrist").equals(after.column("observation.images.wrist"))
    frame = LeRobotDataset("test/img_bspline", root=tmp_path / "out")[45]
    assert frame["observation.images.wrist"].shape == (3, 32, 32)
    np.testing.assert_array_equal(
        frame["action"].numpy(), episode_labels(tmp_path / "out")[1][5].astype(np.float32)
    )


def test_a_ur_ff_recording_keeps_how_it_was_recorded_beside_its_new_action_space(make_dataset, tmp_path):
    from lerobot_ff.contracts import PROVENANCE_PATH
    from lerobot_ff.datasets.convert import convert_dataset
    from lerobot_ff.datasets.errors import DatasetConversionError
    from lerobot_ff.robots.ur_ff import UrFfConfig
    from lerobot_ff.robots.ur_ff.recording import record_episode, recording_settings

    source = make_dataset("recorded", [episode_actions(60, 0.0)], camera="image")
    settings = recording_settings(UrFfConfig(backend="mujoco", action_fps=FPS))
    record_episode(source, settings, 0)  # as ur_ff does when the dataset saves the episode
    provenance = convert_dataset(repo_id="test/ur_ff_pose", root=source, output_root=tmp_path / "out")
    assert read_provenance(tmp_path / "out") == provenance
    assert provenance["action_space"] == "bspline"  # the recording's "pose" is what it was converted from
    assert provenance["recording"] == {**settings, "episodes": [0]}

    (source / PROVENANCE_PATH).write_text("{not json")
    with pytest.raises(DatasetConversionError, match="lerobot_ff.json is not valid JSON"):
        convert_dataset(repo_id="test/ur_ff_pose", root=source, output_root=tmp_path / "again")
    assert not (tmp_path / "again").exists()
