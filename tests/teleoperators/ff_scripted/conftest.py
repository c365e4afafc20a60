"""Fixtures of the scripted operator's tests."""

from __future__ import annotations

import pytest


@pytest.fixture
def connected():
    """connect(robot, teleop): both connected, the teleoperator first as the stock CLIs do;
    disconnected after the test."""
    devices = []

    def connect(robot, teleop):
        teleop.connect()
        robot.connect()
        devices.extend([robot, teleop])
        return robot, teleop

    yield connect
    for device in devices:
        if device.is_connected:
            device.disconnect()
