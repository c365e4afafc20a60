"""The contract between the control loop and a robot backend (ur_rtde hardware or MuJoCo).

Pure numpy. A backend implements :class:`Driver` (and optionally :class:`Gripper`); the loop in
:mod:`lerobot_ff.control.loop` only ever talks to these two protocols.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

# UR robot modes (RTDE ``robot_mode``; ur_rtde ``getRobotMode``).
ROBOT_MODE_RUNNING = 7

# UR safety modes (RTDE ``safety_mode``; ur_rtde ``getSafetyMode``, UR RTDE guide).
SAFETY_MODE_NORMAL = 1
SAFETY_MODE_REDUCED = 2
SAFETY_MODE_PROTECTIVE_STOP = 3
SAFETY_MODE_RECOVERY = 4
SAFETY_MODE_SAFEGUARD_STOP = 5
SAFETY_MODE_SYSTEM_EMERGENCY_STOP = 6
SAFETY_MODE_ROBOT_EMERGENCY_STOP = 7
SAFETY_MODE_VIOLATION = 8
SAFETY_MODE_FAULT = 9
SAFETY_MODE_AUTOMATIC_MODE_SAFEGUARD_STOP = 12
SAFETY_MODE_THREE_POSITION_ENABLING_STOP = 13

SAFETY_MODE_NAMES: dict[int, str] = {
    SAFETY_MODE_NORMAL: "normal",
    SAFETY_MODE_REDUCED: "reduced",
    SAFETY_MODE_PROTECTIVE_STOP: "protective stop",
    SAFETY_MODE_RECOVERY: "recovery",
    SAFETY_MODE_SAFEGUARD_STOP: "safeguard stop",
    SAFETY_MODE_SYSTEM_EMERGENCY_STOP: "system emergency stop",
    SAFETY_MODE_ROBOT_EMERGENCY_STOP: "robot emergency stop",
    SAFETY_MODE_VIOLATION: "violation",
    SAFETY_MODE_FAULT: "fault",
    SAFETY_MODE_AUTOMATIC_MODE_SAFEGUARD_STOP: "automatic mode safeguard stop",
    SAFETY_MODE_THREE_POSITION_ENABLING_STOP: "three-position enabling stop",
}

# Safety modes in which the robot may move (anything else stops the loop).
SAFETY_MODES_OK: frozenset[int] = frozenset({SAFETY_MODE_NORMAL, SAFETY_MODE_REDUCED})


@dataclass
class RobotState:
    """One measurement of the robot, as a backend reports it."""

    t: float  # s, driver clock (monotonic on hardware, simulated time in MuJoCo)
    tcp_pose: np.ndarray  # (6,) base frame, position m + rotation vector rad
    tcp_twist: np.ndarray  # (6,) [v m/s; w rad/s], base frame
    wrench: np.ndarray  # (6,) [N; N m] as the sensor reports it (frame: the driver's ``wrench_frame``)
    joint_positions: np.ndarray  # (6,) rad
    robot_mode: int = ROBOT_MODE_RUNNING  # UR robot mode (7 = RUNNING)
    safety_mode: int = SAFETY_MODE_NORMAL  # UR safety mode (1 = NORMAL, 3 = PROTECTIVE_STOP, ...)
    program_running: bool = True  # control script alive


class DriverError(RuntimeError):
    """A backend refused a command or lost the robot; message names the cause."""


def check_state(state: RobotState) -> None:
    """Raise :class:`DriverError` naming the cause when ``state`` says the robot cannot move."""
    if state.safety_mode not in SAFETY_MODES_OK:
        name = SAFETY_MODE_NAMES.get(state.safety_mode, "unknown")
        raise DriverError(
            f"robot safety mode is {state.safety_mode} ({name}); expected normal (1) or reduced (2)"
        )
    if not state.program_running:
        raise DriverError("the robot's control script is not running (isProgramRunning() is False)")
    if state.robot_mode != ROBOT_MODE_RUNNING:
        raise DriverError(f"robot mode is {state.robot_mode}; expected {ROBOT_MODE_RUNNING} (RUNNING)")


@runtime_checkable
class Driver(Protocol):
    """A robot backend: reads state, executes twist (speedL) or pose (servoL) commands, stops."""

    period_s: float  # control period, s (0.002 at 500 Hz)
    wrench_frame: str  # "base" or "tool"

    def connect(self) -> None: ...

    def disconnect(self) -> None:
        """Always leaves the robot stopped; idempotent."""

    def now(self) -> float:
        """Seconds on the clock ``RobotState.t`` uses."""

    def read_state(self) -> RobotState: ...

    def command_twist(self, twist: np.ndarray, acceleration: float, dt: float) -> None:
        """speedL semantics: twist (6,) [m/s; rad/s] base frame, acceleration m/s^2 (and rad/s^2 for the
        rotation: URScript's ``speedl`` without ``aRot``), dt s.

        Raises DriverError when refused."""

    def command_pose(self, pose: np.ndarray, dt: float, lookahead_time: float, gain: float) -> None:
        """servoL semantics: pose (6,) base frame, dt s, lookahead_time s, gain (proportional)."""

    def stop(self) -> None:
        """Decelerate to rest (speedStop / servoStop)."""

    def zero_wrench(self) -> None: ...

    def set_payload(self, mass_kg: float, cog_m: np.ndarray) -> None: ...

    def set_tcp(self, tcp_offset: np.ndarray) -> None:
        """(6,) pose of the TCP in the flange frame (m, rad)."""

    def init_period(self) -> float:
        """Start of a control period (UR: initPeriod)."""

    def wait_period(self, period_start: float) -> None:
        """End of a control period (UR: waitPeriod; MuJoCo: advance physics by period_s, pace if real-time)."""


@runtime_checkable
class Gripper(Protocol):
    """A parallel gripper: position 0 open .. 1 closed."""

    def connect(self) -> None: ...

    def disconnect(self) -> None: ...

    def move(self, position: float) -> None:
        """Start moving to ``position`` in [0, 1] (clipped); returns without waiting."""

    def position(self) -> float:
        """Measured position in [0, 1]."""
