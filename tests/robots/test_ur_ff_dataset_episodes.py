"""Telemetry episodes delimited by the dataset itself: a real ``LeRobotDataset`` fed as
lerobot-record feeds it (observation, action, ``add_frame``; a reset period without a dataset; then
``save_episode`` or, to re-record, ``clear_episode_buffer``) by a lock-step ``ur_ff`` on MuJoCo."""

import logging

import numpy as np
import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.utils.feature_utils import build_dataset_frame, hw_to_dataset_features

from lerobot_ff.contracts import POSE_KEYS, telemetry_path
from lerobot_ff.datasets import read_provenance
from lerobot_ff.robots.ur_ff import UrFf, dataset_hooks
from lerobot_ff.robots.ur_ff.recording import recording_settings
from tests.helpers.robots import pose_of, sim_robot

pytest.importorskip("mujoco")

FPS = 30
CONTROL_RATE_HZ = 500.0
DT = 1 / CONTROL_RATE_HZ
FRAMES = 12  # per episode
RESET_FRAMES = 8
RESET_RISE_M = 0.001  # per reset frame
TASK = "insert the cube"


def recording_robot(tmp_path, **overrides) -> UrFf:
    settings = {"action_fps": FPS, "sim_cameras": {}, **overrides}
    return sim_robot(calibration_dir=tmp_path / "calibration", **settings)


def create_dataset(robot: UrFf, root, streaming_encoding: bool = False) -> LeRobotDataset:
    """A dataset with ur_ff's features, as lerobot-record creates it."""
    features = {
        **hw_to_dataset_features(robot.action_features, "action"),
        **hw_to_dataset_features(robot.observation_features, "observation"),
    }
    return LeRobotDataset.create(
        "test/ur_ff_episodes",
        fps=FPS,
        features=features,
        root=root,
        robot_type=robot.name,
        streaming_encoding=streaming_encoding,
    )


class Recorder:
    """lerobot-record's loops on one robot; the pose target moves on from where the last loop left it."""

    def __init__(self, robot: UrFf):
        self.robot = robot
        self.target = pose_of(robot.get_observation())

    def loop(self, frames: int, step_m, dataset=None) -> list[float]:
        """record_loop: each frame observes, moves the target by ``step_m`` (3,) m, acts and (with a
        dataset) adds the frame. Returns the driver time (s) of each frame's observation."""
        times = []
        for _ in range(frames):
            t, action = self.frame(step_m, dataset)
            self.robot.send_action(action)
            times.append(t)
        return times

    def frame(self, step_m, dataset=None) -> tuple[float, dict]:
        """One frame up to its action (not sent: a lock-step robot runs the frame's period when it
        is); the frame is added to ``dataset``. Returns the observation's driver time (s) and the action."""
        t = self.robot.now()
        observation = self.robot.get_observation()
        self.target[:3] += step_m
        action = {**dict(zip(POSE_KEYS, self.target.tolist(), strict=True)), "gripper.pos": 0.0}
        if dataset is not None:
            frame = {
                **build_dataset_frame(dataset.features, observation, prefix="observation"),
                **build_dataset_frame(dataset.features, action, prefix="action"),
                "task": TASK,
            }
            dataset.add_frame(frame)
        return t, action

    def episode(self, dataset, step_m, reset_frames=RESET_FRAMES, rerecord=False) -> list[float]:
        """One episode moving the target by ``step_m`` per frame, the reset period (the target rises
        1 mm per frame, no dataset), then save_episode (or clear_episode_buffer to re-record)."""
        times = self.loop(FRAMES, np.asarray(step_m, float), dataset)
        self.loop(reset_frames, np.array([0.0, 0.0, RESET_RISE_M]))
        if rerecord:
            dataset.clear_episode_buffer()
        else:
            dataset.save_episode()
        return times


def load_log(path) -> dict[str, np.ndarray]:
    with np.load(path) as log:
        return {key: log[key] for key in log.files}


def assert_covers_exactly(log, times: list[float]) -> None:
    """The log holds every tick from the first frame's observation to one frame period after the
    last one's, and nothing of the reset period that followed."""
    span = times[-1] - times[0] + 1 / FPS  # s
    t = log["t"]
    assert t[0] == pytest.approx(0.0, abs=1e-9)
    assert np.allclose(np.diff(t), DT)
    assert span - DT - 1e-9 <= t[-1] < span
    assert len(t) == pytest.approx(span * CONTROL_RATE_HZ, abs=1)


