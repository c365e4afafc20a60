"""A fake ur_rtde pair (the outermost SDK objects only) over a simulated second-order robot.

``RTDEControlInterface`` / ``RTDEReceiveInterface`` have ur_rtde 1.6's method names, positional
argument counts and return types (checked against the installed extension in
``tests/robots/test_ur_ff_robot.py::test_fake_matches_ur_rtde_signatures``). Both talk to a :class:`FakeUR` registered under the hostname, whose TCP
follows speedL/servoL through :class:`lerobot_ff.control.plant.VelocityPlant`; ``waitPeriod``
advances it by one period and paces to the wall clock, like the real controller.

A ``control_process`` robot talks to the controller from a forked child: :meth:`FakeUR.serve` lets
the interfaces made in a process forked from the FakeUR's forward every call to it over a Unix
socket (as a real controller answers over the network), so the FakeUR the test holds is the one
the child commands.
"""

from __future__ import annotations

import datetime
import os
import threading
import time
from multiprocessing.connection import Client, Listener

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
        self.owner_pid = os.getpid()  # the process this controller lives in
        self.address: str | None = None  # its socket, once it serves forked processes
        self._listener: Listener | None = None
        self.reach_m: float | None = None  # poses farther than this from the base have no IK solution
        ROBOTS[hostname] = self

    def serve(self) -> None:
        """Answer the interfaces of processes forked from this one from now on (idempotent)."""
        if self._listener is None:
            self._listener = Listener(family="AF_UNIX")
            self.address = self._listener.address
            threading.Thread(target=self._accept, name=f"fake-ur-{self.hostname}", daemon=True).start()

    def close(self) -> None:
        """Stop serving forked processes."""
        if self._listener is not None:
            self._listener.close()

    def _accept(self) -> None:
        while True:
            try:
                conn = self._listener.accept()
            except OSError:  # closed
                return
            threading.Thread(target=self._answer, args=(conn,), daemon=True).start()

    def _snapshot(self) -> tuple[str, dict[str, dict[str, tuple[str, object]]]]:
        """Every state query of both interfaces, answered at once (ForwardedInterface)."""
        local = {kind: INTERFACES[kind](self.hostname) for kind in INTERFACES}
        return "ok", {
            kind: {name: _answer_of(getattr(local[kind], name)) for name in names}
            for kind, names in STATE_QUERIES.items()
        }

    def _answer(self, conn) -> None:
        """One forwarded interface: its constructor's arguments, then (method, args) per call."""
        kind, args = conn.recv()
        interface = INTERFACES[kind](self.hostname, *args)
        while True:
            try:
                name, call_args = conn.recv()
            except (EOFError, OSError):
                return
            if name == "_snapshot":
                conn.send(self._snapshot())
            else:
                conn.send(_answer_of(lambda: getattr(interface, name)(*call_args)))  # noqa: B023

    def record(self, name: str, *args) -> bool:
        with self.lock:
            self.calls.append((name, args))
            if not self.connected:
                raise RuntimeError("RTDE control: not connected to the robot")
            self.last_input_time = self.controller_time  # every RTDE input feeds the watchdog
            return name not in self.refuse and self.safety_mode in (1, 2) and self.program_running

    def reachable(self, pose) -> bool:
        """The fake controller's inverse kinematics: a solution within ``reach_m`` of the base."""
        return self.reach_m is None or float(np.linalg.norm(pose[:3])) <= self.reach_m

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


