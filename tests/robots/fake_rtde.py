"""A fake ur_rtde pair (the outermost SDK objects only) over a simulated second-order robot.

``RTDEControlInterface`` / ``RTDEReceiveInterface`` have ur_rtde 1.6's method names, positional
argument counts and return types (checked against the installed extension in
``tests/robots/test_ur_ff_robot.py::test_fake_matches_ur_rtde_signatures``). Both talk to a :class:`FakeUR` registered under the hostname, whose TCP
follows speedL/servoL through :class:`lerobot_ff.control.plant.VelocityPlant`; ``waitPeriod``
advances it by one period and paces to the wall clock, like the real controller.
"""

from __future__ import annotations

import datetime
import threading
import time

import numpy as np

from lerobot_ff.control.loop import wait_until
from lerobot_ff.control.plant import VelocityPlant

ROBOTS: dict[str, FakeUR] = {}
START_POSE = (0.4, 0.0, 0.4, 0.0, 3.1, 0.0)  # a FakeUR's TCP pose at start unless given (m, rad)


class FakeUR:
    """The simulated controller: plant, modes, and a record of every command."""

    def __init__(self, hostname: str, pose=START_POSE, external_wrench=None):
        self.hostname = hostname
        self.plant = VelocityPlant(pose=pose, bandwidth_hz=40.0, external_wrench=external_wrench)
        self.lock = threading.Lock()
        self.period_s = 0.002
        self.connected = True
        self.program_running = True
        self.robot_mode = 7
        self.safety_mode = 1
        self.refuse: set[str] = set()  # command names that return False
        self.calls: list[tuple[str, tuple]] = []
        self.twists: list[np.ndarray] = []  # every speedL twist, in order
        self.poses: list[np.ndarray] = []  # every servoL pose, in order
        self.tcp = None
        self.payload = None
        self.ft_zeroed = False
        self.controller_time = 0.0  # s, the controller's clock
        self.watchdog_timeout_s: float | None = None  # 1 / setWatchdog's min_frequency; None: off
        self.last_input_time = 0.0  # s, controller clock of the last RTDE input
        self.watchdog_tripped_at: float | None = None  # s, controller clock
        self.program_stop_deceleration = 2.0  # m/s^2: the fake's assumption for a program stop
        ROBOTS[hostname] = self

    def record(self, name: str, *args) -> bool:
        with self.lock:
            self.calls.append((name, args))
            if not self.connected:
                raise RuntimeError("RTDE control: not connected to the robot")
            self.last_input_time = self.controller_time  # every RTDE input feeds the watchdog
            return name not in self.refuse and self.safety_mode in (1, 2) and self.program_running

    def advance(self, duration_s: float) -> None:
        """The controller runs ``duration_s`` s (whole periods, at least one) with no new input."""
        with self.lock:
            for _ in range(max(1, round(duration_s / self.period_s))):
                self.controller_time += self.period_s
                timeout = self.watchdog_timeout_s
                if (
                    timeout is not None
                    and self.program_running
                    and self.controller_time - self.last_input_time > timeout
                ):
                    self.watchdog_tripped_at = self.controller_time
                    self.program_running = False
                    self.plant.stop(self.program_stop_deceleration)
                self.plant.step(self.period_s)

    def names(self) -> list[str]:
        with self.lock:
            return [name for name, _ in self.calls]

    # Scenario controls (tests call these from their thread)
    def protective_stop(self) -> None:
        with self.lock:
            self.safety_mode, self.program_running = 3, False
            self.plant.stop()

    def emergency_stop(self) -> None:
        with self.lock:
            self.safety_mode, self.program_running = 7, False
            self.plant.stop()

    def kill_script(self) -> None:
        with self.lock:
            self.program_running = False
            self.plant.stop()

    def drop_connection(self) -> None:
        with self.lock:
            self.connected = False


def _robot(hostname: str) -> FakeUR:
    if hostname not in ROBOTS:
        raise RuntimeError(f"Could not connect to robot at {hostname}")
    return ROBOTS[hostname]