def test_one_log_per_episode_covering_its_frames_not_the_reset(tmp_path):
    robot = recording_robot(tmp_path)
    robot.connect()
    try:
        dataset = create_dataset(robot, tmp_path / "dataset")
        recorder = Recorder(robot)
        steps = np.array([[0.001, 0.0, 0.0], [0.0, 0.001, 0.0], [-0.001, 0.0, 0.0]])  # m per frame
        times = [recorder.episode(dataset, step) for step in steps]
        dataset.finalize()
    finally:
        robot.disconnect()
    folder = tmp_path / "dataset" / "meta" / "ff_telemetry"
    assert sorted(path.name for path in folder.iterdir()) == [f"episode_{i:06d}.npz" for i in range(3)]
    # Beside the data: how the robot recorded it, for the policies trained on it (the policy guard).
    provenance = read_provenance(tmp_path / "dataset")
    assert provenance == {
        "action_space": "pose",
        "recording": {**recording_settings(robot.config), "episodes": [0, 1, 2]},
    }
    assert provenance["recording"]["velocity_feedforward"] is True
    assert provenance["recording"]["action_fps"] == FPS
    for index, (step, frame_times) in enumerate(zip(steps, times, strict=True)):
        log = load_log(telemetry_path(tmp_path / "dataset", index))
        assert {"t", "x_d", "xd_d", "xdd_d", "x", "xd", "wrench", "command", "limit_flags"} <= set(log)
        assert_covers_exactly(log, frame_times)
        # The episode's own motion is in its log (with its velocity feedforward, 30 mm/s) ...
        direction = step / np.linalg.norm(step)
        moved = (log["x_d"][-1, :3] - log["x_d"][0, :3]) @ direction
        assert moved == pytest.approx((FRAMES - 1) * 0.001, abs=0.0015)
        assert np.median(log["xd_d"][:, :3] @ direction) == pytest.approx(0.001 * FPS, rel=0.05)
        # ... and nothing of the reset that followed it (the target rose 8 mm in z).
        assert np.ptp(log["x_d"][:, 2]) < 3e-4


def test_re_recorded_episode_keeps_the_numbering(tmp_path):
    robot = recording_robot(tmp_path)
    robot.connect()
    try:
        dataset = create_dataset(robot, tmp_path / "dataset")
        recorder = Recorder(robot)
        recorder.episode(dataset, [0.001, 0.0, 0.0])
        recorder.episode(dataset, [0.0, 0.001, 0.0], rerecord=True)  # the failed attempt
        retake = recorder.episode(dataset, [0.0, -0.001, 0.0])
        last = recorder.episode(dataset, [-0.001, 0.0, 0.0], reset_frames=0)
        dataset.finalize()
    finally:
        robot.disconnect()
    assert dataset.meta.total_episodes == 3
    assert read_provenance(tmp_path / "dataset")["recording"]["episodes"] == [0, 1, 2]  # the retake once
    folder = tmp_path / "dataset" / "meta" / "ff_telemetry"
    assert sorted(path.name for path in folder.iterdir()) == [f"episode_{i:06d}.npz" for i in range(3)]
    second, third = load_log(folder / "episode_000001.npz"), load_log(folder / "episode_000002.npz")
    assert_covers_exactly(second, retake)
    assert second["x_d"][-1, 1] - second["x_d"][0, 1] < -0.008  # the retake (-y), not the attempt (+y)
    assert_covers_exactly(third, last)
    assert third["x_d"][-1, 0] - third["x_d"][0, 0] < -0.008


@pytest.mark.parametrize("cameras", [{}, {"front": (32, 24)}], ids=["no_cameras", "streamed_camera"])
def test_back_to_back_episodes_with_streaming_encoding(tmp_path, cameras):
    """No reset period and nothing slow in save_episode: episodes follow each other without a pause."""
    robot = recording_robot(tmp_path, sim_cameras=cameras)
    robot.connect()
    try:
        dataset = create_dataset(robot, tmp_path / "dataset", streaming_encoding=True)
        recorder = Recorder(robot)
        times = [recorder.episode(dataset, [0.001, 0.0, 0.0], reset_frames=0) for _ in range(2)]
        dataset.finalize()
    finally:
        robot.disconnect()
    assert dataset.meta.total_episodes == 2
    assert dataset.meta.video_keys == [f"observation.images.{name}" for name in cameras]
    folder = tmp_path / "dataset" / "meta" / "ff_telemetry"
    assert sorted(path.name for path in folder.iterdir()) == ["episode_000000.npz", "episode_000001.npz"]
    for index, frame_times in enumerate(times):
        assert_covers_exactly(load_log(folder / f"episode_{index:06d}.npz"), frame_times)


