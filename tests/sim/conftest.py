"""Fixtures of the simulation tests: a connected lock-step MujocoDriver."""

from __future__ import annotations

import pytest


@pytest.fixture
def driver():
    """A connected lock-step MujocoDriver (scene seed 0, no cameras); disconnected afterwards."""
    pytest.importorskip("mujoco")
    from lerobot_ff.sim.driver import MujocoDriver

    d = MujocoDriver(seed=0, camera_size=None)
    d.connect()
    yield d
    d.disconnect()