class RTDEControlInterface:
    def __init__(
        self,
        hostname: str,
        frequency: float = -1.0,
        flags: int = 1,
        ur_cap_port: int = 50002,
        rt_priority: int = 0,
    ) -> None:
        self._robot = _robot(hostname)
        if frequency > 0:
            self._robot.period_s = 1.0 / frequency

    def speedL(self, xd: list[float], acceleration: float = 0.25, time: float = 0.0) -> bool:
        robot = self._robot
        ok = robot.record("speedL", list(xd), acceleration, time)
        if ok:
            with robot.lock:
                robot.twists.append(np.array(xd, dtype=float))
                robot.plant.command_twist(np.array(xd, dtype=float), acceleration)
        return ok

    def servoL(
        self, arg0: list[float], arg1: float, arg2: float, arg3: float, arg4: float, arg5: float
    ) -> bool:
        robot = self._robot
        ok = robot.record("servoL", list(arg0), arg1, arg2, arg3, arg4, arg5)
        if ok:
            with robot.lock:
                robot.poses.append(np.array(arg0, dtype=float))
                robot.plant.command_pose(np.array(arg0, dtype=float), arg4, arg5)
        return ok

    def setWatchdog(self, min_frequency: float = 10.0) -> bool:
        robot = self._robot
        ok = robot.record("setWatchdog", min_frequency)
        if ok:
            with robot.lock:
                robot.watchdog_timeout_s = 1.0 / min_frequency if min_frequency > 0 else None
        return ok

    def kickWatchdog(self) -> bool:
        return self._robot.record("kickWatchdog")

    def speedStop(self, a: float = 10.0) -> bool:
        self._robot.record("speedStop", a)
        with self._robot.lock:
            self._robot.plant.stop()
        return self._robot.connected

    def servoStop(self, a: float = 10.0) -> bool:
        self._robot.record("servoStop", a)
        with self._robot.lock:
            self._robot.plant.stop()
        return self._robot.connected

    def stopScript(self) -> None:
        self._robot.record("stopScript")
        with self._robot.lock:
            self._robot.program_running = False

    def zeroFtSensor(self) -> bool:
        ok = self._robot.record("zeroFtSensor")
        self._robot.ft_zeroed = self._robot.ft_zeroed or ok
        return ok

    def setPayload(self, arg0: float, arg1: list[float]) -> bool:
        ok = self._robot.record("setPayload", arg0, list(arg1))
        self._robot.payload = (arg0, list(arg1))
        return ok

    def setTcp(self, arg0: list[float]) -> bool:
        ok = self._robot.record("setTcp", list(arg0))
        self._robot.tcp = list(arg0)
        return ok

    def initPeriod(self) -> datetime.timedelta:
        return datetime.timedelta(seconds=time.perf_counter())

    def waitPeriod(self, arg0: datetime.timedelta) -> None:
        robot = self._robot
        robot.advance(robot.period_s)
        wait_until(arg0.total_seconds() + robot.period_s)

    def isConnected(self) -> bool:
        return self._robot.connected

    def isProgramRunning(self) -> bool:
        if not self._robot.connected:
            raise RuntimeError("RTDE control: not connected to the robot")
        return self._robot.program_running

    def disconnect(self) -> None:
        with self._robot.lock:
            self._robot.calls.append(("disconnect", ()))


class RTDEReceiveInterface:
    def __init__(
        self,
        hostname: str,
        frequency: float = -1.0,
        variables: list[str] = [],  # noqa: B006 - ur_rtde's own default
        verbose: bool = False,
        use_upper_range_registers: bool = False,
        rt_priority: int = 0,
    ) -> None:
        self._robot = _robot(hostname)

    def _read(self, value):
        if not self._robot.connected:
            raise RuntimeError("RTDE receive: connection to the robot lost")
        return value

    def getActualTCPPose(self) -> list[float]:
        with self._robot.lock:
            return self._read(self._robot.plant.pose.tolist())

    def getActualTCPSpeed(self) -> list[float]:
        with self._robot.lock:
            return self._read(self._robot.plant.twist.tolist())

    def getActualTCPForce(self) -> list[float]:
        with self._robot.lock:
            return self._read(self._robot.plant.wrench().tolist())

    def getActualQ(self) -> list[float]:
        return self._read([0.0, -1.57, 1.57, -1.57, -1.57, 0.0])

    def getRobotMode(self) -> int:
        return self._read(self._robot.robot_mode)

    def getSafetyMode(self) -> int:
        return self._read(self._robot.safety_mode)

    def isProtectiveStopped(self) -> bool:
        return self._read(self._robot.safety_mode == 3)

    def isEmergencyStopped(self) -> bool:
        return self._read(self._robot.safety_mode in (6, 7))

    def isConnected(self) -> bool:
        return self._robot.connected

    def disconnect(self) -> None:
        pass
