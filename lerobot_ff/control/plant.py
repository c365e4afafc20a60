"""A second-order Cartesian robot model and a :class:`Driver` on it (no hardware, no MuJoCo).

Used by the control benchmark and by hardware-free tests (the fake ur_rtde in
``tests/fakes/fake_rtde.py`` wraps the same plant). The robot is a velocity-controlled arm:
its TCP twist follows the commanded twist through a first-order loop of bandwidth
``bandwidth_hz`` with the commanded acceleration cap (UR speedL), so the position is second
order. External wrenches do not move it (position-controlled robots are stiff); they are what
its force sensor reports, from ``external_wrench(pose)``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from lerobot_ff.control.admittance import integrate_pose, pose_error
from lerobot_ff.control.driver import RobotState
from lerobot_ff.control.loop import wait_until

WrenchField = Callable[[np.ndarray], np.ndarray]


class VelocityPlant:
    """TCP pose (6,) and twist (6,) of a velocity-controlled robot (base frame, m, rad)."""

    def __init__(self, pose=None, bandwidth_hz: float = 40.0, external_wrench: WrenchField | None = None):
        self.pose = np.zeros(6) if pose is None else np.array(pose, dtype=float)
        self.twist = np.zeros(6)
        self.bandwidth_hz = float(bandwidth_hz)
        self.external_wrench = external_wrench
        self.twist_command = np.zeros(6)
        self.acceleration_limit = math.inf  # m/s^2, of the last command
        self.pose_target: np.ndarray | None = None  # servoL: the pose servoed to on every step
        self.lookahead_s = 0.1  # s, servoL
        self._accel = np.zeros(6)
        self._error = np.zeros(6)

    def wrench(self) -> np.ndarray:
        """The wrench (6,) the environment applies at the current pose, N and N m."""
        return (
            np.zeros(6)
            if self.external_wrench is None
            else np.asarray(self.external_wrench(self.pose), float)
        )

    def command_twist(self, twist: np.ndarray, acceleration: float) -> None:
        """speedL: track ``twist`` with at most ``acceleration`` m/s^2 (linear norm) and the same number in
        rad/s^2 for the rotation (URScript's ``speedl`` without ``aRot``, as ur_rtde calls it)."""
        self.pose_target = None
        self.twist_command[...] = twist
        self.acceleration_limit = float(acceleration)

    def command_pose(self, pose: np.ndarray, lookahead_time: float, gain: float) -> None:
        """servoL model: a proportional pose servo, twist = (pose - current) / lookahead (s), kept
        servoing to ``pose`` on every step until the next command (as the controller does)."""
        self.pose_target = np.array(pose, dtype=float)
        self.lookahead_s = max(float(lookahead_time), 1e-3)
        self.acceleration_limit = math.inf
        self._servo()

    def _servo(self) -> None:
        pose_error(self.pose_target, self.pose, self._error)
        np.divide(self._error, self.lookahead_s, out=self.twist_command)

    def step(self, dt: float) -> None:
        """Advance dt s: first-order twist loop with acceleration cap, then integrate the pose."""
        if self.pose_target is not None:
            self._servo()
        gain = 1.0 - math.exp(-2.0 * math.pi * self.bandwidth_hz * dt)
        np.subtract(self.twist_command, self.twist, out=self._accel)
        self._accel *= gain / dt
        cap = self.acceleration_limit
        for start in (0, 3):
            norm = float(np.linalg.norm(self._accel[start : start + 3]))
            if norm > cap:
                self._accel[start : start + 3] *= cap / norm
        self.twist += self._accel * dt
        integrate_pose(self.pose, self.twist, dt, self.pose)

    def stop(self, deceleration: float | None = None) -> None:
        """Brake to rest, at ``deceleration`` m/s^2 if given (else the last command's limit)."""
        self.pose_target = None
        self.twist_command[:] = 0.0
        if deceleration is not None:
            self.acceleration_limit = float(deceleration)


class PlantDriver:
    """:class:`lerobot_ff.control.driver.Driver` over a :class:`VelocityPlant`.

    ``wait_period`` advances the plant by ``period_s``; with ``realtime`` it also paces to the
    wall clock (sleep then spin), otherwise time is simulated (lock-step, as fast as possible).
    ``now()`` is the simulated time in s.
    """

    wrench_frame = "base"

    def __init__(self, plant: VelocityPlant | None = None, period_s: float = 0.002, realtime: bool = False):
        self.plant = plant or VelocityPlant()
        self.period_s = float(period_s)
        self.realtime = bool(realtime)
        self.connected = False
        self.t = 0.0
        self.commands = 0
        self._wall_start = 0.0

    def connect(self) -> None:
        self.connected = True

    def disconnect(self) -> None:
        self.plant.stop()
        self.connected = False

    def now(self) -> float:
        return self.t

    def read_state(self) -> RobotState:
        plant = self.plant
        return RobotState(
            t=self.t,
            tcp_pose=plant.pose.copy(),
            tcp_twist=plant.twist.copy(),
            wrench=plant.wrench(),
            joint_positions=np.zeros(6),
        )

    def command_twist(self, twist: np.ndarray, acceleration: float, dt: float) -> None:
        self.plant.command_twist(twist, acceleration)
        self.commands += 1

    def command_pose(self, pose: np.ndarray, dt: float, lookahead_time: float, gain: float) -> None:
        self.plant.command_pose(pose, lookahead_time, gain)
        self.commands += 1

    def stop(self) -> None:
        self.plant.stop()

    def zero_wrench(self) -> None:
        """The model's sensor has no bias."""

    def set_payload(self, mass_kg: float, cog_m: np.ndarray) -> None:
        """The model has no dynamics a payload would change."""

    def set_tcp(self, tcp_offset: np.ndarray) -> None:
        """The model's TCP is wherever its pose says."""

    def init_period(self) -> float:
        self._wall_start = time.perf_counter()
        return self.t

    def wait_period(self, period_start: float) -> None:
        self.plant.step(self.period_s)
        self.t = period_start + self.period_s
        if self.realtime:
            wait_until(self._wall_start + self.period_s)