def test_an_episode_saved_before_the_loop_ran_its_last_frame_period_still_covers_it(tmp_path):
    """In real time with streaming encoding, save_episode can return before the control thread has
    run the last frame's period, and the next episode begins at once (what made the end-to-end
    streaming test flaky: the log ended at the last frame). Lock-step makes that order exact: the
    last frame is added and the episode saved before its period's ticks run."""
    robot = recording_robot(tmp_path)
    robot.connect()
    step = np.array([0.001, 0.0, 0.0])
    try:
        dataset = create_dataset(robot, tmp_path / "dataset", streaming_encoding=True)
        recorder = Recorder(robot)
        first = recorder.loop(FRAMES - 1, step, dataset)
        last, action = recorder.frame(step, dataset)
        dataset.save_episode()
        assert not telemetry_path(tmp_path / "dataset", 0).exists()  # it waits for its last ticks
        robot.send_action(action)  # the last frame's period runs now
        second = recorder.episode(dataset, -step, reset_frames=0)
        assert telemetry_path(tmp_path / "dataset", 0).exists()  # written once the loop passed its end
        dataset.finalize()
    finally:
        robot.disconnect()
    folder = tmp_path / "dataset" / "meta" / "ff_telemetry"
    assert sorted(path.name for path in folder.iterdir()) == ["episode_000000.npz", "episode_000001.npz"]
    log = load_log(folder / "episode_000000.npz")
    assert_covers_exactly(log, [*first, last])
    assert log["x_d"][-1, 0] - log["x_d"][0, 0] > 0.008  # its own motion (+x), none of the next (-x)
    assert len(log["frame_action"]) == FRAMES
    assert_covers_exactly(load_log(folder / "episode_000001.npz"), second)


def test_telemetry_dir_overrides_the_dataset_folder(tmp_path):
    robot = recording_robot(tmp_path, telemetry_dir=str(tmp_path / "elsewhere"))
    robot.connect()
    try:
        dataset = create_dataset(robot, tmp_path / "dataset")
        Recorder(robot).episode(dataset, [0.001, 0.0, 0.0], reset_frames=0)
        dataset.finalize()
    finally:
        robot.disconnect()
    # the episode only: a connection that recorded an episode keeps no run log
    assert [path.name for path in (tmp_path / "elsewhere").iterdir()] == ["episode_000000.npz"]
    assert not (tmp_path / "dataset" / "meta" / "ff_telemetry").exists()


def test_dataset_errors_pass_through_and_robot_failures_do_not_break_the_dataset(tmp_path, caplog):
    blocked = tmp_path / "blocked"
    blocked.write_text("a file where the telemetry folder should be")
    robot = recording_robot(tmp_path, telemetry_dir=str(blocked / "ff_telemetry"))
    robot.connect()
    try:
        dataset = create_dataset(robot, tmp_path / "dataset")
        with pytest.raises(ValueError, match="You must add one or several frames"):
            dataset.save_episode()  # nothing buffered: LeRobot's own error, unchanged
        with pytest.raises(ValueError, match="Missing features"):
            dataset.add_frame({"task": TASK})  # refused by LeRobot: no episode opens
        assert robot.episodes.episode is None
        with caplog.at_level(logging.ERROR, logger=dataset_hooks.__name__):
            Recorder(robot).episode(dataset, [0.001, 0.0, 0.0], reset_frames=0)
        assert dataset.meta.total_episodes == 1  # saved, although the robot could not write its log
        (record,) = [r for r in caplog.records if r.name == dataset_hooks.__name__]
        assert "episode_saved" in record.getMessage() and str(blocked) in str(record.exc_info[1])
        dataset.finalize()
    finally:
        robot.disconnect()


def test_hooks_install_once_and_robots_stop_listening_on_disconnect(tmp_path):
    first = recording_robot(tmp_path, telemetry_dir=str(tmp_path / "first"))
    second = recording_robot(tmp_path, telemetry_dir=str(tmp_path / "second"))
    first.connect()
    second.connect()
    dataset_hooks.install()
    for name in ("add_frame", "save_episode", "clear_episode_buffer"):
        original = getattr(LeRobotDataset, name).__wrapped__
        assert getattr(LeRobotDataset, name).__name__ == name
        assert not getattr(original, dataset_hooks.HOOK_MARK, False)  # wrapped exactly once
    first.disconnect()
    try:
        dataset = create_dataset(second, tmp_path / "dataset")
        Recorder(second).episode(dataset, [0.001, 0.0, 0.0], reset_frames=0)
        dataset.finalize()
    finally:
        second.disconnect()
    assert [p.name for p in (tmp_path / "second").iterdir()] == ["episode_000000.npz"]
    assert not list((tmp_path / "first").glob("episode_*"))  # it had stopped listening
    dataset = create_dataset(second, tmp_path / "after")
    dataset.add_frame(
        {"action": np.zeros(7, np.float32), "observation.state": np.zeros(7, np.float32), "task": TASK}
    )
    dataset.save_episode()
    dataset.finalize()
    assert sorted(p.name for p in (tmp_path / "second").iterdir()) == ["episode_000000.npz"]
