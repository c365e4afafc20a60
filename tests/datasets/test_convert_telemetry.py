"""lerobot-ff convert fits on the 500 Hz reference log when the dataset carries one."""

import numpy as np

from lerobot_ff.contracts import telemetry_path
from lerobot_ff.datasets import read_provenance
from lerobot_ff.datasets.convert import convert_dataset
from lerobot_ff.trajectory import SplineReference, unwrap_rotvec
from tests.helpers.pose_datasets import (
    FPS,
    decode_labels,
    episode_actions,
    episode_labels,
    reference_pose,
    tree_digest,
    write_reference_log,
)

FRAMES = 120
PHASE = 0.5
ACTION_NOISE_M = 0.002


def sample_like_the_controller(labels: np.ndarray, start_pose: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Poses a 500 Hz controller tracks: one label pushed per frame, the spline sampled at every t."""
    reference = SplineReference(1 / FPS)
    reference.reset(start_pose, 0.0)
    poses, frame = [], -1
    for time in t:
        while frame + 1 < len(labels) and (frame + 1) / FPS <= time + 1e-12:
            frame += 1
            reference.update(frame / FPS, labels[frame, :6])
        poses.append(reference.sample(time)[0])
    return np.array(poses)


def test_fit_uses_the_reference_log_and_says_so(make_dataset, tmp_path):
    rng = np.random.default_rng(3)
    noisy = episode_actions(FRAMES, PHASE)
    noisy[:, :3] += rng.normal(0, ACTION_NOISE_M, (FRAMES, 3))  # what was recorded at 30 Hz
    root = make_dataset("source", [noisy, episode_actions(100, 1.5)])
    t, x_d = write_reference_log(root, 0, FRAMES, PHASE, frame_action=noisy)
    digest = tree_digest(root)

    convert_dataset("test/ur_ff_pose", root, tmp_path / "out")
    assert tree_digest(root) == digest
    provenance = read_provenance(tmp_path / "out")
    assert provenance["fit_source"] == "mixed"
    first, second = provenance["episodes"]["0"], provenance["episodes"]["1"]
    assert first["fit_source"] == "telemetry" and second["fit_source"] == "actions"
    assert first["smoothing"] < 1e-3 and second["smoothing"] == 0.1
    # the log is copied with the dataset
    assert (tmp_path / "out" / telemetry_path(root, 0).relative_to(root)).read_bytes() == telemetry_path(
        root, 0
    ).read_bytes()

    labels = episode_labels(tmp_path / "out")[0]
    start_pose = np.array(first["start_pose"])
    inside = (t >= 0) & (t <= (FRAMES - 1) / FPS)
    target = x_d[inside].copy()
    target[:, 3:] = unwrap_rotvec(target[:, 3:])
    tracked = sample_like_the_controller(labels, start_pose, t[inside])
    tracked_rms = np.sqrt(np.mean((tracked - target) ** 2, axis=0))
    # the controller-rate reference is reproduced within the reported RMS (plus float32 storage)
    np.testing.assert_allclose(tracked_rms, first["rms"][:6], atol=1e-6)
    assert max(first["rms"][:6]) < 1e-5

    # ... and the fit ignored the noisy frame-rate actions: far closer to x_d than to them
    pose, _ = decode_labels(labels, start_pose, FPS)
    recorded = noisy[:, :3]
    assert np.sqrt(np.mean((pose[:, :3] - recorded) ** 2)) > 0.5 * ACTION_NOISE_M
    clean = reference_pose(np.arange(FRAMES) / FPS, PHASE)[:, :3]
    assert np.max(np.abs(pose[:, :3] - clean)) < 1e-5
