"""Fixtures: a fake OMY-L100 on a fake serial port, and a physical model of the arm on it
(tests/helpers/omy_l100.py)."""

from __future__ import annotations

import numpy as np
import pytest
import serial

from lerobot_ff.teleoperators.omy_l100 import OmyL100, OmyL100Config
from tests.fakes.fake_dynamixel import FakeDynamixelBus, FakeSerial, omy_l100_motors
from tests.helpers.omy_l100 import FakeArm, calibrated_config


@pytest.fixture
def fake_bus(monkeypatch) -> FakeDynamixelBus:
    """Seven correct motors at 4 Mbps behind every ``serial.Serial`` the SDK opens."""
    bus = FakeDynamixelBus(omy_l100_motors())
    monkeypatch.setattr(serial, "Serial", lambda port, baudrate, **kw: FakeSerial(bus, port, baudrate, **kw))
    return bus


@pytest.fixture
def arm(fake_bus) -> FakeArm:
    arm = FakeArm(fake_bus)
    arm.set(np.zeros(6))
    return arm


@pytest.fixture
def calibrated(monkeypatch, tmp_path, arm) -> OmyL100Config:
    return calibrated_config(monkeypatch, tmp_path, arm)


@pytest.fixture
def leader(calibrated):
    """A connected, calibrated leader whose sampling thread is stopped: tests drive the read cycles
    with ``leader.stream.sample_once(t=...)``."""
    teleop = OmyL100(calibrated)
    teleop.connect()
    teleop.stream.stop()
    yield teleop
    if teleop.is_connected:
        teleop.disconnect()
