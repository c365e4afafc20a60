"""Fixtures of the robot tests."""

import pytest


@pytest.fixture(params=[False, True], ids=["thread", "process"])
def control_process(request) -> bool:
    """``UrFfConfig.control_process``: the real-time tests run with the control loop in a thread of
    the test's process and in its own (forked) process."""
    return request.param
