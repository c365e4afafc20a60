"""The one place lerobot-ff patches LeRobot: the LeRobotDataset hooks that delimit telemetry episodes.
Their wrapped methods and the attributes they read are pinned here against the installed LeRobot
(as tests/fakes/fake_rtde.py's signatures are against ur_rtde), and another LeRobot is refused."""

import inspect
from importlib import metadata

import pytest
from lerobot.datasets.dataset_metadata import LeRobotDatasetMetadata
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_ff.contracts import LEROBOT_VERSION
from lerobot_ff.robots.ur_ff import UrFf, UrFfConfig, dataset_hooks


def test_the_installed_lerobot_is_the_pinned_release():
    assert metadata.version("lerobot") == LEROBOT_VERSION


@pytest.mark.parametrize("name", sorted(dataset_hooks.WRAPPED_SIGNATURES))
def test_the_wrapped_methods_have_the_pinned_signatures(name):
    dataset_hooks.install()
    method = getattr(LeRobotDataset, name)
    assert getattr(method, dataset_hooks.HOOK_MARK, False)  # installed, exactly once
    original = method.__wrapped__
    assert not getattr(original, dataset_hooks.HOOK_MARK, False)
    assert original.__qualname__ == f"LeRobotDataset.{name}"
    assert str(inspect.signature(original)) == dataset_hooks.WRAPPED_SIGNATURES[name]


def test_the_attributes_the_wrappers_read_exist():
    """``meta.total_episodes`` (the index of a saved episode), ``fps`` and ``root`` (where its log goes)."""
    assert isinstance(inspect.getattr_static(LeRobotDatasetMetadata, "total_episodes"), property)
    assert isinstance(inspect.getattr_static(LeRobotDataset, "fps"), property)
    assert "self.root = " in inspect.getsource(LeRobotDataset.__init__)


def test_another_lerobot_is_refused_before_anything_connects(monkeypatch, tmp_path):
    monkeypatch.setattr(metadata, "version", lambda name: "0.7.0" if name == "lerobot" else "0")
    with pytest.raises(RuntimeError, match=r"LeRobot 0\.6\.1, and LeRobot 0\.7\.0 is installed"):
        dataset_hooks.install()
    robot = UrFf(UrFfConfig(robot_ip="10.0.99.1", calibration_dir=tmp_path))
    with pytest.raises(RuntimeError, match="lerobot==0.6.1"):
        robot.connect()  # refused before it touches the robot
    assert robot.driver is None and not robot.is_connected


def test_a_changed_signature_is_refused_and_nothing_is_patched(monkeypatch):
    def save_episode(self, episode_data=None, encode_videos=True):  # not 0.6.1's
        raise AssertionError("never called")

    monkeypatch.setattr(LeRobotDataset, "save_episode", save_episode)
    add_frame = LeRobotDataset.add_frame
    with pytest.raises(RuntimeError, match=r"LeRobotDataset\.save_episode\(self, episode_data=None"):
        dataset_hooks.install()
    assert LeRobotDataset.save_episode is save_episode and LeRobotDataset.add_frame is add_frame
