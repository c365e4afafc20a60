"""The ur_rtde backend: :class:`lerobot_ff.control.driver.Driver` on a Universal Robot.

ur_rtde commands report refusal by returning False rather than raising, and raise RuntimeError
when the connection is gone: every call goes through :meth:`RtdeDriver._call`, which turns both
into :class:`DriverError` naming the call and the robot's safety mode. ``rtde_control`` and
``rtde_receive`` are imported inside :meth:`RtdeDriver.connect` only.

A frozen Python process must not leave the robot moving, and nothing in Python can guarantee that.
ur_rtde's control script keeps executing the last command on its own: its speed thread re-issues
``speedl(target, a, t=time)`` in a loop (speedL's ``time`` argument does not end the motion), its servo
thread keeps servoing to the last servoL pose. So :meth:`RtdeDriver.connect` arms the controller's RTDE
watchdog (``setWatchdog(f)``, ``rtde_set_watchdog(..., f, "stop")`` in the script) and every command
kicks it (``kickWatchdog``): if no input arrives for 1/f s, the controller stops the program and the
robot brakes, whatever the PC is doing; the next command is then refused and raises DriverError.
"""

from __future__ import annotations

import datetime
import logging
import time

import numpy as np

from lerobot_ff.control.driver import SAFETY_MODE_NAMES, DriverError, RobotState

logger = logging.getLogger(__name__)


def check_watchdog_frequency(min_frequency_hz: float | None, control_rate_hz: float) -> None:
    """ValueError unless None or 0 < min_frequency_hz <= control_rate_hz / 2 (Hz)."""
    if min_frequency_hz is None:
        return
    if not 0 < min_frequency_hz <= control_rate_hz / 2:
        raise ValueError(
            f"watchdog_min_frequency_hz must be in (0, {control_rate_hz / 2:g}] Hz (half the control rate) "
            f"or None (off), got {min_frequency_hz}"
        )