class ForwardedInterface:
    """An interface made in a process forked from its FakeUR's: each call is answered there
    (:meth:`FakeUR.serve`); ``initPeriod``/``waitPeriod`` pace here, the controller's clock runs there.

    The state queries (:data:`STATE_QUERIES`, of both interfaces) answer from one snapshot of them
    all, shared by the interfaces of one FakeUR in this process and taken by the
    first query after any other call of this process (a command, ``waitPeriod``) and at most half
    a period old: one round trip per tick's state read instead of one per value, and every query
    after a command sees what the command did."""

    calls = 0  # calls other than state queries in this process: each invalidates every snapshot
    snapshots: dict[str, tuple[int, float, dict]] = {}  # per FakeUR address: (calls, perf_counter s, answers)

    def __init__(self, robot: FakeUR, kind: str, args: tuple):
        self._conn = Client(robot.address, family="AF_UNIX")
        self._conn.send((kind, args))
        frequency = args[0] if args else -1.0
        self._period_s = 1.0 / frequency if frequency > 0 else robot.period_s
        self._kind, self._address = kind, robot.address
        self._queries = STATE_QUERIES[kind]

    def _call(self, name: str, *args):
        ForwardedInterface.calls += 1
        self._conn.send((name, args))
        return _unpack(self._conn.recv())

    def _query(self, name: str):
        now = time.perf_counter()
        calls, taken, state = ForwardedInterface.snapshots.get(self._address, (-1, -np.inf, None))
        if now - taken > self._period_s / 2 or calls != ForwardedInterface.calls:
            self._conn.send(("_snapshot", ()))
            state = _unpack(self._conn.recv())
            ForwardedInterface.snapshots[self._address] = (ForwardedInterface.calls, now, state)
        return _unpack(state[self._kind][name])

    def initPeriod(self) -> datetime.timedelta:
        return datetime.timedelta(seconds=time.perf_counter())

    def waitPeriod(self, arg0: datetime.timedelta) -> None:
        self._call("_advance_period")
        wait_until(arg0.total_seconds() + self._period_s)

    def __getattr__(self, name: str):
        if name.startswith("_"):
            raise AttributeError(name)
        if name in self._queries:
            return lambda: self._query(name)
        return lambda *args: self._call(name, *args)


def _answer_of(call) -> tuple[str, object]:
    """("ok", call()) or ("raise", message) for the RuntimeError the real interfaces raise."""
    try:
        return "ok", call()
    except RuntimeError as exc:
        return "raise", str(exc)


def _unpack(answer: tuple[str, object]):
    status, value = answer
    if status == "raise":
        raise RuntimeError(value)
    return value


def _forwarded_or_new(cls, kind: str, hostname: str, args: tuple):
    """A :class:`ForwardedInterface` in a process forked from a serving FakeUR's, else a new ``cls``."""
    robot = _robot(hostname)
    if robot.address is not None and os.getpid() != robot.owner_pid:
        return ForwardedInterface(robot, kind, args)
    return object.__new__(cls)


class RTDEControlInterface:
    def __new__(cls, hostname: str, *args, **kwargs):
        return _forwarded_or_new(cls, "control", hostname, args)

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

    def getInverseKinematicsHasSolution(
        self,
        x: list[float],
        qnear: list[float] = [],  # noqa: B006 - ur_rtde's signature
        max_position_error: float = 1e-10,
        max_orientation_error: float = 1e-10,
    ) -> bool:
        self._robot.record("getInverseKinematicsHasSolution", list(x))
        return self._robot.reachable(x)

    def getInverseKinematics(
        self,
        x: list[float],
        qnear: list[float] = [],  # noqa: B006 - ur_rtde's signature
        max_position_error: float = 1e-10,
        max_orientation_error: float = 1e-10,
    ) -> list[float]:
        self._robot.record("getInverseKinematics", list(x))
        if not self._robot.reachable(x):
            raise RuntimeError("get_inverse_kin(): no solution")  # the script error a real UR raises
        return list(qnear) if qnear else [0.0, -1.57, 1.57, -1.57, -1.57, 0.0]

    def initPeriod(self) -> datetime.timedelta:
        return datetime.timedelta(seconds=time.perf_counter())

    def waitPeriod(self, arg0: datetime.timedelta) -> None:
        self._advance_period()
        wait_until(arg0.total_seconds() + self._robot.period_s)

    def _advance_period(self) -> None:
        self._robot.advance(self._robot.period_s)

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
    def __new__(cls, hostname: str, *args, **kwargs):
        return _forwarded_or_new(cls, "receive", hostname, args)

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


INTERFACES = {"control": RTDEControlInterface, "receive": RTDEReceiveInterface}
STATE_QUERIES = {  # what ForwardedInterface answers from its snapshot
    "control": ("isConnected", "isProgramRunning"),
    "receive": tuple(name for name in vars(RTDEReceiveInterface) if name.startswith(("get", "is"))),
}
