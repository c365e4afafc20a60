"""A process that ends with a ``ur_ff`` connected disconnects it first (robots/ur_ff/exit_safety.py):
the exit hook on the fake UR (the robot stopped, the script ended, the open episode saved), and
real processes that raise with a real-time MuJoCo robot connected, its camera rendered."""

from __future__ import annotations

import os
import signal
import textwrap
from pathlib import Path

import numpy as np
import pytest

from lerobot_ff.robots.ur_ff import exit_safety
from tests.helpers.cli import StartedProcess, start_python
from tests.helpers.robots import rtde_robot, wait_for

REPO = Path(__file__).resolve().parents[2]


def test_the_exit_hook_stops_a_connected_ur_and_saves_its_open_episode(fake_ur, tmp_path):
    robot = rtde_robot(fake_ur, tmp_path)
    robot.connect()
    t0 = robot.now()
    robot.start_episode(0, t0)
    wait_for(lambda: robot.now() > t0 + 0.02)  # s: some control ticks into the episode
    exit_safety.disconnect_all()
    assert not robot.is_connected
    names = fake_ur.names()
    assert "speedStop" in names and "stopScript" in names
    assert names.index("stopScript") > names.index("speedStop")
    with np.load(tmp_path / "meta" / "ff_telemetry" / "episode_000000.npz") as log:
        assert len(log["t"]) > 0


def test_a_forked_child_leaves_the_parents_robot_alone(fake_ur, tmp_path):
    """LeRobot's dataset writer forks a process pool while a robot is connected: at the child's
    exit the hook must not disconnect the child's copy of the robot (it hung there)."""
    robot = rtde_robot(fake_ur, tmp_path, control_process=False)
    robot.connect()
    try:
        read, write = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child: what its exit hook would disconnect
            os.close(read)
            os.write(write, str(len(list(exit_safety._connected))).encode())
            os._exit(0)
        os.close(write)
        in_child = os.read(read, 16).decode()
        os.close(read)
        os.waitpid(pid, 0)
        assert in_child == "0"
        assert list(exit_safety._connected) == [robot]  # the parent still stops it at exit
    finally:
        robot.disconnect()


def test_a_disconnected_robot_is_left_alone(fake_ur, tmp_path):
    robot = rtde_robot(fake_ur, tmp_path)
    robot.connect()
    robot.disconnect()
    calls = len(fake_ur.names())
    exit_safety.disconnect_all()
    assert len(fake_ur.names()) == calls


SCRIPT = """
import sys
import time
from lerobot_ff.robots.ur_ff import UrFf, UrFfConfig

robot = UrFf(UrFfConfig(backend="mujoco", sim_realtime=True, sim_seed=0,
                        sim_cameras={"front": (64, 48)}, telemetry_dir=sys.argv[1]))
robot.connect()
robot.get_observation()  # the camera rendered on its renderer's thread
t0 = robot.now()
robot.start_episode(0, t0)
while robot.now() < t0 + 0.05:  # s: some control ticks into the episode
    time.sleep(0.005)
robot.get_observation()
if sys.argv[2] == "raise":
    raise RuntimeError("the caller failed")
if sys.argv[2] == "interrupt":
    raise KeyboardInterrupt
"""


ENDINGS = {"raise": 1, "interrupt": -signal.SIGINT, "return": 0}


@pytest.fixture(scope="module")
def endings(tmp_path_factory) -> dict[str, tuple[StartedProcess, object]]:
    """One process per ending, started together (each is mostly its imports of LeRobot and
    MuJoCo, about 10 s): ending -> (process, its telemetry folder)."""
    env = {"PYTHONPATH": str(REPO), "MUJOCO_GL": "egl", "HF_HUB_OFFLINE": "1"}
    started = {}
    for ending, status in ENDINGS.items():
        folder = tmp_path_factory.mktemp(f"exit_{ending}")
        # Not -11 (SIGSEGV) nor a hang; on Ctrl-C Python re-raises SIGINT.
        process = start_python("-c", textwrap.dedent(SCRIPT), str(folder), ending, env=env, status=status)
        started[ending] = (process, folder)
    return started


@pytest.mark.parametrize(("ending", "status"), ENDINGS.items())
def test_a_process_ending_without_disconnect_stops_the_robot_and_exits_cleanly(endings, ending, status):
    process, folder = endings[ending]
    stdout = process.output()  # exited with ENDINGS[ending] (status)
    assert "ending without disconnect(): disconnecting it now" in stdout
    with np.load(folder / "episode_000000.npz") as log:
        assert len(log["t"]) > 0