class RtdeDriver:
    """A UR e-Series (or CB3 at 125 Hz) through ``RTDEControlInterface``/``RTDEReceiveInterface``.

    Args:
        robot_ip: the controller's address; the robot must be in Remote Control mode.
        period_s: control period, s (0.002 = 500 Hz on e-Series).
        stop_deceleration: deceleration for speedStop (m/s^2) / servoStop (rad/s^2).
        watchdog_min_frequency_hz: the controller stops the robot when commands stop arriving for
            1/f s (f in Hz, at most half the control rate); None leaves the watchdog off.

    The wrench is ``getActualTCPForce()``: base frame, payload-compensated by the controller
    (see :meth:`set_payload`), the force the environment applies at the TCP.
    """

    wrench_frame = "base"

    def __init__(
        self,
        robot_ip: str,
        period_s: float = 0.002,
        stop_deceleration: float = 2.0,
        watchdog_min_frequency_hz: float | None = 10.0,
    ):
        self.robot_ip = robot_ip
        self.period_s = float(period_s)
        self.stop_deceleration = float(stop_deceleration)
        check_watchdog_frequency(watchdog_min_frequency_hz, 1.0 / self.period_s)
        self.watchdog_min_frequency_hz = watchdog_min_frequency_hz
        self._control = None
        self._receive = None
        self._mode: str | None = None  # "speed" or "servo": which stop to use

    # --- connection ------------------------------------------------------------------------

    def connect(self) -> None:
        import rtde_control
        import rtde_receive

        frequency = 1.0 / self.period_s
        try:
            self._receive = rtde_receive.RTDEReceiveInterface(self.robot_ip, frequency)
            self._control = rtde_control.RTDEControlInterface(self.robot_ip, frequency)
        except RuntimeError as exc:
            self._receive = self._control = None
            raise DriverError(
                f"could not connect to the UR at {self.robot_ip} at {frequency:.0f} Hz: {exc}. "
                "Is the robot powered, in Remote Control mode, and reachable?"
            ) from exc
        if self.watchdog_min_frequency_hz is not None:
            try:
                self._call(self._control, "setWatchdog", float(self.watchdog_min_frequency_hz))
            except DriverError:
                self.disconnect()
                raise

    def disconnect(self) -> None:
        """Stop the robot (speedStop/servoStop), end the control script, close both interfaces.

        Idempotent; every step runs even if an earlier one fails (failures are logged).
        """
        control, receive = self._control, self._receive
        if control is not None:
            for name, call in (
                ("stop", self.stop),
                ("stopScript", control.stopScript),
                ("RTDEControlInterface.disconnect", control.disconnect),
            ):
                try:
                    call()
                except Exception as exc:  # noqa: BLE001 - keep going: the robot must end stopped
                    logger.warning("ur_ff disconnect: %s failed: %s", name, exc)
        if receive is not None:
            try:
                receive.disconnect()
            except Exception as exc:  # noqa: BLE001
                logger.warning("ur_ff disconnect: RTDEReceiveInterface.disconnect failed: %s", exc)
        self._control = self._receive = None
        self._mode = None

    def _interfaces(self):
        if self._control is None or self._receive is None:
            raise DriverError(f"not connected to the UR at {self.robot_ip}; call connect() first")
        return self._control, self._receive

    def _safety_note(self) -> str:
        try:
            mode = self._receive.getSafetyMode()
        except Exception:  # noqa: BLE001 - best effort, only to name the cause
            return ""
        return f"; safety mode {mode} ({SAFETY_MODE_NAMES.get(mode, 'unknown')})"

    def _call(self, interface, name: str, *args):
        """Call ``interface.name(*args)``; False or RuntimeError become DriverError naming the cause."""
        try:
            result = getattr(interface, name)(*args)
        except RuntimeError as exc:
            raise DriverError(f"{name} failed on the UR at {self.robot_ip}: {exc}") from exc
        if result is False:
            raise DriverError(
                f"the UR at {self.robot_ip} refused {name} (it returned False){self._safety_note()}"
                f"{self._program_note()}"
            )
        return result

    def _program_note(self) -> str:
        try:
            if self._control.isProgramRunning():
                return ""
        except Exception:  # noqa: BLE001 - best effort, only to name the cause
            return ""
        if self.watchdog_min_frequency_hz is None:
            return "; the control script is not running"
        return (
            "; the control script is not running (the controller's watchdog stops it when no command "
            f"arrives for {1.0 / self.watchdog_min_frequency_hz:.3f} s)"
        )

    # --- state -----------------------------------------------------------------------------

    clock = staticmethod(time.monotonic)  # s; the system's, so another process reads it alike

    def now(self) -> float:
        return self.clock()

    def read_state(self) -> RobotState:
        control, receive = self._interfaces()
        try:
            if not receive.isConnected():
                raise DriverError(
                    f"lost the RTDE receive connection to {self.robot_ip} (isConnected() is False)"
                )
            if not control.isConnected():
                raise DriverError(
                    f"lost the RTDE control connection to {self.robot_ip} (isConnected() is False)"
                )
            return RobotState(
                t=time.monotonic(),
                tcp_pose=np.array(receive.getActualTCPPose()),
                tcp_twist=np.array(receive.getActualTCPSpeed()),
                wrench=np.array(receive.getActualTCPForce()),
                joint_positions=np.array(receive.getActualQ()),
                robot_mode=int(receive.getRobotMode()),
                safety_mode=int(receive.getSafetyMode()),
                program_running=bool(control.isProgramRunning()),
            )
        except DriverError:
            raise
        except RuntimeError as exc:
            raise DriverError(f"reading the state of the UR at {self.robot_ip} failed: {exc}") from exc

    # --- kinematics ------------------------------------------------------------------------

    joint_speed_limit_radps = None  # the controller limits its joints' speeds itself (no Jacobian here)

    def solve_pose(self, pose: np.ndarray) -> tuple[np.ndarray, None] | None:
        """The controller's inverse kinematics nearest the current joints
        (getInverseKinematicsHasSolution, getInverseKinematics): (joint positions (6,) rad, None: RTDE
        gives no Jacobian), or None where ``pose`` (6,) (m, rad) has no solution."""
        control, receive = self._interfaces()
        target, q_near = [float(v) for v in pose], list(receive.getActualQ())
        try:
            if not control.getInverseKinematicsHasSolution(target, q_near):
                return None
            return np.array(control.getInverseKinematics(target, q_near)), None
        except RuntimeError as exc:
            raise DriverError(f"inverse kinematics on the UR at {self.robot_ip} failed: {exc}") from exc

    # --- commands --------------------------------------------------------------------------

    def command_twist(self, twist: np.ndarray, acceleration: float, dt: float) -> None:
        """speedL(twist, acceleration, dt): twist [m/s; rad/s] base frame, acceleration m/s^2."""
        control, _ = self._interfaces()
        self._call(control, "speedL", twist.tolist(), float(acceleration), float(dt))
        self._mode = "speed"
        self._kick(control)

    def command_pose(self, pose: np.ndarray, dt: float, lookahead_time: float, gain: float) -> None:
        """servoL(pose, speed, acceleration, time, lookahead_time, gain); speed and acceleration are unused by UR."""
        control, _ = self._interfaces()
        self._call(control, "servoL", pose.tolist(), 0.0, 0.0, float(dt), float(lookahead_time), float(gain))
        self._mode = "servo"
        self._kick(control)

    def _kick(self, control) -> None:
        """kickWatchdog: ur_rtde sends it without waiting for the controller (like speedL)."""
        if self.watchdog_min_frequency_hz is not None:
            self._call(control, "kickWatchdog")

    def stop(self) -> None:
        """Decelerate to rest: servoStop after servoL, speedStop otherwise."""
        control, _ = self._interfaces()
        if self._mode == "servo":
            self._call(control, "servoStop", self.stop_deceleration)
        else:
            self._call(control, "speedStop", self.stop_deceleration)

    def zero_wrench(self) -> None:
        control, _ = self._interfaces()
        self._call(control, "zeroFtSensor")

    def set_payload(self, mass_kg: float, cog_m: np.ndarray) -> None:
        """setPayload(mass kg, centre of gravity m in the flange frame)."""
        control, _ = self._interfaces()
        self._call(control, "setPayload", float(mass_kg), [float(v) for v in cog_m])

    def set_tcp(self, tcp_offset: np.ndarray) -> None:
        """setTcp(pose of the TCP in the flange frame, m and rotation vector rad)."""
        control, _ = self._interfaces()
        self._call(control, "setTcp", [float(v) for v in tcp_offset])

    def init_period(self) -> float:
        control, _ = self._interfaces()
        return self._call(control, "initPeriod").total_seconds()

    def wait_period(self, period_start: float) -> None:
        control, _ = self._interfaces()
        self._call(control, "waitPeriod", datetime.timedelta(seconds=period_start))
