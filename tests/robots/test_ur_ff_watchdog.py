"""A frozen Python process leaves the robot braking within a bounded time: the controller's RTDE
watchdog (armed at connect, kicked with every command) stops it, not anything in Python.

The control thread is frozen inside a tick (an Event it waits on in the reference sample), the fake
controller's clock runs on meanwhile (``FakeUR.advance``), and the robot's travel is checked against
the bound: speed x (watchdog timeout + one period) + the braking distance. With
``control_process`` the whole control process is frozen (SIGSTOP) instead."""

import os
import signal
import threading
from pathlib import Path

import numpy as np
import pytest

from lerobot_ff.control import ControlLoopError, DriverError
from lerobot_ff.robots.ur_ff import UrFf, UrFfConfig
from lerobot_ff.robots.ur_ff.drivers.rtde import RtdeDriver
from tests.helpers.robots import pose_action, pose_of, rtde_robot, send_ramp, wait_for

PLANT_TIME_CONSTANT_S = 1 / (2 * np.pi * 40.0)  # the fake's twist loop (VelocityPlant, 40 Hz)


class TickFreezer:
    """Once armed, holds the control thread inside its next tick until :meth:`release`."""

    def __init__(self, loop):
        self._sample = loop.reference.sample
        self.armed, self.frozen, self.released = threading.Event(), threading.Event(), threading.Event()
        loop.reference.sample = self._sample_or_hold

    def _sample_or_hold(self, t):
        if self.armed.is_set() and not self.released.is_set():
            self.frozen.set()
            self.released.wait()
        return self._sample(t)

    def freeze(self) -> None:
        self.armed.set()
        assert self.frozen.wait(5.0), "the control thread never reached the freeze"

    def release(self) -> None:
        self.released.set()


class ProcessFreezer:
    """Stops the whole control process (SIGSTOP) until :meth:`release` (SIGCONT)."""

    def __init__(self, pid: int):
        self.pid = pid
        self.frozen = False

    def _state(self) -> str:
        stat = Path(f"/proc/{self.pid}/stat").read_text()
        return stat[stat.rindex(")") + 2]  # after "pid (name) ": R, S, T (stopped), ...

    def freeze(self) -> None:
        os.kill(self.pid, signal.SIGSTOP)
        self.frozen = True
        wait_for(lambda: self._state() == "T")

    def release(self) -> None:
        if self.frozen:
            os.kill(self.pid, signal.SIGCONT)
            self.frozen = False


def freezer_of(robot) -> TickFreezer | ProcessFreezer:
    """What freezes the robot's control: its thread inside a tick, or its whole process."""
    if robot.control_process is not None:
        return ProcessFreezer(robot.control_process.pid)
    return TickFreezer(robot.loop)


@pytest.mark.parametrize("interface", ["speedl", "servol"])
def test_frozen_control_thread_leaves_the_robot_braking_within_the_watchdog_bound(
    fake_ur, tmp_path, interface, control_process
):
    robot = rtde_robot(
        fake_ur,
        tmp_path,
        command_interface=interface,
        watchdog_min_frequency_hz=10.0,
        control_process=control_process,
    )
    robot.connect()
    freezer = freezer_of(robot)
    try:
        assert ("setWatchdog", (10.0,)) in fake_ur.calls
        start = pose_of(robot.get_observation())
        send_ramp(robot, start, [0.1, 0.0, 0.0], seconds=0.4)
        freezer.freeze()
        speed = float(np.linalg.norm(fake_ur.plant.twist[:3]))
        assert speed > 0.01  # moving when Python froze (the bound below scales with this speed)
        frozen_at = fake_ur.plant.pose[:3].copy()
        fake_ur.advance(0.5)  # the controller runs on for 0.5 s; Python sends nothing
        timeout = fake_ur.watchdog_timeout_s
        assert timeout == pytest.approx(0.1)
        assert fake_ur.watchdog_tripped_at is not None
        assert fake_ur.watchdog_tripped_at - fake_ur.last_input_time <= timeout + fake_ur.period_s + 1e-9
        assert not fake_ur.program_running
        np.testing.assert_allclose(fake_ur.plant.twist, 0.0, atol=1e-6)  # at rest again
        deceleration = fake_ur.program_stop_deceleration
        bound = (
            speed * (timeout + fake_ur.period_s)
            + speed**2 / (2 * deceleration)
            + speed * PLANT_TIME_CONSTANT_S
        )
        assert np.linalg.norm(fake_ur.plant.pose[:3] - frozen_at) <= bound
        freezer.release()
        wait_for(lambda: not robot.runner.running)
        # The failure is raised from the next action: a refused command names the watchdog; the
        # frozen process may instead wake before a tick's read, which finds the script stopped.
        cause = "control script is not running" if control_process else "watchdog"
        with pytest.raises(ControlLoopError, match=cause):
            robot.send_action(pose_action(start))
    finally:
        freezer.release()  # a failed assert must not leave the control thread frozen holding its lock
        robot.disconnect()


def test_without_the_watchdog_a_frozen_speedl_loop_keeps_moving(fake_ur, tmp_path, control_process):
    """Why the watchdog: ur_rtde's script re-issues the last speedl, whatever its time argument."""
    robot = rtde_robot(fake_ur, tmp_path, watchdog_min_frequency_hz=None, control_process=control_process)
    robot.connect()
    freezer = freezer_of(robot)
    try:
        assert "setWatchdog" not in fake_ur.names()
        start = pose_of(robot.get_observation())
        send_ramp(robot, start, [0.1, 0.0, 0.0], seconds=0.4)
        freezer.freeze()
        speed = float(np.linalg.norm(fake_ur.plant.twist[:3]))
        frozen_at = fake_ur.plant.pose[:3].copy()
        fake_ur.advance(0.5)
        assert fake_ur.program_running and fake_ur.watchdog_tripped_at is None
        assert np.linalg.norm(fake_ur.plant.pose[:3] - frozen_at) > 0.8 * speed * 0.5
    finally:
        freezer.release()
        robot.disconnect()


def test_every_motion_command_kicks_the_watchdog(fake_ur, tmp_path, control_process):
    robot = rtde_robot(fake_ur, tmp_path, control_process=control_process)
    robot.connect()
    try:
        start = pose_of(robot.get_observation())
        send_ramp(robot, start, [0.02, 0.0, 0.0], seconds=0.2)
    finally:
        robot.disconnect()
    names = fake_ur.names()
    commands = [k for k, name in enumerate(names) if name == "speedL"]
    assert len(commands) > 50
    assert all(names[k + 1] == "kickWatchdog" for k in commands)


@pytest.mark.parametrize("frequency", [0.0, -1.0, 300.0])
def test_a_watchdog_frequency_outside_zero_to_half_the_control_rate_is_rejected(tmp_path, frequency):
    with pytest.raises(ValueError, match="watchdog_min_frequency_hz"):
        UrFf(UrFfConfig(calibration_dir=tmp_path, watchdog_min_frequency_hz=frequency))
    with pytest.raises(ValueError, match="watchdog_min_frequency_hz"):
        RtdeDriver("10.0.0.1", period_s=0.002, watchdog_min_frequency_hz=frequency)


def test_a_refused_watchdog_fails_the_connection_and_closes_it(fake_ur, tmp_path):
    fake_ur.refuse.add("setWatchdog")
    driver = RtdeDriver(fake_ur.hostname)
    with pytest.raises(DriverError, match="refused setWatchdog"):
        driver.connect()
    assert fake_ur.names()[-2:] == ["stopScript", "disconnect"]
