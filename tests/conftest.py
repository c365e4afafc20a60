"""Test-wide settings (offline hub, headless MuJoCo) and the fixtures more than one folder uses."""

import itertools
import os

import pytest

os.environ["HF_HUB_OFFLINE"] = "1"
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("WANDB_MODE", "disabled")

_hosts = itertools.count(1)


@pytest.fixture(scope="session")
def sim_dataset(tmp_path_factory):
    """A small recorded dataset and its spline conversion (tests/helpers/sim_dataset.py), once per session."""
    from tests.helpers.sim_dataset import record_sim_dataset

    return record_sim_dataset(tmp_path_factory.mktemp("sim_dataset"))


@pytest.fixture
def fake_ur(monkeypatch):
    """A FakeUR (tests/fakes/fake_rtde.py) at a fresh address, its TCP at ``fake_rtde.START_POSE``;
    the fake ur_rtde pair is patched into the installed ``rtde_control``/``rtde_receive``, so the
    driver's lazily imported ur_rtde classes talk to it (from a forked control process too, once
    ``robot.serve()`` runs: tests.helpers.robots.rtde_robot calls it whenever the robot runs a control
    process, the rtde default)."""
    rtde_control = pytest.importorskip("rtde_control")
    rtde_receive = pytest.importorskip("rtde_receive")
    from tests.fakes.fake_rtde import ROBOTS, FakeUR, RTDEControlInterface, RTDEReceiveInterface

    monkeypatch.setattr(rtde_control, "RTDEControlInterface", RTDEControlInterface)
    monkeypatch.setattr(rtde_receive, "RTDEReceiveInterface", RTDEReceiveInterface)
    robot = FakeUR(f"10.0.0.{next(_hosts)}")
    yield robot
    robot.close()
    ROBOTS.pop(robot.hostname, None)


@pytest.fixture(scope="session")
def tiny_pi05(tmp_path_factory):
    """(checkpoint dir, hub cache dir): a tiny π0.5 for ur_ff and the stand-in tokenizer's cache
    (tests/helpers/tiny_pi05.py). Load it under ``shrunk_pi05()`` and ``use_hub_cache(hub)``."""
    from tests.helpers.tiny_pi05 import make_tiny_pi05_checkpoint

    root = tmp_path_factory.mktemp("tiny_pi05")
    return make_tiny_pi05_checkpoint(root), root / "hub"
